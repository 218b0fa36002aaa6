"""Parameter studies: the Cartesian product of run specifications, each case run once, in parallel.

A sweep takes a base :class:`~flexrobot.runs.RunSpec` and, per swept parameter, a list of values; it runs
every combination once (cached on disk by the case's key, so a rerun with one more value computes only the
new cases), on a local process pool (joblib, ``workers``) or on a Dask cluster (``scheduler``, through
joblib's Dask backend), and writes one dataset with the swept parameters as dimensions::

    OUT/sweep.nc            summary metrics on the dimensions (controller, load, mass_error, ...)
    OUT/cases/KEY/          each case's results (results.nc, timeseries.csv, summary.json)
    OUT/cache/              pretraining recordings and PID tunings shared by the cases

A case that diverges is kept as ``status`` "diverged: ..." (time and cause) with its partial results; it does
not stop the others. The pretraining and tuning runs that cases share run first, once each.

Examples
--------
>>> import tempfile
>>> ds = sweep(tempfile.mkdtemp(), RunSpec(controller="pid-ff", t_end_s=0.01), load=[0.0, 3.0],
...            progress=False, workers=1)
>>> ds["max_dev_mm"].dims
('load', 'axis')
>>> [str(s) for s in ds["status"].values]
['ok', 'ok']
"""

from __future__ import annotations

import itertools
import json
from dataclasses import replace
from pathlib import Path

import numpy as np

from .control.registry import controller_spec
from .errors import FlexrobotError, SimulationError
from .metrics import tail_rms_mm
from .results import Results, write_netcdf
from .control.pid import default_pid_candidates
from .runs import (Run, RunSpec, cached_pretrained_weights, flexible_tau0_samples, network, pid_candidate_cost,
                   record_training_run)

#: Sweepable RunSpec fields -> the type of their values: the only list of them.
PARAMETERS = {"controller": str, "load": float, "mass_error": float, "trajectory": str, "elements": int, "seed": int,
              "t_end_s": float, "feedforward": str, "pretraining_load": float}
#: Sweepable fields whose value may also be None (pretraining_load None: on the test load's robot).
NULLABLE = ("pretraining_load",)


def _check_axes(axes: dict, gains: dict) -> dict:
    out = {}
    for name, values in {**axes, **gains}.items():
        cast = PARAMETERS.get(name, float) if name in axes else float
        if name in axes and name not in PARAMETERS:
            raise FlexrobotError(f"sweep: unknown parameter '{name}' (known: {', '.join(PARAMETERS)}, or gains=)")
        values = list(values) if isinstance(values, (list, tuple, np.ndarray)) else [values]
        if not values:
            raise FlexrobotError(f"sweep: parameter '{name}' has no values")
        checked = []
        for v in values:
            if v is None and name in NULLABLE:
                checked.append(v)
                continue
            if cast is str and not isinstance(v, str):
                raise FlexrobotError(f"sweep: {name} = {v!r}: expected a name")
            if cast in (int, float):
                if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
                    raise FlexrobotError(f"sweep: {name} = {v!r}: expected a number")
                if cast is int and float(v) != int(v):
                    raise FlexrobotError(f"sweep: {name} = {v!r}: expected a whole number")
                v = cast(v)
            checked.append(v)
        if len(set(checked)) != len(checked):
            raise FlexrobotError(f"sweep: parameter '{name}' repeats a value: {values}")
        out[name] = checked
    return out


def cases(base: RunSpec, gains: dict | None = None, **axes) -> list:
    """Every combination of the swept values as (coordinates, RunSpec), in C order of ``axes`` then ``gains``.

    Parameters
    ----------
    base : RunSpec
        The fixed part of every case.
    gains : dict of str -> list, optional
        Controller parameters to sweep.
    **axes
        Swept RunSpec fields (:data:`PARAMETERS`), each a list of values.

    Examples
    --------
    >>> grid = cases(RunSpec(controller="pid-ff"), load=[0.0, 3.0], mass_error=[0.0, 0.1])
    >>> [coords for coords, _ in grid]   # doctest: +NORMALIZE_WHITESPACE
    [{'load': 0.0, 'mass_error': 0.0}, {'load': 0.0, 'mass_error': 0.1},
     {'load': 3.0, 'mass_error': 0.0}, {'load': 3.0, 'mass_error': 0.1}]
    >>> cases(RunSpec(controller="pid-ff"), load=[])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: ...
    """
    gains = gains or {}
    grid = _check_axes(axes, gains)
    names = list(grid)
    out = []
    for combo in itertools.product(*(grid[n] for n in names)):
        coords = dict(zip(names, combo))
        fields = {k: v for k, v in coords.items() if k in axes}
        spec_gains = {**dict(base.gains), **{k: v for k, v in coords.items() if k in gains}}
        out.append((coords, replace(base, **fields, gains=tuple(spec_gains.items()))))
    return out


