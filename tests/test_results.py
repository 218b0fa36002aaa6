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


@pytest.mark.parametrize("writer", ["Results.save", "write_netcdf"])
def test_the_writer_gives_the_file_xarray_writes(tmp_path, writer):
    """Results.save (the writer on the run's variables, no dataset) and write_netcdf (on the dataset) against
    xarray's to_netcdf of the run's dataset, both read by xarray: the same variables, dimensions, coordinates
    (strings included), attributes (the summary's str / int / float entries) and values, NaN included; the
    same encoding of the floats (a NaN _FillValue); and the same file at the HDF5 level."""
    import xarray as xr

    from flexrobot.results import write_netcdf

    rng = np.random.default_rng(5)
    t = np.arange(40) * 1e-3
    extra = {"energy_J": rng.normal(size=40), "tip_deflection1_m": np.where(t > 0.02, np.nan, t)}
    res = Results(t, rng.normal(size=(40, 3)), rng.normal(size=(40, 3)), rng.normal(size=(40, 3)), extra=extra,
                  info={"status": "ok", "controller": "asmnn", "load_factor": 3.0, "seed": 7, "wall_s": 1.25})
    ds = res.to_xarray()
    ds.to_netcdf(tmp_path / "xarray.nc", engine="h5netcdf")
    if writer == "write_netcdf":
        write_netcdf(ds, tmp_path / "ours.nc")
    else:
        (res.save(tmp_path / "run", plots=False) / "results.nc").rename(tmp_path / "ours.nc")
    with xr.open_dataset(tmp_path / "xarray.nc", engine="h5netcdf") as a, \
            xr.open_dataset(tmp_path / "ours.nc", engine="h5netcdf") as b:
        xr.testing.assert_identical(a.load(), b.load())
        assert list(a.variables) == list(b.variables)
        assert b["tau_Nm"].encoding["_FillValue"] != b["tau_Nm"].encoding["_FillValue"]   # NaN, as xarray's
        assert b["axis"].values.tolist() == ["x", "y", "z"] and b["drive"].dtype == a["drive"].dtype
    assert hdf5_layout(tmp_path / "ours.nc") == hdf5_layout(tmp_path / "xarray.nc")


def hdf5_layout(path) -> dict:
    """Every object of a NetCDF4 file at the HDF5 level, as NetCDF-C reads it: per dataset its dtype, shape, fill
    value, creation-order tracking and attributes with their HDF5 types (the dimension scales it is attached to by name, the datasets
    referencing a scale as (name, axis) pairs); the root's attributes (``_NCProperties``: a fixed-length string, its
    version field)."""
    import h5py

    def value(v):  # NaN equal to NaN
        return repr(v.tolist() if hasattr(v, "tolist") else v)

    def attributes(obj):
        out = {}
        for key, v in obj.attrs.items():
            if key == "DIMENSION_LIST":
                v = [f[refs[0]].name for refs in v]
            elif key == "REFERENCE_LIST":
                v = sorted((f[ref].name, int(axis)) for ref, axis in v)
            out[key] = (obj.attrs.get_id(key).dtype.str, value(v))
            if key == "_NCProperties":  # the writer's name and versions differ
                out[key] = (out[key][0][:2], value(v.split(b",")[0]))
        return out

    with h5py.File(path, "r") as f:
        plist = f.id.get_create_plist()
        layout = {"/": (plist.get_link_creation_order(), plist.get_attr_creation_order(), attributes(f))}
        for name, dset in f.items():
            layout[name] = (dset.dtype.str, dset.shape, value(dset.fillvalue), dset.is_scale,
                            dset.id.get_create_plist().get_attr_creation_order(), attributes(dset))
    return layout


def test_the_writer_writes_a_sweeps_dataset_as_xarray_does(tmp_path):
    """A sweep's dataset (string coordinates, 2-D string and float variables, a NaN): the same file, to
    xarray and at the HDF5 level."""
    import xarray as xr

    from flexrobot.results import write_netcdf

    ds = xr.Dataset(
        {"max_dev_mm": (("controller", "load", "axis"), np.arange(12.0).reshape(2, 2, 3), {"units": "mm"}),
         "status": (("controller", "load"), np.array([["ok", "diverged"], ["ok", "ok"]])),
         "wall_s": (("controller", "load"), np.array([[1.5, np.nan], [0.5, 2.0]]))},
        coords={"controller": ["pid", "asmnn"], "load": [0.0, 3.0], "axis": ["x", "y", "z"]},
        attrs={"title": "sweep", "cases": 4})
    ds.to_netcdf(tmp_path / "xarray.nc", engine="h5netcdf")
    write_netcdf(ds, tmp_path / "ours.nc")
    with xr.open_dataset(tmp_path / "ours.nc", engine="h5netcdf") as b:
        xr.testing.assert_identical(ds, b.load())
    assert hdf5_layout(tmp_path / "ours.nc") == hdf5_layout(tmp_path / "xarray.nc")
    # the data's dimensions in another order than the coordinates': xarray numbers them by the data
    other = xr.Dataset({"m": (("axis", "load"), np.zeros((3, 2)))}, coords={"load": [0.0, 3.0], "axis": ["x", "y", "z"]})
    other.to_netcdf(tmp_path / "xarray2.nc", engine="h5netcdf")
    write_netcdf(other, tmp_path / "ours2.nc")
    assert hdf5_layout(tmp_path / "ours2.nc") == hdf5_layout(tmp_path / "xarray2.nc")


def test_the_writer_refuses_a_dimension_without_coordinate(tmp_path):
    import xarray as xr

    from flexrobot.results import write_netcdf

    with pytest.raises(ValueError, match="dimension 'sample' has no coordinate"):
        write_netcdf(xr.Dataset({"x": (("sample",), np.zeros(3))}), tmp_path / "bare.nc")
