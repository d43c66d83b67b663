"""A binding's files by content, for processes that cannot see them (Dask workers; docs/robots.md)."""

from __future__ import annotations

import atexit
import dataclasses
import os
import shutil
import tempfile
from pathlib import Path
from xml.etree import ElementTree

from nh_mujoco.physics.robots.roles import Robot

# --- shipping a binding by content (Dask workers) -------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class RobotBundle:
    """A binding's files by content, for a process that may not see them (a Dask worker):
    ``model_sha256`` of the bound model, ``root`` the directory the files lie under, ``files`` their
    (path relative to ``root``, bytes): the TOML file, the MJCF and every file it includes or names
    (meshes, textures, height fields, skins)."""

    model_sha256: str
    root: str
    files: tuple[tuple[str, bytes], ...]


@dataclasses.dataclass(frozen=True)
class _Copy:
    """Where this process wrote a bundle's files: ``tmp`` holds what lay under ``root``."""

    root: Path
    tmp: Path

    def path_of(self, path: Path) -> Path:
        try:
            return self.tmp / path.relative_to(self.root)
        except ValueError:
            return path


PROVIDED: dict[str, _Copy] = {}      # model sha256 -> this process's copy of the sent files
CAPTURED: dict[str, RobotBundle] = {}  # model sha256 -> the files' content when this process loaded them


def robot_bundle(robot: Robot) -> RobotBundle:
    """The :class:`RobotBundle` of a loaded binding: its files' content as they were when this process
    first loaded it (so that a sweep can send a robot whose files have gone since)."""
    return CAPTURED.get(robot.model_sha256) or bundle_from_files(robot)


def bundle_from_files(robot: Robot) -> RobotBundle:
    """The bundle of a binding loaded from its files where they lie."""
    mjcf = Path(robot.mjcf)
    files = list(dict.fromkeys([Path(robot.binding), mjcf, *_referenced(mjcf)]))
    root = Path(os.path.commonpath([str(p.parent) for p in files]))
    return RobotBundle(robot.model_sha256, str(root), tuple((str(p.relative_to(root)), p.read_bytes()) for p in files))




def provide_robot(bundle: RobotBundle) -> None:
    """Make a bundle's files known to this process (written to a private temporary directory):
    :func:`load_robot` of a binding pinned to its model reads them there, wherever the originals are."""
    CAPTURED.setdefault(bundle.model_sha256, bundle)      # a process that was sent it can send it on
    if bundle.model_sha256 in PROVIDED:
        return
    tmp = Path(tempfile.mkdtemp(prefix="nh_mujoco_robot_"))
    atexit.register(shutil.rmtree, tmp, True)
    for rel, data in bundle.files:
        (tmp / rel).parent.mkdir(parents=True, exist_ok=True)
        (tmp / rel).write_bytes(data)
    PROVIDED[bundle.model_sha256] = _Copy(Path(bundle.root), tmp)


def clear_provided() -> None:
    """Forget the bundles provided to this process and the content it captured (as a new process
    would; tests)."""
    PROVIDED.clear()
    CAPTURED.clear()


_ASSET_DIRS = {"mesh": "meshdir", "skin": "meshdir", "texture": "texturedir", "hfield": "assetdir"}
_FILE_ATTRS = ("file", "fileright", "fileleft", "fileup", "filedown", "filefront", "fileback")


def _referenced(mjcf: Path) -> list[Path]:
    """The files an MJCF file includes (recursively) or names as assets, those that exist."""
    out: list[Path] = []
    dirs: dict[str, str] = {}
    todo = [mjcf]
    while todo:
        path = todo.pop()
        try:
            tree = ElementTree.parse(path)
        except (ElementTree.ParseError, OSError):
            continue
        for compiler in tree.iter("compiler"):
            dirs.update({k: v for k, v in compiler.attrib.items() if k in ("meshdir", "texturedir", "assetdir")})
        for inc in tree.iter("include"):
            for candidate in (path.parent / inc.get("file", ""), mjcf.parent / inc.get("file", "")):
                if candidate.is_file() and candidate.resolve() not in out:
                    out.append(candidate.resolve())
                    todo.append(candidate.resolve())
        for tag, key in _ASSET_DIRS.items():
            for element in tree.iter(tag):
                base = mjcf.parent / dirs.get(key, dirs.get("assetdir", ""))
                for attr in _FILE_ATTRS:
                    if element.get(attr) and (base / element.get(attr, "")).is_file():
                        out.append((base / element.get(attr, "")).resolve())
    return list(dict.fromkeys(out))


