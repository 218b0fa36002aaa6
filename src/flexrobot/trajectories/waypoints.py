"""Timed waypoints (a CSV file), interpolated C2 through every waypoint at its time, held after the last.

One row per waypoint, velocity columns optional::

    t_s,x_m,y_m,z_m
    0.0,0.10,0.00,-0.70
    1.0,0.00,0.10,-0.70
    1.5,0.00,0.10,-0.70    # a repeated point is a stop: at rest from t = 1.0 to 1.5 s
    2.5,-0.05,0.00,-0.68
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from ..errors import TrajectoryError
from .base import Trajectory, _read


def _hermite_quintic(t, p, v, a) -> PPoly:
    """The piecewise quintic through (p, v, a) at the knots ``t``: C2 by construction (each piece is fixed by
    position, velocity and acceleration at both of its ends)."""
    from scipy.interpolate import PPoly  # here: scipy.interpolate costs ~0.6 s to import, and few runs read a CSV

    h = np.diff(t)[:, None]
    dp, v0, v1, a0, a1 = p[1:] - p[:-1], h * v[:-1], h * v[1:], h * h * a[:-1], h * h * a[1:]
    c = np.stack((  # coefficients of s^5 ... s^0, s = (t - t_k) / h
        6 * dp - 3 * v0 - 3 * v1 - 0.5 * a0 + 0.5 * a1,
        -15 * dp + 8 * v0 + 7 * v1 + 1.5 * a0 - a1,
        10 * dp - 6 * v0 - 4 * v1 - 1.5 * a0 + 0.5 * a1,
        0.5 * a0, v0, p[:-1],
    ))
    return PPoly(c / h[None] ** np.arange(5, -1, -1)[:, None, None], t)


def _c3_accelerations(t, p, v):
    """Knot accelerations of a run of knots given positions and velocities: zero at the run's ends, and at
    the interior knots those that make the jerk of :func:`_hermite_quintic` continuous (a diagonally
    dominant tridiagonal system: the third derivative at each end of a piece is linear in its data)."""
    from scipy.linalg import solve_banded

    n = len(t)
    acc = np.zeros_like(p)
    if n < 3:
        return acc
    h = np.diff(t)
    hl, hr = h[:-1], h[1:]
    jerk_r = (60 * (p[2:] - p[1:-1]) - 36 * hr[:, None] * v[1:-1] - 24 * hr[:, None] * v[2:]) / hr[:, None] ** 3
    jerk_l = (60 * (p[1:-1] - p[:-2]) - 24 * hl[:, None] * v[:-2] - 36 * hl[:, None] * v[1:-1]) / hl[:, None] ** 3
    bands = np.zeros((3, n - 2))
    bands[0, 1:] = -3 / hr[:-1]
    bands[1] = 9 / hl + 9 / hr
    bands[2, :-1] = -3 / hl[1:]
    acc[1:-1] = solve_banded((1, 1), bands, jerk_r - jerk_l)
    return acc


def _runs(stop):
    """Index ranges [i, j] of consecutive knots between stops (``stop``: bool per knot; both ends are stops)."""
    idx = np.flatnonzero(stop)
    return list(zip(idx[:-1], idx[1:]))


class WaypointTrajectory(Trajectory):
    """Through timed waypoints, continuous in position, velocity and acceleration, held after the last one.

    The scheme: the knots where the motion is at rest (the first and last waypoint, and every repeated
    point, which is a stop) split the waypoints into runs. Without velocities, each run is the quintic
    interpolating spline (C4) with v = a = 0 at its ends (``scipy.interpolate.make_interp_spline``, k = 5):
    a quintic rather than a cubic because its acceleration can vanish at the ends, so the rest before and
    after, and the stops, join it C2. With velocities, a knot with v = 0 is a stop; the accelerations at
    the others are chosen to make the jerk continuous (:func:`_c3_accelerations`). Either way the curve is
    the piecewise quintic Hermite interpolant of (p, v, a) at the knots, C2 by construction, and passes
    through every waypoint at its time.

    Parameters
    ----------
    times_s : array (n,)
        Strictly increasing times, n >= 2.
    points_m : array (n, 3)
        Platform-centre positions.
    velocities_m_s : array (n, 3), optional
        Velocities at the waypoints (default: rest at the ends and at stops, the spline's elsewhere).
    name : str
        Recorded with the results.

    Examples
    --------
    >>> traj = WaypointTrajectory([0.0, 1.0, 2.0], [[0.1, 0, -0.7], [0, 0.1, -0.72], [-0.05, 0, -0.7]])
    >>> traj.position(1.0)
    array([ 0.  ,  0.1 , -0.72])
    >>> traj.state(2.5)[1]  # held after the last waypoint
    array([0., 0., 0.])
    """

    def __init__(self, times_s, points_m, velocities_m_s=None, name: str = "waypoints"):
        t = np.asarray(times_s, dtype=float)
        p = np.asarray(points_m, dtype=float)
        if t.ndim != 1 or len(t) < 2 or p.shape != (len(t), 3):
            raise TrajectoryError("waypoints: need n >= 2 times and an (n, 3) array of points")
        if velocities_m_s is not None and np.shape(velocities_m_s) != p.shape:
            raise TrajectoryError("waypoints: the velocities must be an (n, 3) array like the points")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
            raise TrajectoryError("waypoints: times and points must be finite")
        if np.any(np.diff(t) <= 0):
            raise TrajectoryError("waypoints: times must be strictly increasing")
        self.name = name
        if velocities_m_s is None:
            from scipy.interpolate import make_interp_spline

            v, a = np.zeros_like(p), np.zeros_like(p)
            repeated = np.all(p[1:] == p[:-1], axis=1)
            stop = np.concatenate(([True], repeated)) | np.concatenate((repeated, [True]))
            for i, j in _runs(stop):
                if j - i >= 2:
                    zero = [(1, np.zeros(3)), (2, np.zeros(3))]
                    spline = make_interp_spline(t[i:j + 1], p[i:j + 1], k=5, bc_type=(zero, zero))
                    v[i:j + 1], a[i:j + 1] = spline(t[i:j + 1], 1), spline(t[i:j + 1], 2)
        else:
            v = np.asarray(velocities_m_s, dtype=float)
            if not np.all(np.isfinite(v)):
                raise TrajectoryError("waypoints: velocities must be finite")
            a = np.zeros_like(p)
            stop = np.all(v == 0.0, axis=1)
            stop[[0, -1]] = True
            for i, j in _runs(stop):
                a[i:j + 1] = _c3_accelerations(t[i:j + 1], p[i:j + 1], v[i:j + 1])
        self.times_s, self.points_m, self.velocities_m_s, self.accelerations_m_s2 = t, p, v, a
        self.duration_s = float(t[-1])
        self._poly = _hermite_quintic(t, p, v, a)
        self._d1, self._d2 = self._poly.derivative(1), self._poly.derivative(2)

    def states(self, times):
        """Positions, velocities and accelerations at N times: three arrays (N, 3) (m, m/s, m/s^2).

        Parameters
        ----------
        times : array_like
            N times (s); before the first waypoint and after the last the motion is held.

        Examples
        --------
        >>> traj = WaypointTrajectory([0.0, 1.0], [[0.0, 0.0, -0.7], [0.1, 0.0, -0.7]])
        >>> traj.states([0.5, 2.0])[0][:, 0]   # x (m)
        array([0.05, 0.1 ])
        """
        t = np.asarray(times, dtype=float).reshape(-1)
        tc = np.clip(t, self.times_s[0], self.times_s[-1])
        moving = (t == tc)[:, None]  # held at the first / last point outside the waypoints' span
        p = np.where((t <= self.times_s[0])[:, None], self.points_m[0], self._poly(tc))
        p = np.where((t >= self.times_s[-1])[:, None], self.points_m[-1], p)
        return p, np.where(moving, self._d1(tc), 0.0), np.where(moving, self._d2(tc), 0.0)

    def state(self, t: float):
        """Position, velocity and acceleration at one time ((3,) each; m, m/s, m/s^2).

        Parameters
        ----------
        t : float
            Time (s).

        Examples
        --------
        >>> traj = WaypointTrajectory([0.0, 1.0], [[0.0, 0.0, -0.7], [0.1, 0.0, -0.7]])
        >>> traj.state(0.0)[1]   # m/s: at rest at the first waypoint
        array([0., 0., 0.])
        """
        return tuple(a[0] for a in self.states([t]))


_REQUIRED_COLUMNS = ("t_s", "x_m", "y_m", "z_m")
_VELOCITY_COLUMNS = ("vx_m_s", "vy_m_s", "vz_m_s")


def load_waypoints(path) -> WaypointTrajectory:
    """A :class:`WaypointTrajectory` from a CSV file with columns ``t_s,x_m,y_m,z_m`` and optionally
    ``vx_m_s,vy_m_s,vz_m_s`` (blank lines and lines starting with ``#`` are skipped; ``#`` starts a comment).

    Parameters
    ----------
    path : str or Path
        The CSV file.

    Raises
    ------
    TrajectoryError
        Naming the file and the line: missing or unknown column, non-numeric or non-finite cell, times that
        do not increase, fewer than 2 rows.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "move.csv"
    >>> _ = path.write_text("t_s,x_m,y_m,z_m\\n0,0.1,0,-0.7\\n1.5,0,0.05,-0.68\\n")
    >>> load_waypoints(path).position(1.5)
    array([ 0.  ,  0.05, -0.68])
    """
    path = Path(path)
    lines = _read(path).splitlines()
    rows = [(n, line.split("#", 1)[0]) for n, line in enumerate(lines, start=1)]
    rows = [(n, cells) for n, text in rows if text.strip()
            for cells in csv.reader([text], skipinitialspace=True)]
    if not rows:
        raise TrajectoryError(f"{path}: empty file (need a header t_s,x_m,y_m,z_m and at least 2 rows)")
    header_line, header = rows[0]
    header = [c.strip() for c in header]
    for col in header:
        if col not in _REQUIRED_COLUMNS + _VELOCITY_COLUMNS:
            raise TrajectoryError(f"{path}: line {header_line}: unknown column '{col}' (known: "
                                  f"{', '.join(_REQUIRED_COLUMNS + _VELOCITY_COLUMNS)})")
        if header.count(col) > 1:
            raise TrajectoryError(f"{path}: line {header_line}: column '{col}' appears twice")
    for col in _REQUIRED_COLUMNS:
        if col not in header:
            raise TrajectoryError(f"{path}: line {header_line}: missing column '{col}' "
                                  f"(need {','.join(_REQUIRED_COLUMNS)})")
    given = [c for c in _VELOCITY_COLUMNS if c in header]
    if given and len(given) < 3:
        missing = [c for c in _VELOCITY_COLUMNS if c not in header]
        raise TrajectoryError(f"{path}: line {header_line}: missing column '{missing[0]}' "
                              "(give all three velocity columns or none)")
    values = []
    for n, cells in rows[1:]:
        if len(cells) != len(header):
            raise TrajectoryError(f"{path}: line {n}: {len(cells)} values for {len(header)} columns")
        row = {}
        for col, cell in zip(header, cells):
            try:
                row[col] = float(cell)
            except ValueError:
                raise TrajectoryError(f"{path}: line {n}, column {col}: '{cell.strip()}' is not a number") from None
            if not math.isfinite(row[col]):
                raise TrajectoryError(f"{path}: line {n}, column {col}: {cell.strip()} is not finite")
        if values and not row["t_s"] > values[-1][1]["t_s"]:
            raise TrajectoryError(f"{path}: line {n}: t_s = {row['t_s']:g} does not come after "
                                  f"{values[-1][1]['t_s']:g} on line {values[-1][0]} (times must increase)")
        values.append((n, row))
    if len(values) < 2:
        raise TrajectoryError(f"{path}: {len(values)} waypoint(s); need at least 2")
    table = {c: np.array([r[c] for _, r in values]) for c in header}
    velocities = np.column_stack([table[c] for c in _VELOCITY_COLUMNS]) if given else None
    return WaypointTrajectory(table["t_s"], np.column_stack([table[c] for c in _REQUIRED_COLUMNS[1:]]),
                              velocities, name=path.name)
