"""Dynamic-robustness studies: parameter sweeps of closed-loop MuJoCo runs on Dask, resumable Parquet
results, and reports with the boundary where each law stops working.

    nh-mujoco sweep studies/friction.toml --out results/friction            # local Dask cluster
    nh-mujoco sweep studies/friction.toml --out results/friction --resume   # after an interruption
    nh-mujoco sweep studies/friction.toml --out results/f --scheduler tcp://HOST:8786
    nh-mujoco sweep-report results/friction --out reports/studies/friction

(``python -m nh_mujoco.studies`` takes the same arguments.)  Modules, bottom up:
:mod:`~nh_mujoco.studies.canon` (canonical JSON, run-ids), :mod:`~nh_mujoco.studies.keys` (run keys:
namespace, normalisation, routing, checks), :mod:`~nh_mujoco.studies.parse` (study files -> a validated
description), :mod:`~nh_mujoco.studies.expand` (the runs), :mod:`~nh_mujoco.studies.spec` (the entry:
``load_study``, ``parse_study``), :mod:`~nh_mujoco.studies.execute` (one run or a batch -> rows),
:mod:`~nh_mujoco.studies.store` (the Parquet dataset), :mod:`~nh_mujoco.studies.sweep` (Dask execution,
resume), :mod:`~nh_mujoco.studies.report` (analysis; plots, Markdown), :mod:`~nh_mujoco.studies.cli`.
This package sits on top of the api, the physics runner and the comparison
(imports flow one way: nothing below imports it).

**Study file** (TOML; a full example in ``studies/README.md``)::

    [study]
    name = "friction"                         # default: the file name
    description = "..."
    [base]                                    # run keys shared by every run
    t_final = 30.0
    dt = 0.01
    [[case]]                                  # named variants (optional; else [base] names the law)
    name = "car_homogeneous_tv"
    vehicle = "car"
    controller = "homogeneous_tv"
    q0_chained = [0.3, 0.4, 0.2, 0.5]         # or q0 = [...] or an initial set (below)
    [grid]                                    # Cartesian product of every key's list
    friction = [0.05, 0.1, 0.3, 1.0]
    [[zip]]                                   # keys varied together (equal lengths)
    noise.x = [0.0, 0.001]
    noise.y = [0.0, 0.001]
    [sample]                                  # n seeded draws, crossed with the grid
    n = 16
    seed = 1
    wheel_kv = {dist = "uniform", low = 2.0, high = 8.0}     # uniform, loguniform, normal, integers, choice
    [initial]                                 # initial-condition set (or per case: [case.initial])
    coords = "chained"                        # or "physical" (the vehicle's state order)
    points = [[...], [...]]                   # listed (labels = [...] optional); or
    # grid = {x1 = [-1, 1], x2 = 0.0, ...}    # on a grid (every coordinate; a number fixes one); or
    # sample = {n = 64, seed = 3, region = {x1 = [-1, 1], x2 = [-0.5, 0.5], ...}}   # uniform in a box
    seeds = [0, 1, 2]                         # noise seeds (or {count = 3, first = 0})
    [report]
    heatmap = ["latency", "noise.theta"]      # the two axes of the success heatmap
    threshold = 0.5                           # a level works when >= this fraction succeeds
    bins = 6                                  # quantile bins of continuous axes

Run keys, their routing and the run-id: :mod:`nh_mujoco.studies.spec`
(:mod:`~nh_mujoco.studies.keys`).  Runs = cases x initial states x grid x zip groups x samples x seeds,
each with the run config ``{vehicle, controller, q0, q0_chained, params}``; its run-id is the run-id
of its resolved :class:`~nh_mujoco.runs.RunConfig` (:func:`nh_mujoco.studies.keys.run_config`).  Two
runs with the same config are refused (a study lists
every run once).  A key that is both set and swept, or swept twice, is refused.  A model-parameter error
is the key ``true_<length>`` (``true_l = 1.1``: the MJCF's wheelbase differs from the law's ``l``;
``PhysicsOptions.true_lengths``).

**Seeds.** ``seed`` (a physics option; the ``seeds`` axis sets it) seeds the sensor noise of a run:
its stream is ``numpy.random.default_rng([seed, 0])``, alone or as a row of a MuJoCo batch (each row
draws from its own seed), so noisy runs batch like the others.  Noise-free runs do not use the seed.
``[sample]`` draws key k from ``default_rng([seed, h(k)])`` (h: the first 4 bytes of the SHA-256 of
the key's name), so adding a sampled key leaves the others' draws unchanged; ``[initial] sample``
draws the (n, dim) box from ``default_rng([seed])``.

**Results** (``--out``): ``study.json`` and ``parts/*.parquet``, one part per finished chunk, written
atomically, merged into one when every run has a row (:mod:`nh_mujoco.studies.store`); the row
columns are listed in :mod:`nh_mujoco.studies.execute`.  Resume, retries, failures and the run limit
(:data:`nh_mujoco.studies.sweep.RUN_LIMIT`, ``--allow-large``): :mod:`nh_mujoco.studies.sweep`.
Reports: :mod:`nh_mujoco.studies.report`.  Runs are counted from the file (``Study.n_runs``) and
generated one at a time (``Study.iter_runs``), one validated RunConfig per distinct setting.

**Scale.** Measured by ``scripts/bench_sweep.py`` (car, 5 s runs, shared 2-CPU machine): 1.4 s per
run one at a time (the MuJoCo run and its ideal reference), 0.14-0.18 s per run in batches of 8-16;
Dask adds no measurable cost per run once its worker profiler is off (the local cluster turns it off,
:data:`nh_mujoco.studies.sweep.WORKER_CONFIG`), 4-7 s of start-up per sweep.  The shipped studies
(``studies/``) are sized for ~5 minutes on 2 cores; thousands of runs are for a cluster
(``--scheduler``).
"""