def _case_dir(out: Path, spec: RunSpec) -> Path:
    return out / "cases" / spec.key()


def _run_case(spec: RunSpec, out: Path, cache_dir: str) -> dict:
    """Run one case into its directory; a divergence is recorded, not raised."""
    from joblib import Memory

    directory = _case_dir(out, spec)
    try:
        res = Run(spec, Memory(cache_dir, verbose=0)).run()
    except SimulationError as err:
        if err.partial is None:
            return {"status": f"diverged: {err}"}
        res = err.partial
    except FlexrobotError as err:
        return {"status": f"failed: {err}"}
    res.save(directory, plots=False)
    return {"status": res.info["status"]}


def _train(func, spec: RunSpec, args: tuple, cache_dir: str) -> None:
    """One training run (a pretraining recording or a PID candidate), into the shared cache."""
    from joblib import Memory

    try:
        Memory(cache_dir, verbose=0).cache(func)(spec, *args)
    except FlexrobotError:
        pass  # the case that needs it reports the error itself


def _fit(spec: RunSpec, measurement: str, n_hidden: int, cache_dir: str) -> None:
    """One offline training of the network on a cached recording, into the shared cache."""
    from joblib import Memory

    try:
        cached_pretrained_weights(Memory(cache_dir, verbose=0), spec, measurement, n_hidden)
    except FlexrobotError:
        pass  # the case that needs it reports the error itself


def _pretraining(spec: RunSpec):
    """(pretraining spec, measurement, hidden units) of a case whose controller is pretrained offline, else None."""
    if not isinstance(spec.controller, str):
        return None
    row, gains = controller_spec(spec.controller), dict(spec.gains)
    if "pretraining" not in row.needs or "weights" in gains:
        return None
    measurement = spec.measurement or gains.get("measurement", row.measurement)
    return spec.pretraining_spec(), measurement, int(gains.get("n_hidden", network().n_hidden))


def _fit_jobs(specs) -> list:
    """The distinct offline trainings (pretraining spec, measurement, hidden units) that ``specs`` need."""
    needs = [need for need in map(_pretraining, specs) if need is not None]
    return list({(pre.key(), measurement, n): (pre, measurement, n) for pre, measurement, n in needs}.values())


def _training_jobs(specs) -> dict:
    """The distinct training runs that ``specs`` need: key -> (function, first argument, other arguments).
    The pretraining recordings, the PID candidates and the nominal flexible runs of the flexible tau_0."""
    jobs = {}
    for spec in specs:
        if not isinstance(spec.controller, str):
            continue
        row = controller_spec(spec.controller)
        measurement = spec.measurement or dict(spec.gains).get("measurement", row.measurement)
        base = spec.training_spec()
        need = _pretraining(spec)
        if need is not None:
            pre, _, _ = need
            jobs[("pretraining", pre.key(), measurement)] = (record_training_run, pre, (measurement,))
        if "tau0" in row.needs and spec.feedforward == "flexible":
            nominal = spec.nominal_config()
            args = (spec.trajectory, spec.t_end_s, spec.step_s)
            key = ("feedforward", nominal.to_toml(), repr(spec.trajectory), spec.t_end_s, spec.step_s)
            jobs[key] = (flexible_tau0_samples, nominal, args)
        if "tuning" in row.needs:
            for j in range(len(default_pid_candidates())):
                jobs[("tuning", base.key(), measurement, j)] = (pid_candidate_cost, base, (measurement, j))
    return jobs


