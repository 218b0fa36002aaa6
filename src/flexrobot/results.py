"""Results of a simulation, and their self-describing files: ``timeseries.csv``, ``summary.json``, PNG plots.

``timeseries.csv`` has one row per output sample (1 ms by default) with unit-suffixed column names;
``summary.json`` records the figures of merit together with what produced them (engine, config, load,
mesh, wall time, steps); ``results.nc`` (NetCDF through xarray, :meth:`Results.to_xarray`) holds both, with
units and long names as attributes: ``xarray.open_dataset("results.nc")`` is all a reader needs;
``states.npz`` (t_s, q every :data:`STATES_EVERY_S`) and ``config.toml`` keep what ``flexrobot animate``
needs to draw the run without running it again. The summary says how the run ended: ``status`` is one of
:data:`STATUSES`, ``t_reached_s`` the last sample's time. Every file is written atomically
(:mod:`flexrobot.output`), ``summary.json`` last: a directory with a ``summary.json`` holds one whole (or
marked) run, never a mix with an earlier one.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .output import atomic_file, atomic_write, json_safe, json_text, output_directory

#: Interval (s) at which runs keep their full coordinates q in ``states`` (for drawing, not for analysis).
STATES_EVERY_S = 0.01

#: How a run ended: ran to its end; stopped by a divergence (NaN, Newton failure, outside the envelope);
#: stopped by a signal; no step completed (whatever stopped it, ``stopped`` says what).
STATUSES = ("ok", "diverged", "interrupted", "empty")

#: The files :meth:`Results.save` writes (those of an earlier run in the directory are removed first).
RUN_FILES = ("summary.json", "timeseries.csv", "results.nc", "states.npz", "config.toml", "torques.png",
             "deviation.png")

BASE_COLUMNS = ("t_s", "tau1_Nm", "tau2_Nm", "tau3_Nm", "px_m", "py_m", "pz_m", "pdx_m", "pdy_m", "pdz_m")


@dataclass
class Results:
    """Time series of one run: drive torques, actual and desired platform centre.

    Attributes
    ----------
    t_s : ndarray (n,)
        Sample times (s).
    tau_Nm : ndarray (n, 3)
        Drive torques of chains 1, 2, 3 about +t_i (N m).
    p_m, pd_m : ndarray (n, 3)
        Actual and desired platform centre (m).
    info : dict
        What produced the run (engine, config name, load, mesh, wall time, steps, status).
    extra : dict of str -> ndarray (n,)
        Further columns (unit-suffixed names), e.g. constraint error or tip deflection.
    states : dict
        The full coordinates at a reduced rate, for drawing the run (:mod:`flexrobot.animation`):
        ``t_s`` (k,), ``q`` (k, n) and ``rigid`` (bool); empty if the engine does not give them.
    config_toml : str or None
        The robot that produced the run (its complete TOML), saved as ``config.toml``.

    Examples
    --------
    >>> t = np.array([0.0, 0.001, 0.002])
    >>> p = np.array([[0.1, 0.0, -0.7]] * 3)
    >>> res = Results(t, np.zeros((3, 3)), p + [0.0, 0.0, 0.001], p, info={"status": "ok"})
    >>> res.summary()["max_dev_mm"]
    {'x': 0.0, 'y': 0.0, 'z': 1.0000000000000009}
    """

    t_s: np.ndarray
    tau_Nm: np.ndarray
    p_m: np.ndarray
    pd_m: np.ndarray
    info: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    states: dict = field(default_factory=dict)
    config_toml: str | None = None

    @property
    def deviation_mm(self) -> np.ndarray:
        """p - p_d per axis (mm), (n, 3).

        Examples
        --------
        >>> res = Results(np.zeros(1), np.zeros((1, 3)), np.array([[0.002, 0.0, 0.0]]), np.zeros((1, 3)))
        >>> res.deviation_mm
        array([[2., 0., 0.]])
        """
        return 1e3 * (self.p_m - self.pd_m)

    def summary(self) -> dict:
        """Figures of merit: max and RMS deviation per axis (mm), RMS and max torque per chain (N m), and how
        the run ended: ``status`` (one of :data:`STATUSES`), ``stopped`` (why, if not ok), ``t_reached_s``.

        Examples
        --------
        >>> t = np.array([0.0, 0.001])
        >>> res = Results(t, np.ones((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)),
        ...               info={"status": "diverged: t = 0.001 s: NaN"})
        >>> s = res.summary()
        >>> s["status"], s["stopped"], s["rms_torque_Nm"], s["t_reached_s"]
        ('diverged', 't = 0.001 s: NaN', [1.0, 1.0, 1.0], 0.001)
        """
        dev = self.deviation_mm
        axes = ("x", "y", "z")
        out = dict(self.info)
        word, _, reason = str(self.info.get("status", "ok")).partition(":")
        out["status"] = "empty" if len(self.t_s) < 2 else word.strip()
        if reason.strip():
            out["stopped"] = reason.strip()
        if len(self.t_s):
            with np.errstate(over="ignore", invalid="ignore"):  # a diverged run's figures may be inf or NaN
                out["max_dev_mm"] = {a: float(np.max(np.abs(dev[:, i]))) for i, a in enumerate(axes)}
                out["rms_dev_mm"] = {a: float(np.sqrt(np.mean(dev[:, i] ** 2))) for i, a in enumerate(axes)}
                out["rms_torque_Nm"] = [float(x) for x in np.sqrt(np.mean(self.tau_Nm**2, axis=0))]
                out["max_abs_torque_Nm"] = [float(x) for x in np.max(np.abs(self.tau_Nm), axis=0)]
            out["t_end_s"] = float(self.t_s[-1])
        out["t_reached_s"] = float(self.t_s[-1]) if len(self.t_s) else None
        out["samples"] = int(len(self.t_s))
        return out

    def save(self, out_dir, plots: bool = True) -> Path:
        """Write ``timeseries.csv``, ``results.nc``, ``states.npz`` and ``config.toml`` (if the run kept them),
        the PNG plots (optional, if there are two samples or more) and, last, ``summary.json`` into
        ``out_dir``, each atomically, after removing the files of an earlier run.

        Parameters
        ----------
        out_dir : str or Path
            The output directory (created if needed).
        plots : bool
            Write ``torques.png`` and ``deviation.png``.

        Examples
        --------
        >>> import tempfile
        >>> res = Results(np.array([0.0, 0.001]), np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))
        >>> out = res.save(tempfile.mkdtemp(), plots=False)
        >>> sorted(p.name for p in out.iterdir())
        ['results.nc', 'summary.json', 'timeseries.csv']
        """
        out = output_directory(out_dir, RUN_FILES)
        cols = list(BASE_COLUMNS) + list(self.extra)
        data = np.column_stack([self.t_s, self.tau_Nm, self.p_m, self.pd_m] + [self.extra[k] for k in self.extra])
        with atomic_file(out / "timeseries.csv") as tmp:
            np.savetxt(tmp, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
        with atomic_file(out / "results.nc") as tmp:
            _write_netcdf_variables(tmp, *self._netcdf_variables())
        if self.states:
            with atomic_file(out / "states.npz") as tmp:
                with open(tmp, "wb") as fh:
                    np.savez_compressed(fh, **self.states)
        if self.config_toml is not None:
            atomic_write(out / "config.toml", self.config_toml)
        if plots and len(self.t_s) > 1:
            from .plots import plot_deviation, plot_torques

            plot_torques(self, out / "torques.png")
            plot_deviation(self, out / "deviation.png")
        atomic_write(out / "summary.json", json_text(self.summary()))
        return out

    def to_xarray(self):
        """The run as an :class:`xarray.Dataset`: time series on ``t_s``, units and long names as variable
        attributes, the summary (what produced the run and its figures of merit) as JSON in ``attrs["summary"]``
        and its scalar entries as attributes of their own.

        Examples
        --------
        >>> import numpy as np
        >>> res = Results(np.arange(3) * 1e-3, np.zeros((3, 3)), np.zeros((3, 3)), np.zeros((3, 3)), info={"status": "ok"})
        >>> ds = res.to_xarray()
        >>> ds["tau_Nm"].attrs["units"], ds.attrs["status"]
        ('N m', 'ok')
        """
        import xarray as xr

        coords, data, attrs = self._netcdf_variables()
        return xr.Dataset(data, coords=coords, attrs=attrs)

    def _netcdf_variables(self):
        """The coordinates, data variables (each ``name: (dims, values, attrs)``, as ``xarray.Dataset`` takes
        them) and global attributes of :meth:`to_xarray`'s dataset and of ``results.nc``."""
        coords = {"t_s": (("t_s",), self.t_s, {"units": "s", "long_name": "time"}),
                  "drive": (("drive",), np.array([1, 2, 3]), {"long_name": "chain (drive) number"}),
                  "axis": (("axis",), np.array(["x", "y", "z"]), {"long_name": "global axis"})}
        data = {
            "tau_Nm": (("t_s", "drive"), self.tau_Nm, {"units": "N m", "long_name": "drive torque about +t_i"}),
            "p_m": (("t_s", "axis"), self.p_m, {"units": "m", "long_name": "platform centre"}),
            "pd_m": (("t_s", "axis"), self.pd_m, {"units": "m", "long_name": "desired platform centre"}),
        }
        for key, values in self.extra.items():
            name, _, unit = key.rpartition("_")
            data[key] = (("t_s",), np.asarray(values), {"units": _UNITS.get(unit, unit), "long_name": name.replace("_", " ")})
        summary = self.summary()
        attrs = {"summary": json_text(summary), "conventions": "flexrobot results: SI units, see 'units'"}
        attrs.update({k: v for k, v in json_safe(summary).items()
                      if isinstance(v, (str, int, float)) and not isinstance(v, bool)})
        return coords, data, attrs

    @classmethod
    def from_xarray(cls, ds) -> "Results":
        """The inverse of :meth:`to_xarray`.

        Parameters
        ----------
        ds : xarray.Dataset
            A dataset written by :meth:`to_xarray` (e.g. ``xarray.open_dataset("results.nc")``).

        Examples
        --------
        >>> res = Results(np.array([0.0, 0.001]), np.ones((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))
        >>> back = Results.from_xarray(res.to_xarray())
        >>> bool(np.array_equal(back.tau_Nm, res.tau_Nm)), back.info["samples"]
        (True, 2)
        """
        info = json.loads(ds.attrs.get("summary", "{}"), parse_constant=float)
        extra = {k: ds[k].values for k in ds.data_vars if k not in ("tau_Nm", "p_m", "pd_m")}
        return cls(ds["t_s"].values, ds["tau_Nm"].values, ds["p_m"].values, ds["pd_m"].values, info=info, extra=extra)

    @classmethod
    def read_netcdf(cls, path) -> "Results":
        """Read a ``results.nc`` that :meth:`save` wrote: the same arrays and info as
        ``Results.from_xarray(xarray.open_dataset(path))``, read with h5py (a NetCDF4 file is an HDF5 file, one
        dataset per variable) without xarray's decoding layer, about 30x faster: a sweep's dataset and the
        report read hundreds of them.

        Parameters
        ----------
        path : str or Path
            The file.

        Examples
        --------
        >>> import tempfile
        >>> res = Results(np.array([0.0, 0.001]), np.ones((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)),
        ...               extra={"energy_J": np.array([0.0, 0.5])})
        >>> back = Results.read_netcdf(res.save(tempfile.mkdtemp(), plots=False) / "results.nc")
        >>> back.extra["energy_J"], back.info["status"]
        (array([0. , 0.5]), 'ok')
        """
        import h5py

        with h5py.File(path, "r") as h5:
            summary = h5.attrs.get("summary", "{}")
            info = json.loads(summary.decode() if isinstance(summary, bytes) else summary, parse_constant=float)
            arrays = {name: h5[name][()] for name in h5 if name not in ("drive", "axis")}  # creation order
        extra = {k: v for k, v in arrays.items() if k not in ("t_s", "tau_Nm", "p_m", "pd_m")}
        return cls(arrays["t_s"], arrays["tau_Nm"], arrays["p_m"], arrays["pd_m"], info=info, extra=extra)

    @classmethod
    def load(cls, out_dir) -> "Results":
        """Read back a directory written by :meth:`save`.

        Parameters
        ----------
        out_dir : str or Path
            The run's output directory.

        Examples
        --------
        >>> import tempfile
        >>> res = Results(np.array([0.0, 0.001]), np.ones((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)),
        ...               extra={"energy_J": np.array([0.0, 0.5])})
        >>> back = Results.load(res.save(tempfile.mkdtemp(), plots=False))
        >>> back.extra["energy_J"], back.info["status"]
        (array([0. , 0.5]), 'ok')
        """
        out = Path(out_dir)
        res = cls.read_netcdf(out / "results.nc")
        if (out / "states.npz").is_file():
            with np.load(out / "states.npz") as npz:
                res.states = {k: npz[k] for k in npz.files}
        if (out / "config.toml").is_file():
            res.config_toml = (out / "config.toml").read_text()
        return res



