"""Results files: the summary says how the run ended (status, how far it got), is always valid JSON, and
a directory holds one run (an earlier run's files are removed, summary.json is written last)."""

import json
import os

import numpy as np
import pytest

from flexrobot.results import RUN_FILES, STATUSES, Results


def _results(n=5, status="ok", tau=None):
    t = 1e-3 * np.arange(n)
    tau = np.ones((n, 3)) if tau is None else tau
    p = np.zeros((n, 3))
    return Results(t, tau, p, p + 1e-4, info={"status": status}, extra={"constraint_error_m": np.zeros(n)})


@pytest.mark.parametrize("status,n,expected,stopped", [
    ("ok", 5, "ok", None),
    ("diverged: t = 0.004 s: Newton did not converge", 5, "diverged", "t = 0.004 s: Newton did not converge"),
    ("interrupted: interrupted by SIGINT", 5, "interrupted", "interrupted by SIGINT"),
    ("diverged: t = 0.001 s: NaN", 1, "empty", "t = 0.001 s: NaN"),
    ("ok", 0, "empty", None),
])
def test_status_and_how_far(status, n, expected, stopped):
    s = _results(n, status).summary()
    assert s["status"] == expected and s["status"] in STATUSES and s.get("stopped") == stopped
    assert s["t_reached_s"] == (None if n == 0 else pytest.approx(1e-3 * (n - 1))) and s["samples"] == n


def test_summary_json_is_valid_with_non_finite_torques(tmp_path):
    tau = np.array([[1e297, np.inf, np.nan]] * 3)
    _results(3, "diverged: torque", tau).save(tmp_path)
    summary = json.loads((tmp_path / "summary.json").read_text(), parse_constant=lambda c: pytest.fail(c))
    assert summary["max_abs_torque_Nm"] == [1e297, "inf", "nan"] and summary["status"] == "diverged"


def test_save_replaces_an_earlier_run_and_load_reads_it_back(tmp_path):
    _results(50).save(tmp_path)
    assert sorted(os.listdir(tmp_path)) == sorted(set(RUN_FILES) - {"states.npz", "config.toml"})  # none kept
    (tmp_path / "mine.txt").write_text("kept")
    _results(1, "diverged: at once").save(tmp_path)  # one sample: no plots, and the old plots are gone
    assert sorted(os.listdir(tmp_path)) == ["mine.txt", "results.nc", "summary.json", "timeseries.csv"]
    back = Results.load(tmp_path)
    assert len(back.t_s) == 1 and back.info["status"] == "empty"


def test_summary_is_written_last(tmp_path, monkeypatch):
    import flexrobot.results as results

    order = []
    real = results.atomic_file

    def spy(path):
        order.append(os.path.basename(path))
        return real(path)

    monkeypatch.setattr(results, "atomic_file", spy)
    monkeypatch.setattr(results, "atomic_write", lambda path, text: order.append(os.path.basename(path)))
    _results(1).save(tmp_path)
    assert order == ["timeseries.csv", "results.nc", "summary.json"]


def test_the_fast_reader_gives_what_xarray_reads(tmp_path):
    """Results.read_netcdf (h5py) against xarray's reading of the same file: every array, NaN included, the
    extra columns in their order, and the info."""
    import xarray as xr

    rng = np.random.default_rng(3)
    t = np.arange(50) * 1e-3
    extra = {"energy_J": rng.normal(size=50), "tip_deflection1_m": np.where(t > 0.02, np.nan, t),
             "platform_alpha1_rad": rng.normal(size=50)}
    res = Results(t, rng.normal(size=(50, 3)), rng.normal(size=(50, 3)), rng.normal(size=(50, 3)), extra=extra,
                  info={"status": "diverged: t = 0.049 s: NaN", "controller": "ctc", "load_factor": 3.0})
    path = res.save(tmp_path, plots=False) / "results.nc"
    fast = Results.read_netcdf(path)
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        slow = Results.from_xarray(ds.load())
    for name in ("t_s", "tau_Nm", "p_m", "pd_m"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name))
    assert list(fast.extra) == list(slow.extra) == list(extra)
    for key in extra:
        np.testing.assert_array_equal(fast.extra[key], slow.extra[key])
    assert fast.info == slow.info and (fast.info["status"], fast.info["stopped"]) == ("diverged", "t = 0.049 s: NaN")


def test_the_writer_gives_the_file_xarray_writes(tmp_path):
    """write_netcdf (h5netcdf's API) against xarray's to_netcdf of the same dataset, both read by xarray: the
    same variables, dimensions, coordinates (strings included), attributes (the summary's str / int / float
    entries) and values, NaN included; and the same encoding of the floats (a NaN _FillValue)."""
    import xarray as xr

    from flexrobot.results import write_netcdf

    rng = np.random.default_rng(5)
    t = np.arange(40) * 1e-3
    extra = {"energy_J": rng.normal(size=40), "tip_deflection1_m": np.where(t > 0.02, np.nan, t)}
    res = Results(t, rng.normal(size=(40, 3)), rng.normal(size=(40, 3)), rng.normal(size=(40, 3)), extra=extra,
                  info={"status": "ok", "controller": "asmnn", "load_factor": 3.0, "seed": 7, "wall_s": 1.25})
    ds = res.to_xarray()
    ds.to_netcdf(tmp_path / "xarray.nc", engine="h5netcdf")
    write_netcdf(ds, tmp_path / "ours.nc")
    with xr.open_dataset(tmp_path / "xarray.nc", engine="h5netcdf") as a, \
            xr.open_dataset(tmp_path / "ours.nc", engine="h5netcdf") as b:
        xr.testing.assert_identical(a.load(), b.load())
        assert list(a.variables) == list(b.variables)
        assert b["tau_Nm"].encoding["_FillValue"] != b["tau_Nm"].encoding["_FillValue"]   # NaN, as xarray's
        assert b["axis"].values.tolist() == ["x", "y", "z"] and b["drive"].dtype == a["drive"].dtype
