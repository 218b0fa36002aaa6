"""The trajectory concept and the analytic trajectories: circles (paper Eq. 35, SPEC section 5), a hold, a
rest-to-rest line along the quintic motion law S(x) = 10x^3 - 15x^4 + 6x^5.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import TrajectoryError


class Trajectory:
    """Base class of every desired trajectory: subclasses implement :meth:`state`.

    Attributes
    ----------
    name : str
        Recorded with the results.
    duration_s : float or None
        Time (s) after which the trajectory is at rest at its last point; None if it never ends.

    Examples
    --------
    A trajectory of one's own needs only :meth:`state`:

    >>> class Still(Trajectory):
    ...     name = "still"
    ...     def state(self, t):
    ...         return np.array([0.0, 0.0, -0.7]), np.zeros(3), np.zeros(3)
    >>> Still().position(1.0)
    array([ 0. ,  0. , -0.7])
    """

    name = "trajectory"
    duration_s = None

    def state(self, t: float):
        """Platform centre, velocity and acceleration ((3,) each; m, m/s, m/s^2) at time ``t`` (s).

        Parameters
        ----------
        t : float
            Time (s).

        Examples
        --------
        >>> p, v, a = CircleTrajectory().state(0.0)
        >>> p, a   # m, m/s^2: centripetal
        (array([ 0.1,  0. , -0.7]), array([-0.4,  0. ,  0. ]))
        """
        raise NotImplementedError

    def position(self, t: float) -> np.ndarray:
        """Platform centre (3,) in m at time ``t`` (s).

        Parameters
        ----------
        t : float
            Time (s).

        Examples
        --------
        >>> HoldTrajectory(point_m=(0.0, 0.05, -0.7)).position(3.0)
        array([ 0.  ,  0.05, -0.7 ])
        """
        return self.state(t)[0]

    def states(self, times):
        """:meth:`state` at N times at once: three arrays (N, 3). Subclasses may vectorise it.

        Parameters
        ----------
        times : array_like
            N times (s).

        Examples
        --------
        >>> p, v, a = HoldTrajectory().states([0.0, 0.5, 1.0])
        >>> p.shape, float(abs(v).max())
        ((3, 3), 0.0)
        """
        out = [self.state(t) for t in np.asarray(times, dtype=float)]
        return tuple(np.array([s[j] for s in out], dtype=float).reshape(-1, 3) for j in range(3))


def smooth_step(x):
    """The quintic motion law of SPEC section 5, S(x) = 10x^3 - 15x^4 + 6x^5, and S', S'' (x clipped to [0, 1]).

    S rises from 0 to 1 with S' = S'' = 0 at both ends: a rest-to-rest move along it is C2 at its ends.

    Parameters
    ----------
    x : float or array_like
        Normalised time t / T (-).

    Examples
    --------
    >>> [float(s) for s in smooth_step(0.5)]  # S, S', S'' at x = 0.5
    [0.5, 1.875, 0.0]
    """
    x = np.clip(x, 0.0, 1.0)
    return (10 * x**3 - 15 * x**4 + 6 * x**5, 30 * x**2 - 60 * x**3 + 30 * x**4, 60 * x - 180 * x**2 + 120 * x**3)


def ramped_time(t: float, ramp_s: float):
    """The start-up ramp of SPEC section 5: a clock tau(t) whose rate rises as S(t / ramp_s) from 0 to 1.

    tau = ramp_s I(t / ramp_s) during the ramp, I(x) = 2.5x^4 - 3x^5 + x^6 (the integral of S), and
    t - ramp_s / 2 after it; a motion written in tau starts at rest and reaches its rate C2-smoothly.

    Parameters
    ----------
    t : float
        Time (s).
    ramp_s : float
        Duration of the ramp (s); 0 or less for none.

    Returns
    -------
    tau_s, tau_dot, tau_ddot_1_s : float
        The ramped time (s), its rate (-) and its acceleration (1/s); (t, 1, 0) without a ramp.

    Examples
    --------
    >>> ramped_time(0.25, 0.5)
    (0.0390625, 0.5, 3.75)
    >>> ramped_time(2.0, 0.5)
    (1.75, 1.0, 0.0)
    """
    if ramp_s <= 0.0:
        return t, 1.0, 0.0
    if t >= ramp_s:
        return t - 0.5 * ramp_s, 1.0, 0.0
    x = max(t, 0.0) / ramp_s
    s, ds, _ = smooth_step(x)
    return ramp_s * (2.5 * x**4 - 3.0 * x**5 + x**6), float(s), float(ds) / ramp_s


def _ramped_times(t, ramp_s: float):
    """:func:`ramped_time` at N times ``t`` (N,), vectorised: three arrays (N,)."""
    if ramp_s <= 0.0:
        return t, np.ones_like(t), np.zeros_like(t)
    x = np.clip(t / ramp_s, 0.0, 1.0)
    s, ds, _ = smooth_step(x)
    after = t >= ramp_s
    return (np.where(after, t - 0.5 * ramp_s, ramp_s * (2.5 * x**4 - 3.0 * x**5 + x**6)), np.where(after, 1.0, s),
            np.where(after, 0.0, ds / ramp_s))


#: Motion laws of rest-to-rest moves by name (the ``law`` key of a TOML segment).
MOTION_LAWS = {"quintic": smooth_step}


@dataclass(frozen=True)
class CircleTrajectory(Trajectory):
    """Horizontal circle P = (x_c + r cos phase, y_c + r sin phase, z) (paper Eq. 35).

    With ``ramp_s`` = 0 the rate is ``omega_rad_s`` from t = 0 (the paper's circle, which starts with a
    velocity jump); with ``ramp_s`` > 0 the rate rises as omega S(t / ramp_s), S(x) = 10x^3 - 15x^4 + 6x^5,
    so the motion starts at rest (the smooth-start circle of SPEC section 5). With ``duration_s`` the circle
    stops there (at rest after it), over the mirrored ramp omega S((duration_s - t) / stop_ramp_s) if
    ``stop_ramp_s`` > 0 (else abruptly). The phase starts at ``start_angle_rad``.

    Parameters
    ----------
    radius_m : float
        Radius r (m).
    omega_rad_s : float
        Angular rate omega after the ramp (rad/s).
    height_m : float
        Height z of the circle's plane (m).
    ramp_s : float
        Duration of the start ramp (s); 0 starts at full speed.
    center_xy_m : tuple of float
        Centre (x_c, y_c) (m).
    name : str
        Recorded with the results.
    start_angle_rad : float
        Phase at t = 0 (rad).
    stop_ramp_s : float
        Duration of the stop ramp before ``duration_s`` (s).
    duration_s : float, optional
        Time at which the circle stops (s); None for an endless circle.

    Examples
    --------
    >>> circle = CircleTrajectory(radius_m=0.05, ramp_s=0.5, stop_ramp_s=0.5, duration_s=2.0)
    >>> circle.state(2.5)[1] + 0.0   # m/s: at rest after its end
    array([0., 0., 0.])
    """

    radius_m: float = 0.1
    omega_rad_s: float = 2.0
    height_m: float = -0.7
    ramp_s: float = 0.0
    center_xy_m: tuple = (0.0, 0.0)
    name: str = "circle"
    start_angle_rad: float = 0.0
    stop_ramp_s: float = 0.0
    duration_s: float | None = None

    def __post_init__(self):
        if self.duration_s is None and self.stop_ramp_s != 0.0:
            raise TrajectoryError("circle: a stop ramp needs a duration")
        if self.duration_s is not None and not self.duration_s >= self.ramp_s + self.stop_ramp_s:
            raise TrajectoryError(f"circle: duration {self.duration_s:g} s is shorter than its ramps "
                                  f"({self.ramp_s:g} s + {self.stop_ramp_s:g} s)")

    def _phases(self, t):
        """Phase (rad), its rate (rad/s) and acceleration (rad/s^2) at the times ``t`` (N,)."""
        w = self.omega_rad_s
        tau, rate, accel = _ramped_times(t, self.ramp_s)
        phase, rate, accel = w * tau, w * rate, w * accel
        if self.duration_s is None:
            return phase, rate, accel
        end, ts = self.duration_s, self.stop_ramp_s
        total = w * (end - 0.5 * self.ramp_s - 0.5 * ts)
        tau_end, rate_end, accel_end = _ramped_times(end - t, ts)  # the start ramp mirrored in time
        stopping = t > end - ts
        stopped = stopping & (t >= end)
        phase = np.where(stopped, total, np.where(stopping, total - w * tau_end, phase))
        rate = np.where(stopped, 0.0, np.where(stopping, w * rate_end, rate))
        accel = np.where(stopped, 0.0, np.where(stopping, -w * accel_end, accel))
        return phase, rate, accel

    def _phase(self, t):
        w, tr = self.omega_rad_s, self.ramp_s
        if self.duration_s is not None and t > self.duration_s - self.stop_ramp_s:
            end, ts = self.duration_s, self.stop_ramp_s
            total = w * (end - 0.5 * tr - 0.5 * ts)
            if t >= end:
                return total, 0.0, 0.0
            tau, rate, accel = ramped_time(end - t, ts)  # the start ramp mirrored in time
            return total - w * tau, w * rate, -w * accel
        tau, rate, accel = ramped_time(t, tr)
        return w * tau, w * rate, w * accel

    def state(self, t: float):
        """Point on the circle, its velocity and acceleration ((3,) each; m, m/s, m/s^2).

        Parameters
        ----------
        t : float
            Time (s).

        Examples
        --------
        >>> CircleTrajectory().state(np.pi / 4)[0].round(9) + 0.0   # a quarter turn at 2 rad/s
        array([ 0. ,  0.1, -0.7])
        """
        ph, w, a = self._phase(float(t))
        ph = ph + self.start_angle_rad
        c, s = np.cos(ph), np.sin(ph)
        r = self.radius_m
        p = np.array([self.center_xy_m[0] + r * c, self.center_xy_m[1] + r * s, self.height_m])
        v = np.array([-r * s * w, r * c * w, 0.0])
        acc = np.array([-r * (s * a + c * w * w), r * (c * a - s * w * w), 0.0])
        return p, v, acc

    def states(self, times):
        """:meth:`state` at N times at once, vectorised (its numbers; :meth:`state` stays scalar code, 20x faster
        for one time): three arrays (N, 3) (m, m/s, m/s^2).

        Parameters
        ----------
        times : array_like
            N times (s).

        Examples
        --------
        >>> p, v, a = CircleTrajectory().states([0.0, np.pi / 4])
        >>> p.round(9) + 0.0, v[0] + 0.0   # a quarter turn at 2 rad/s; 0.2 m/s along +y at the start
        (array([[ 0.1,  0. , -0.7],
               [ 0. ,  0.1, -0.7]]), array([0. , 0.2, 0. ]))
        """
        t = np.asarray(times, dtype=float).reshape(-1)
        ph, w, a = self._phases(t)
        ph = ph + self.start_angle_rad
        c, s, r = np.cos(ph), np.sin(ph), self.radius_m
        zero = np.zeros_like(t)
        p = np.stack([self.center_xy_m[0] + r * c, self.center_xy_m[1] + r * s, np.full_like(t, self.height_m)], axis=1)
        v = np.stack([-r * s * w, r * c * w, zero], axis=1)
        acc = np.stack([-r * (s * a + c * w * w), r * (c * a - s * w * w), zero], axis=1)
        return p, v, acc


@dataclass(frozen=True)
class HoldTrajectory(Trajectory):
    """Stay at one point.

    Parameters
    ----------
    point_m : tuple of float
        The point (m).
    name : str
        Recorded with the results.
    duration_s : float
        Time after which it is "at rest at its last point" (s): from the start.

    Examples
    --------
    >>> HoldTrajectory().state(0.0)[0]
    array([ 0.1,  0. , -0.7])
    """

    point_m: tuple = (0.1, 0.0, -0.7)
    name: str = "hold"
    duration_s: float = 0.0

    def state(self, t: float):
        """The point, zero velocity and zero acceleration ((3,) each; m, m/s, m/s^2).

        Parameters
        ----------
        t : float
            Time (s), unused.

        Examples
        --------
        >>> HoldTrajectory().state(7.0)[2]
        array([0., 0., 0.])
        """
        return np.array(self.point_m, dtype=float), np.zeros(3), np.zeros(3)


@dataclass(frozen=True)
class RestToRest(Trajectory):
    """Straight line from ``start_m`` to ``end_m`` in ``duration_s``, P = start + (end - start) S(t / T),
    at rest before, at both ends and after (S: a law of :data:`MOTION_LAWS`, default the quintic).

    Parameters
    ----------
    start_m, end_m : tuple of float
        Start and end points (m).
    duration_s : float
        Duration T of the move (s).
    law : str
        A key of :data:`MOTION_LAWS`.
    name : str
        Recorded with the results.

    Examples
    --------
    >>> line = RestToRest(start_m=(0.0, 0.0, -0.7), end_m=(0.1, 0.0, -0.7), duration_s=1.0)
    >>> line.position(0.5)
    array([ 0.05,  0.  , -0.7 ])
    """

    start_m: tuple
    end_m: tuple
    duration_s: float
    law: str = "quintic"
    name: str = "line"

    def __post_init__(self):
        if np.shape(self.start_m) != (3,) or np.shape(self.end_m) != (3,):
            raise TrajectoryError("line: start and end need 3 coordinates (m)")
        if not self.duration_s > 0.0:
            raise TrajectoryError(f"line: duration {self.duration_s!r} s must be > 0")
        if self.law not in MOTION_LAWS:
            raise TrajectoryError(f"line: unknown motion law {self.law!r} (known: {', '.join(MOTION_LAWS)})")

    def state(self, t: float):
        """Point on the line, its velocity and acceleration ((3,) each; m, m/s, m/s^2).

        Parameters
        ----------
        t : float
            Time (s).

        Examples
        --------
        >>> line = RestToRest(start_m=(0.0, 0.0, -0.7), end_m=(0.1, 0.0, -0.7), duration_s=1.0)
        >>> line.state(0.5)[1]   # m/s: the peak speed, 1.875 x the mean
        array([0.1875, 0.    , 0.    ])
        """
        return tuple(a[0] for a in self.states([t]))

    def states(self, times):
        """:meth:`state` at N times at once, vectorised: three arrays (N, 3) (m, m/s, m/s^2).

        Parameters
        ----------
        times : array_like
            N times (s).

        Examples
        --------
        >>> line = RestToRest(start_m=(0.0, 0.0, -0.7), end_m=(0.1, 0.0, -0.7), duration_s=1.0)
        >>> line.states([0.0, 1.0, 2.0])[0][:, 0]   # x (m): held at the end
        array([0. , 0.1, 0.1])
        """
        x = np.asarray(times, dtype=float) / self.duration_s
        s, ds, dds = MOTION_LAWS[self.law](x)
        a, d = np.asarray(self.start_m, dtype=float), np.subtract(self.end_m, self.start_m, dtype=float)
        return (a + np.outer(s, d), np.outer(ds, d) / self.duration_s, np.outer(dds, d) / self.duration_s**2)


def _fmt(x) -> str:
    return "(" + ", ".join(f"{c:.4g}" for c in x) + ")"


def _read(path: Path) -> str:
    try:
        return path.read_text()
    except OSError as err:
        raise TrajectoryError(f"{path}: cannot read the trajectory file ({err.strerror or err})") from None