#: Unit suffixes of column names -> units.
_UNITS = {"m": "m", "J": "J", "Nm": "N m", "s": "s", "rad": "rad", "kg": "kg"}


def write_netcdf(ds, path) -> None:
    """Write a dataset whose coordinates are all dimension coordinates (as :func:`~flexrobot.sweep.collect`
    makes) to a NetCDF4 file, with h5py: the file that ``ds.to_netcdf(path, engine="h5netcdf")`` writes, in a
    fifth of the time (h5netcdf's bookkeeping costs about 5 ms per variable). The one writer of the package's
    NetCDF files (:meth:`Results.save` hands it its variables without building the dataset: importing xarray
    costs a command about a second).

    The layout is NetCDF4's on HDF5 (NetCDF Users Guide, "NetCDF-4 format"; as h5netcdf and netCDF-C write it):
    each dimension a coordinate dataset made an HDF5 dimension scale (``CLASS``, ``NAME``) with its
    ``_Netcdf4Dimid``; every variable's dimensions attached as scales (``DIMENSION_LIST``) and listed by id in
    ``_Netcdf4Coordinates``; floats with a NaN ``_FillValue``; strings variable-length UTF-8; numeric attributes
    1-D arrays; attribute and link creation order tracked; the root's ``_NCProperties``.

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset.
    path : str or Path
        The file (overwritten).

    Examples
    --------
    >>> import tempfile, xarray as xr
    >>> res = Results(np.array([0.0, 0.001]), np.ones((2, 3)), np.zeros((2, 3)), np.zeros((2, 3)))
    >>> path = Path(tempfile.mkdtemp()) / "results.nc"
    >>> write_netcdf(res.to_xarray(), path)
    >>> xr.open_dataset(path, engine="h5netcdf")["tau_Nm"].attrs["units"]
    'N m'
    """
    def parts(names):
        return {name: (ds[name].dims, ds[name].values, ds[name].attrs) for name in names}

    _write_netcdf_variables(path, parts(ds.coords), parts(ds.data_vars), ds.attrs)


