"""Study files: TOML loading, validation and expansion into runs with stable run-ids (the public entry).

    from nh_mujoco.studies.spec import load_study
    study = load_study("studies/friction.toml")       # parsed, counted and every run checked
    study.n_runs, study.runs[0].run_id, study.runs[0].config
    big = load_study("big.toml", check=False)         # parsed and counted only (big.n_runs: no run built)
    for run in big.iter_runs(): ...                   # the runs, one at a time (checked as they come)

The file format is documented in the package docstring (:mod:`nh_mujoco.studies`) and in
``studies/README.md``.  In short: ``[study]`` (name, description), ``[base]`` (run keys shared by every
run), ``[[case]]`` (named variants: vehicle, law, gains, initial states), and the axes: ``[grid]``
(Cartesian product), ``[[zip]]`` (keys varied together), ``[sample]`` (seeded random draws),
``[initial]`` (initial-condition sets: listed, on a grid, or sampled in a box) and ``seeds``.

A *run key* is one of (for the run's vehicle and law; ``nh-mujoco list`` prints the names):

* ``vehicle``, ``controller``, ``q0`` (physical state order) or ``q0_chained``;
* ``friction`` (ground mu);
* :class:`~nh_mujoco.ideal.SimOptions` fields: ``t_final``, ``dt`` (control period, zero-order hold),
  ``substeps``, ``tol``, ``practical_radius``, ``final_window``, ``blowup`` (not ``mode``: MuJoCo runs
  are sampled-data);
* ``noise.<state>``: standard deviation of the seeded sensor noise on that measured state;
* controller gains, kinematic model parameters (lengths: they set the law's model *and* the MJCF),
  ``true_<length>`` (the MJCF's true length where it differs from the law's: a model-parameter
  error, ``PhysicsOptions.true_lengths``), servo limits
  (:class:`~nh_mujoco.servo.ServoLimits` fields), MJCF parameters
  (:func:`nh_mujoco.physics.parameter_names`: ``wheel_kv``, ``steer_kp``, ``solref``, ...) and the
  physics options ``timestep``, ``integrator``, ``latency`` (control periods), ``seed`` (noise seed),
  ``settle_time`` — the run keys of ``--set`` (:mod:`nh_mujoco.runs.keys`).

The **run config** of a run is ``{"vehicle", "controller", "q0", "q0_chained", "params"}`` where
``params`` holds every run key the study sets for it (base, case and axis values), each value
normalised to the type of its default (``1`` -> ``1.0`` for a float key, tuples as lists).  Its
**run-id** is the run-id of its resolved :class:`~nh_mujoco.runs.RunConfig` (every key, package
defaults included; :meth:`~nh_mujoco.runs.RunConfig.run_id`): the same run gives the same id whatever
the order of the keys in the file, the case name, the run's position in the study or whether the study
spells out a default.

Every error names the file, the table and the key, and what is allowed (typed errors of
:mod:`nh_mujoco.errors`).  Each run's values are checked before anything runs (gains, servo limits,
physics options and the MJCF are built once per distinct setting); an initial state that the vehicle
cannot realise or that lies in a singular set is a run outcome (a row with status ``error``), not a
study error.

The work is done by, bottom up: :mod:`~nh_mujoco.studies.canon` (canonical JSON, run-ids),
:mod:`~nh_mujoco.studies.keys` (run keys: namespace, normalisation, routing, checks),
:mod:`~nh_mujoco.studies.parse` (TOML data -> a validated description) and
:mod:`~nh_mujoco.studies.expand` (the runs); this module re-exports their public names.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from nh_mujoco import errors
from nh_mujoco.studies.canon import canonical_json
from nh_mujoco.studies.expand import RunDigest, RunSpec, Study, batch_key, count_runs, expand, ideal_key
from nh_mujoco.studies.keys import (
    IC_KEYS,
    IDENTITY_KEYS,
    REFUSED,
    Namespace,
    check_run,
    namespace,
    normalize,
    physical_q0,
    run_config,
)
from nh_mujoco.studies.parse import DISTRIBUTIONS, NAME_RE, TOP_LEVEL, Axis, ReportOptions, StudyFile, parse

__all__ = ["DISTRIBUTIONS", "IC_KEYS", "IDENTITY_KEYS", "NAME_RE", "REFUSED", "TOP_LEVEL", "Axis", "Namespace",
           "ReportOptions", "RunDigest", "RunSpec", "Study", "StudyFile", "batch_key", "canonical_json", "check_run",
           "count_runs", "ideal_key", "load_study", "namespace", "normalize", "parse_study", "physical_q0",
           "run_config"]


def load_study(path: str | Path, *, check: bool = True) -> Study:
    """Read and expand a study file; typed errors name the file, the table and the key.  ``check``:
    validate every run now (:meth:`Study.check`, one pass over them); else only the file is validated
    and the runs are counted, each checked when iterated."""
    p = Path(path)
    try:
        text = p.read_text()
    except FileNotFoundError:
        raise errors.BadParameterError(f"study file {str(p)!r} not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise errors.BadParameterError(f"study file {str(p)!r} cannot be read: {exc}") from None
    return parse_study(text, source_name=str(p), default_name=p.stem, check=check)


def parse_study(text: str, *, source_name: str = "<study>", default_name: str = "study",
                check: bool = True) -> Study:
    """Parse TOML ``text`` into a :class:`Study` (see the module docstring; ``check`` as :func:`load_study`)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise errors.BadParameterError(f"{source_name}: not valid TOML: {exc}") from None
    study = expand(parse(data, source_name, default_name, text))
    if check:
        study.check()
    return study
