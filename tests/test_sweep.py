"""Sweeps: the Cartesian product, the per-case cache, divergence kept as a status, the Dask path, bad input."""

import numpy as np
import pytest
import xarray as xr
from joblib import Memory

import flexrobot.sweep as sweep_module
from flexrobot.cli import main
from flexrobot.errors import FlexrobotError
from flexrobot.runs import RunSpec
from flexrobot.sweep import cases, sweep

BASE = RunSpec(controller="pid-ff", t_end_s=0.02)


def test_the_product_of_the_swept_values():
    grid = cases(BASE, gains={"kp_Nm_rad": [100.0, 200.0]}, controller=["pid-ff", "ctc"], load=[0, 3])
    assert len(grid) == 8
    coords, spec = grid[-1]
    assert coords == {"controller": "ctc", "load": 3.0, "kp_Nm_rad": 200.0}
    assert spec.controller == "ctc" and spec.load == 3.0 and dict(spec.gains) == {"kp_Nm_rad": 200.0}
    assert len({s.key() for _, s in grid}) == 8


@pytest.mark.parametrize("axes, match", [
    ({"payload": [1.0]}, "unknown parameter 'payload'"),
    ({"load": []}, "no values"),
    ({"load": ["heavy"]}, "expected a number"),
    ({"elements": [2.5]}, "whole number"),
    ({"controller": [3]}, "expected a name"),
    ({"load": [1.0, 1.0]}, "repeats"),
    ({"controller": ["lqr"]}, "unknown controller"),
])
def test_bad_sweep_input_is_refused(axes, match):
    with pytest.raises(FlexrobotError, match=match):
        cases(BASE, **axes)


@pytest.mark.slow
def test_a_rerun_computes_only_the_new_cases_and_a_divergence_is_kept(tmp_path, monkeypatch):
    calls = []
    real = sweep_module._run_case

    def counting(spec, out, cache_dir):
        calls.append(spec.key())
        return real(spec, out, cache_dir)

    monkeypatch.setattr(sweep_module, "_run_case", counting)
    first = sweep(tmp_path, BASE, load=[0.0], gains={"kd_Nm_s_rad": [50.0]}, workers=1, progress=False)
    assert len(calls) == 1 and str(first["status"].values[0, 0]) == "ok"
    # one more load, and a derivative gain that makes the loop diverge within a step
    ds = sweep(tmp_path, BASE, load=[0.0, 3.0], gains={"kd_Nm_s_rad": [50.0, 1e6]}, workers=1, progress=False)
    assert len(calls) == 1 + 3  # (0, 50) was computed before: same spec, same case
    status = ds["status"].values
    assert status[0, 0] == "ok" and status[1, 0] == "ok"
    assert "t = 0 s: drive torque" in status[0, 1] and "outside the envelope" in status[0, 1]  # stopped, kept
    assert ds["max_dev_mm"].dims == ("load", "kd_Nm_s_rad", "axis")
    assert ds["max_dev_mm"].attrs["units"] == "mm"
    reread = xr.open_dataset(tmp_path / "sweep.nc", engine="h5netcdf")
    np.testing.assert_array_equal(reread["max_dev_mm"].values, ds["max_dev_mm"].values)
    case = xr.open_dataset(tmp_path / "cases" / str(ds["case"].values[1, 0]) / "results.nc", engine="h5netcdf")
    assert case.attrs["load_factor"] == 3.0 and case["tau_Nm"].attrs["units"] == "N m"
    # the payload the nominal model does not know makes the platform fall further in the first 20 ms
    # (observed 0.085 mm unloaded, 1.44 mm with 3x payload)
    z = ds["max_dev_mm"].sel(axis="z").values
    assert z[0, 0] < 0.17 and 0.72 < z[1, 0] < 2.9