def _write_netcdf_variables(path, coords: dict, data: dict, attrs: dict) -> None:
    """:func:`write_netcdf`'s file from its parts, each variable ``name: (dims, values, attrs)``: the
    coordinates, the data variables and the global attributes. The variables are written coordinates first;
    the dimensions are numbered as xarray numbers them, in order of first use among the data variables, then
    the coordinates."""
    import h5py

    variables = {**coords, **data}
    dim_ids = {}
    for dims, _, _ in [*data.values(), *coords.values()]:
        for name in dims:
            dim_ids.setdefault(name, len(dim_ids))
    bare = [name for name in dim_ids if name not in variables]
    if bare:
        raise ValueError(f"write_netcdf: dimension {bare[0]!r} has no coordinate")
    properties = f"version=2,flexrobot={_version()},hdf5={h5py.version.hdf5_version},h5py={h5py.__version__}"
    with h5py.File(path, "w", track_order=True) as f:
        f.attrs["_NCProperties"] = np.array(properties, dtype=h5py.string_dtype("ascii", len(properties)))
        for key, value in attrs.items():
            f.attrs[key] = _netcdf_attribute(value)
        scales = {}
        for name, (dims, values, var_attrs) in variables.items():
            values = np.asarray(values)
            if values.dtype.kind == "U":
                dset = f.create_dataset(name, data=values.astype(object), dtype=h5py.string_dtype(), track_order=True)
            else:
                fill = np.nan if values.dtype.kind == "f" else None
                dset = f.create_dataset(name, data=values, fillvalue=fill, track_order=True)
            if name in dim_ids:
                dset.make_scale(name)
                scales[name] = dset
            else:
                for axis, dim in enumerate(dims):
                    dset.dims[axis].attach_scale(scales[dim])
            if dims:  # a coordinate's own id; on a data variable its first dimension's, as netCDF-C writes it
                dset.attrs["_Netcdf4Dimid"] = np.int32(dim_ids[dims[0]])
                dset.attrs["_Netcdf4Coordinates"] = np.array([dim_ids[d] for d in dims], dtype=np.int32)
            if values.dtype.kind == "f":
                dset.attrs["_FillValue"] = np.array([np.nan], dtype=values.dtype)
            for key, value in var_attrs.items():
                dset.attrs[key] = _netcdf_attribute(value)


def _netcdf_attribute(value):
    """An attribute as NetCDF stores it: a string as a (variable-length UTF-8) string, anything else a 1-D array."""
    return value if isinstance(value, str) else np.atleast_1d(np.asarray(value))


def _version() -> str:
    from . import __version__

    return __version__
