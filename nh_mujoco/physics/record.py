"""The full MuJoCo state of a physics run, recorded for replay (``states.npz``).

A video must show exactly the run that was measured, so rendering never re-runs a controller: the
physics runner records ``qpos`` and ``qvel`` of every run at least ``rate`` times per second of
simulated time (at every control period, and within a period when ``dt > 1 / rate``), together with
the compiled model as MJCF text, and :mod:`nh_mujoco.rendering` replays them.

    rec = StateRecorder(rate=30.0)
    result = simulate_physics(ctrl, q0, options=opt, physics=phy, recorder=rec)
    rec.save(run_dir / "states.npz", i=0)           # one run of the batch
    states = RecordedStates.load(run_dir / "states.npz")

Recording does not change the run: stepping ``k`` physics steps as ``k1 + k2 + ...`` calls is the
same arithmetic as one call (tested bit for bit).
"""

from __future__ import annotations

import dataclasses
import math
import os
import zipfile
from pathlib import Path

import numpy as np

from nh_mujoco import errors

FORMAT = 1
"""Version of the ``states.npz`` layout; a file of another version is refused with a message."""
DEFAULT_RATE = 30.0
"""Default recording rate [Hz]: the default video frame rate."""
KEYS = ("format", "t", "qpos", "qvel", "model_xml", "nq", "nv", "vehicle", "versions")


class StateRecorder:
    """Collects the MuJoCo states of a physics run (N runs) during ``simulate_physics``.

    Args:
      rate: minimum recording rate [Hz] of simulated time (> 0).
    """

    def __init__(self, rate: float = DEFAULT_RATE):
        if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
            raise errors.BadParameterError(f"recording rate must be a finite number of Hz > 0, got {rate!r}")
        self.rate = float(rate)
        self.vehicle = ""
        self.model_xml = ""
        self._t: list[float] = []
        self._qpos: list[np.ndarray] = []
        self._qvel: list[np.ndarray] = []

    # -- filled by the runner ----------------------------------------------------------------------
    def start(self, vehicle: str, model_xml: str) -> None:
        self.vehicle, self.model_xml = vehicle, model_xml
        self._t, self._qpos, self._qvel = [], [], []

    def chunks(self, nstep: int, timestep: float) -> list[int]:
        """Split a control period of ``nstep`` physics steps into the fewest near-equal parts that
        record at >= ``rate`` (every part at most ``1 / rate`` of simulated time)."""
        parts = min(nstep, max(1, math.ceil(nstep * timestep * self.rate - 1e-9)))
        base, extra = divmod(nstep, parts)
        return [base + 1] * extra + [base] * (parts - extra)

    def append(self, t: float, qpos: np.ndarray, qvel: np.ndarray) -> None:
        self._t.append(float(t))
        self._qpos.append(np.array(qpos, dtype=float))
        self._qvel.append(np.array(qvel, dtype=float))

    # -- results -----------------------------------------------------------------------------------
    @property
    def t(self) -> np.ndarray:
        return np.asarray(self._t)

    @property
    def qpos(self) -> np.ndarray:
        """(N, F, nq)"""
        return np.stack(self._qpos, axis=1) if self._qpos else np.zeros((0, 0, 0))

    @property
    def qvel(self) -> np.ndarray:
        """(N, F, nv)"""
        return np.stack(self._qvel, axis=1) if self._qvel else np.zeros((0, 0, 0))

    def states(self, i: int = 0) -> "RecordedStates":
        if not self._t:
            raise errors.BadParameterError("the recorder holds no states: pass it to simulate_physics first")
        return RecordedStates(self.vehicle, self.t, self.qpos[i], self.qvel[i], self.model_xml, _versions())

    def save(self, path: os.PathLike[str] | str, i: int = 0) -> Path:
        return self.states(i).save(path)


def _versions() -> dict[str, str]:
    import importlib.metadata
    out = {}
    for dist in ("nh-mujoco", "mujoco"):
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            out[dist] = "not installed"
    return out


@dataclasses.dataclass(frozen=True)
class RecordedStates:
    """One run's recorded states: times ``t`` (F,) [s], ``qpos`` (F, nq), ``qvel`` (F, nv), the
    compiled model as MJCF text, and the versions that made it."""

    vehicle: str
    t: np.ndarray
    qpos: np.ndarray
    qvel: np.ndarray
    model_xml: str
    versions: dict[str, str]

    def save(self, path: os.PathLike[str] | str) -> Path:
        import json
        path = Path(path)
        with open(path, "wb") as fh:
            np.savez_compressed(fh, format=np.int64(FORMAT), t=self.t, qpos=self.qpos, qvel=self.qvel,
                                model_xml=np.str_(self.model_xml), nq=np.int64(self.qpos.shape[1]),
                                nv=np.int64(self.qvel.shape[1]), vehicle=np.str_(self.vehicle),
                                versions=np.str_(json.dumps(self.versions)))
        return path

    @classmethod
    def load(cls, path: os.PathLike[str] | str) -> "RecordedStates":
        """Read ``states.npz``; :class:`~nh_mujoco.errors.OutputError` naming the file and the problem
        when it is missing, not an npz, incomplete or of another format version."""
        import json
        path = Path(path)
        if not path.is_file():
            raise errors.OutputError(f"{str(path)!r} does not exist: the run directory holds no recorded "
                                     f"MuJoCo states (run it with --video or --record-states)")
        try:
            with np.load(path, allow_pickle=False) as z:
                missing = [k for k in KEYS if k not in z.files]
                if "format" in z.files and int(z["format"]) != FORMAT:
                    raise errors.OutputError(f"{str(path)!r} has states format {int(z['format'])}, this nh_mujoco "
                                             f"reads format {FORMAT}: re-run it with this version")
                if missing:
                    raise errors.OutputError(f"{str(path)!r} is incomplete: missing {', '.join(missing)}")
                out = cls(str(z["vehicle"]), np.array(z["t"]), np.array(z["qpos"]), np.array(z["qvel"]),
                          str(z["model_xml"]), json.loads(str(z["versions"])))
                nq, nv = int(z["nq"]), int(z["nv"])
        except (OSError, ValueError, zipfile.BadZipFile, EOFError) as exc:
            if isinstance(exc, errors.NhMujocoError):
                raise
            raise errors.OutputError(f"{str(path)!r} is not a readable states file: {exc}") from None
        F = len(out.t)
        if F < 1 or out.qpos.shape != (F, nq) or out.qvel.shape != (F, nv) or np.any(np.diff(out.t) < 0):
            raise errors.OutputError(f"{str(path)!r} is inconsistent: t {out.t.shape}, qpos {out.qpos.shape}, "
                                     f"qvel {out.qvel.shape} (nq {nq}, nv {nv})")
        return out