@pytest.mark.slow
def test_the_same_sweep_on_a_dask_cluster(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        with distributed.Client(cluster) as client:
            ds = sweep(tmp_path / "dask", BASE, controller=["pid-ff", "ctc"], scheduler=client, progress=False)
    local = sweep(tmp_path / "local", BASE, controller=["pid-ff", "ctc"], workers=1, progress=False)
    assert list(ds["status"].values) == ["ok", "ok"]
    np.testing.assert_allclose(ds["max_dev_mm"].values, local["max_dev_mm"].values, rtol=0, atol=0)


@pytest.mark.parametrize("argv, match", [
    (["--load", "0,,3"], "--load"),
    (["--load", "zero"], "--load"),
    (["--controller", "lqr"], "unknown controller"),
    (["--gain", "kp"], "--gain"),
])
def test_bad_sweep_options_give_one_line(tmp_path, capsys, argv, match):
    args = ["sweep", "--controller", "pid-ff", "--t-end", "0.01", "--out", str(tmp_path), "--quiet"]
    for i in range(0, len(argv), 2):
        if argv[i] in args:
            args[args.index(argv[i]) + 1] = argv[i + 1]
        else:
            args += argv[i:i + 2]
    with pytest.raises(SystemExit) as exit_info:
        code = main(args)
        raise SystemExit(code)
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert match in err[-1] and "Traceback" not in "\n".join(err)


def test_feedforward_and_pretraining_load_are_swept_and_share_their_training_runs():
    grid = cases(RunSpec(controller="asmnn", t_end_s=0.02), feedforward=["rigid", "flexible"],
                 pretraining_load=[0.0, None], load=[0.0, 5.0])
    assert len(grid) == 8 and len({s.key() for _, s in grid}) == 8
    jobs = sweep_module._training_jobs([s for _, s in grid])
    # recordings: the unloaded robot (shared by every train-once case and the per-load case at 0) and k = 5
    assert sorted(spec.robot().payload.load_factor for k, (_, spec, _) in jobs.items() if k[0] == "pretraining") == [0.0, 5.0]
    # one nominal flexible run: the nominal model does not know the payload
    assert sum(k[0] == "feedforward" for k in jobs) == 1
    with pytest.raises(FlexrobotError, match="feedforward 'stiff'"):
        cases(BASE, feedforward=["stiff"])


def test_cases_on_one_recording_share_one_network_fit(tmp_path, monkeypatch):
    """The offline training runs once per (recording, hidden units), not once per case; the cases' weights
    are those of a fit made outside the sweep."""
    import flexrobot.runs as runs_module

    fits = []
    real = runs_module.fit_recording

    def counting(recording, n_hidden=5, **train):
        fits.append(n_hidden)
        return real(recording, n_hidden, **train)

    monkeypatch.setattr(runs_module, "fit_recording", counting)
    base = RunSpec(controller="asmnn", t_end_s=0.005, t_record_s=0.02, elements=2)
    grid = cases(base, load=[0.0, 3.0], gains={"n_hidden": [3, 5]})
    assert len(sweep_module._fit_jobs([s for _, s in grid])) == 2  # one recording (unloaded), two networks
    sweep(tmp_path, base, load=[0.0, 3.0], gains={"n_hidden": [3, 5]}, workers=1, progress=False)
    assert sorted(fits) == [3, 5]
    spec = dict((tuple(c.values()), s) for c, s in grid)[(3.0, 3)]
    fresh = runs_module.pretrained_weights(spec.pretraining_spec(), "fused", 3)
    # (a str location, as the sweep: joblib keeps a Path location as another cache, without its "joblib" folder)
    cached = runs_module.cached_pretrained_weights(Memory(str(tmp_path / "cache"), verbose=0), spec.pretraining_spec(),
                                                   "fused", 3)
    np.testing.assert_array_equal(cached, fresh)
    assert sorted(fits) == [3, 3, 5]  # the fresh fit; the cached one was read (the cases' measurement: fused)


def test_the_cases_run_on_all_cores_by_default(monkeypatch):
    import joblib

    seen = []

    class Recording(joblib.Parallel):
        def __init__(self, n_jobs=None, **kwargs):
            seen.append(n_jobs)
            super().__init__(n_jobs=1, **kwargs)

    monkeypatch.setattr(joblib, "Parallel", Recording)
    jobs = [joblib.delayed(abs)(-1), joblib.delayed(abs)(-2)]
    assert sweep_module._parallel(jobs, None, None, False, "cases") == [1, 2]
    assert sweep_module._parallel(jobs, 1, None, False, "cases") == [1, 2]
    assert sweep_module._parallel(jobs, 3, None, False, "cases") == [1, 2]
    assert seen == [-1, 1, 3]  # joblib's -1: one process per core (os.cpu_count(), the machine's 2 here)