def run_cases(out_dir, specs, workers: int | None = None, scheduler=None, progress: bool = True) -> None:
    """Compute every case of ``specs`` that ``out_dir`` does not hold yet: first the training runs they share
    (once each), then the cases, in parallel; each case into ``out_dir/cases/KEY``.

    Parameters
    ----------
    out_dir : str or Path
        The sweep's directory.
    specs : iterable of RunSpec
        The cases.
    workers : int, optional
        Local worker processes (default: all cores; 1: in this process).
    scheduler : str or dask.distributed.Client, optional
        A Dask scheduler's address (or a client): the cases run on that cluster.
    progress : bool
        Progress bars over the training runs and the cases.

    Examples
    --------
    >>> import tempfile
    >>> out, spec = Path(tempfile.mkdtemp()), RunSpec(controller="pid-ff", t_end_s=0.003)
    >>> run_cases(out, [spec], workers=1, progress=False)
    >>> (out / "cases" / spec.key() / "results.nc").is_file()
    True
    """
    from joblib import delayed

    out = Path(out_dir)
    (out / "cases").mkdir(parents=True, exist_ok=True)
    cache_dir = str(out / "cache")
    todo = list({spec.key(): spec for spec in specs if not (_case_dir(out, spec) / "results.nc").exists()}.values())
    jobs = sorted(_training_jobs(todo).values(), key=lambda job: _expected_cost(job[1], 1.0), reverse=True)
    _parallel([delayed(_train)(func, spec, args, cache_dir) for func, spec, args in jobs],
              workers, scheduler, progress, "training runs")
    _parallel([delayed(_fit)(spec, measurement, n_hidden, cache_dir) for spec, measurement, n_hidden in _fit_jobs(todo)],
              workers, scheduler, progress, "network fits")
    todo.sort(key=lambda spec: _expected_cost(spec, spec.t_end_s), reverse=True)
    _parallel([delayed(_run_case)(spec, out, cache_dir) for spec in todo], workers, scheduler, progress, "cases")


#: the Exudyn plant's cost per simulated second against ours (a 6 s pretraining recording: 12 s against ~1.5 s)
EXUDYN_COST_FACTOR = 10.0


def _expected_cost(spec, t_s: float) -> float:
    """A run's expected cost (our plant's simulated seconds) for the order of a sweep's jobs: the longest first, so
    that the others fill the other workers meanwhile instead of one long job ending the phase alone
    (longest-processing-time-first scheduling; a stable sort keeps the given order among equal costs). ``spec``:
    a RunSpec, or the RobotConfig of a flexible tau_0 job (our model).

    Examples
    --------
    >>> _expected_cost(RunSpec("asmnn", engine="exudyn"), 2.0) > _expected_cost(RunSpec("asmnn"), 3.5)
    True
    """
    return t_s * (EXUDYN_COST_FACTOR if getattr(spec, "engine", "flexrobot") == "exudyn" else 1.0)


def _parallel(jobs, workers, scheduler, progress, desc):
    """Run ``jobs`` (joblib delayed calls) locally or on a Dask cluster, with a progress bar over them."""
    from contextlib import nullcontext

    from joblib import Parallel, parallel_config
    from tqdm import tqdm

    if not jobs:
        return []
    if scheduler is not None:
        from dask.distributed import Client

        client = Client(scheduler) if isinstance(scheduler, str) else scheduler
        context = parallel_config(backend="dask", wait_for_workers_timeout=60)
    else:
        client, context = None, nullcontext()
    try:
        with context:
            runner = Parallel(n_jobs=1 if scheduler is None and workers == 1 else (workers or -1),
                              return_as="generator")
            results = []
            for value in tqdm(runner(jobs), total=len(jobs), desc=desc, unit="case", disable=not progress):
                results.append(value)
    finally:
        if client is not None and isinstance(scheduler, str):
            client.close()
    return results


def sweep(out_dir, base: RunSpec, gains: dict | None = None, workers: int | None = None, scheduler=None,
          progress: bool = True, **axes):
    """Run every combination of the swept parameters and write the sweep's dataset.

    Parameters
    ----------
    out_dir : path
        The sweep's directory (see the module docstring); reused as a cache by a later sweep.
    base : RunSpec
        The fixed part of every case.
    gains : dict of str -> list, optional
        Controller parameters to sweep (e.g. ``{"kp_Nm_rad": [100, 200]}``).
    workers : int, optional
        Local worker processes (default: all cores; 1: in this process).
    scheduler : str or dask.distributed.Client, optional
        A Dask scheduler's address (or a client): the cases run on that cluster.
    progress : bool
        A progress bar over the cases.
    **axes
        Swept RunSpec fields (:data:`PARAMETERS`), each a list of values.

    Returns
    -------
    xarray.Dataset
        Dimensions: the swept parameters (and ``axis``, ``drive``); variables: ``max_dev_mm``, ``rms_dev_mm``,
        ``tail_rms_mm`` (t >= 1 s), ``rms_torque_Nm``, ``settling_time_s``, ``wall_s``, ``status``, ``case`` (the
        case's directory under ``cases/``). Also written to ``OUT/sweep.nc``.

    Examples
    --------
    >>> import tempfile
    >>> ds = sweep(tempfile.mkdtemp(), RunSpec(controller="pid-ff", t_end_s=0.003),
    ...            controller=["pid-ff", "ctc"], progress=False, workers=1)
    >>> ds["rms_torque_Nm"].dims, [str(s) for s in ds["status"].values]
    (('controller', 'drive'), ['ok', 'ok'])
    """
    out = Path(out_dir)
    grid = cases(base, gains, **axes)
    run_cases(out, [spec for _, spec in grid], workers, scheduler, progress)
    dataset = collect(out, grid)
    write_netcdf(dataset, out / "sweep.nc")
    return dataset


