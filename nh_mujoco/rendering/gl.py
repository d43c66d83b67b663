"""Off-screen OpenGL for :class:`mujoco.Renderer`: EGL by default, OSMesa as fallback.

MuJoCo picks its OpenGL backend from ``MUJOCO_GL`` when ``mujoco`` is first imported;
``import nh_mujoco`` sets ``MUJOCO_GL=egl`` on Linux unless the user chose one (headless machines
have no display for GLFW). :func:`make_renderer` creates the renderer with that backend and, if it
fails, tries the others of :data:`BACKENDS` in turn; when none works it raises
:class:`RenderBackendError` naming each backend and why it failed.
"""

from __future__ import annotations

import os
import sys
from typing import Any

import mujoco

from nh_mujoco import errors

BACKENDS = ("egl", "osmesa")
"""Off-screen backends tried, in order (Linux)."""


class RenderBackendError(errors.NhMujocoError):
    """No off-screen OpenGL backend works on this machine."""


_working: str | None = None


def _context_class(backend: str) -> Any:
    if backend == "egl":
        from mujoco.egl import GLContext
    elif backend == "osmesa":
        from mujoco.osmesa import GLContext
    else:
        raise errors.unknown_name("MUJOCO_GL backend", backend, BACKENDS)
    return GLContext


def _try(model: mujoco.MjModel, height: int, width: int, backend: str, max_geom: int) -> mujoco.Renderer:
    from mujoco.rendering.classic import gl_context
    cls = _context_class(backend)
    saved = gl_context.GLContext
    gl_context.GLContext = cls     # the class mujoco.Renderer instantiates (chosen at import from MUJOCO_GL)
    try:
        renderer = mujoco.Renderer(model, height=height, width=width, max_geom=max_geom)
    finally:
        gl_context.GLContext = saved
    return renderer


def order(requested: str | None = None) -> tuple[str, ...]:
    """Backends to try: ``requested`` (or ``MUJOCO_GL``) first, then the rest of :data:`BACKENDS`."""
    first = (requested or os.environ.get("MUJOCO_GL", "egl") or "egl").lower().strip()
    rest = tuple(b for b in BACKENDS if b != first)
    return ((first,) if first in BACKENDS else ()) + rest


def make_renderer(model: mujoco.MjModel, height: int, width: int, *, max_geom: int = 10000,
                  backends: tuple[str, ...] | None = None) -> mujoco.Renderer:
    """A ``mujoco.Renderer`` of ``model`` on the first off-screen backend that works.

    Raises :class:`RenderBackendError` naming every backend tried and its error."""
    global _working
    tried = backends if backends is not None else order()
    if _working in tried and backends is None:
        tried = (_working,) + tuple(b for b in tried if b != _working)
    failures = []
    for backend in tried:
        try:
            renderer = _try(model, height, width, backend, max_geom)
        except Exception as exc:  # ImportError, RuntimeError, OSError, mujoco.FatalError, GL errors
            if isinstance(exc, ValueError) and "framebuffer" in str(exc):
                raise errors.BadParameterError(str(exc).replace("\n", " ")) from None
            first_line = str(exc).splitlines()[0] if str(exc) else ""
            failures.append(f"MUJOCO_GL={backend}: {type(exc).__name__}: {first_line}")
            continue
        _working = backend
        return renderer
    hint = ("install Mesa's EGL (Debian: apt install libegl1 libgl1-mesa-dri) or OSMesa (libosmesa6)"
            if sys.platform.startswith("linux") else "off-screen rendering needs EGL or OSMesa (Linux)")
    raise RenderBackendError("no off-screen OpenGL backend works: " + "; ".join(failures) + f"; {hint}")


def check() -> str:
    """The off-screen backend that works here (a tiny renderer is made and closed);
    :class:`RenderBackendError` if none does."""
    r = make_renderer(mujoco.MjModel.from_xml_string("<mujoco/>"), 16, 16)
    r.close()
    return str(_working)