def collect(out_dir, grid) -> "xarray.Dataset":
    """The sweep's dataset from the cases' directories (a case without results: status "missing").

    Parameters
    ----------
    out_dir : str or Path
        The sweep's directory.
    grid : list of (dict, RunSpec)
        The cases with their coordinates, as :func:`cases` returns.

    Examples
    --------
    >>> import tempfile
    >>> grid = cases(RunSpec(controller="pid-ff", t_end_s=0.003), load=[0.0, 5.0])
    >>> [str(s) for s in collect(tempfile.mkdtemp(), grid)["status"].values]   # nothing run yet
    ['missing', 'missing']
    """
    import xarray as xr

    out = Path(out_dir)
    names = list(grid[0][0])
    coords = {n: list(dict.fromkeys(c[n] for c, _ in grid)) for n in names}
    shape = tuple(len(coords[n]) for n in names)
    per_axis = {k: np.full(shape + (3,), np.nan) for k in ("max_dev_mm", "rms_dev_mm", "tail_rms_mm", "rms_torque_Nm")}
    scalar = {k: np.full(shape, np.nan) for k in ("settling_time_s", "wall_s")}
    status = np.full(shape, "missing", dtype=object)
    case = np.full(shape, "", dtype=object)
    for c, spec in grid:
        idx = tuple(coords[n].index(c[n]) for n in names)
        case[idx] = spec.key()
        path = _case_dir(out, spec) / "results.nc"
        if not path.exists():
            continue
        res = Results.read_netcdf(path)
        s = res.summary()
        status[idx] = s["status"] + (f": {s['stopped']}" if "stopped" in s else "")
        if len(res.t_s):
            per_axis["max_dev_mm"][idx] = list(s["max_dev_mm"].values())
            per_axis["rms_dev_mm"][idx] = list(s["rms_dev_mm"].values())
            per_axis["tail_rms_mm"][idx] = tail_rms_mm(res)
            per_axis["rms_torque_Nm"][idx] = s["rms_torque_Nm"]
        st = res.info.get("settling_time_s")
        scalar["settling_time_s"][idx] = np.nan if st is None else st
        scalar["wall_s"][idx] = res.info.get("wall_s", np.nan)
    dims = tuple(names)
    units = {"max_dev_mm": ("mm", "max |p - p_d| per axis"), "rms_dev_mm": ("mm", "RMS platform error per axis"),
             "tail_rms_mm": ("mm", "RMS platform error per axis for t >= 1 s"),
             "rms_torque_Nm": ("N m", "RMS drive torque per chain"),
             "settling_time_s": ("s", "settling time into the 0.5 mm band (NaN: never)"),
             "wall_s": ("s", "wall time of the case")}
    data = {}
    for k, v in per_axis.items():
        data[k] = (dims + (("drive",) if k == "rms_torque_Nm" else ("axis",)), v,
                   {"units": units[k][0], "long_name": units[k][1]})
    for k, v in scalar.items():
        data[k] = (dims, v, {"units": units[k][0], "long_name": units[k][1]})
    data["status"] = (dims, status.astype(str), {"long_name": "ok, or diverged: time and cause"})
    data["case"] = (dims, case.astype(str), {"long_name": "the case's directory under cases/"})
    all_coords = {n: (n, coords[n]) for n in names}
    all_coords.update({"axis": ("axis", ["x", "y", "z"]), "drive": ("drive", [1, 2, 3])})
    base = grid[0][1].describe()
    attrs = {"swept": json.dumps(names), "base_spec": json.dumps(base, default=str)}
    return xr.Dataset(data, coords=all_coords, attrs=attrs)


__all__ = ["PARAMETERS", "cases", "collect", "run_cases", "sweep"]
