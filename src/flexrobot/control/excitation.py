"""Trajectories on which controllers are tuned and networks are trained (never the test trajectory).

* :func:`~flexrobot.control.pid.tuning_trajectory`: a small off-centre circle (gains are selected on it).
* :func:`validation_trajectory`: another Lissajous figure (other frequencies, phases and amplitudes) on
  which design choices (the hidden units) are judged and held-out samples are recorded: neither training
  nor test.
* :func:`training_trajectory`: a three-axis Lissajous figure that sweeps the working region of the paper
  circle (box +-0.11 m in X and Y, +-0.03 m in Z about (0, 0, -0.70) m) at several speeds, so that the
  offline-trained network sees the drive angles, rates and accelerations it will meet, instead of
  extrapolating from one circle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FlexrobotError
from ..trajectories import Trajectory
from ..trajectories.base import _ramped_times, ramped_time


@dataclass(frozen=True)
class LissajousTrajectory(Trajectory):
    """P_j(t) = c_j + a_j sin(omega_j tau(t) + phi_j) per axis j, tau the ramped time (starts at rest).

    Attributes
    ----------
    center_m, amplitude_m : tuples of 3 floats
        Centre c and amplitudes a per axis (m).
    omega_rad_s, phase_rad : tuples of 3 floats
        Angular rates (rad/s) and phases (rad) per axis.
    ramp_s : float
        Smooth start: the time runs up from rate 0 to 1 over ``ramp_s`` (0: none).
    name : str
        Shown in results.

    Examples
    --------
    >>> p, v, a = LissajousTrajectory().state(0.0)
    >>> p, v   # starts at rest at the centre (m, m/s)
    (array([ 0. ,  0. , -0.7]), array([0., 0., 0.]))
    """

    center_m: tuple = (0.0, 0.0, -0.70)
    amplitude_m: tuple = (0.11, 0.11, 0.03)
    omega_rad_s: tuple = (2.1, 3.0, 1.3)
    phase_rad: tuple = (0.0, 0.0, 0.0)
    ramp_s: float = 0.5
    name: str = "training-lissajous"

    def __post_init__(self):
        for field in (self.center_m, self.amplitude_m, self.omega_rad_s, self.phase_rad):
            if len(field) != 3:
                raise FlexrobotError("Lissajous trajectory: centre, amplitude, omega and phase need 3 values each")

    def state(self, t: float):
        return self._at(*ramped_time(float(t), self.ramp_s))

    def states(self, times):
        """:meth:`state` at N times at once (vectorised, the same arithmetic): three arrays (N, 3).

        Parameters
        ----------
        times : array_like
            N times (s).

        Examples
        --------
        >>> traj = LissajousTrajectory()
        >>> p, v, a = traj.states([0.2, 1.0])
        >>> all(np.array_equal(x[1], y) for x, y in zip((p, v, a), traj.state(1.0)))
        True
        """
        tau, rate, accel = _ramped_times(np.asarray(times, dtype=float).reshape(-1), self.ramp_s)
        return self._at(tau[:, None], rate[:, None], accel[:, None])

    def _at(self, tau, rate, accel):
        """Position (m), velocity (m/s) and acceleration (m/s^2) at the ramped time ``tau`` (s), its rate and
        acceleration (1/s): scalars, or columns (N, 1) for N rows."""
        c, a = np.asarray(self.center_m, float), np.asarray(self.amplitude_m, float)
        w, ph = np.asarray(self.omega_rad_s, float), np.asarray(self.phase_rad, float)
        arg = w * tau + ph
        s, co = np.sin(arg), np.cos(arg)
        p = c + a * s
        v = a * w * co * rate
        acc = -a * w * w * s * rate**2 + a * w * co * accel
        return p, v, acc


def training_trajectory() -> LissajousTrajectory:
    """The trajectory of the offline training runs (see the module docstring); starts at rest at the
    centre of the working region, sweeps it in about 6 s.

    Examples
    --------
    >>> training_trajectory().name
    'training-lissajous'
    """
    return LissajousTrajectory()


def validation_trajectory() -> LissajousTrajectory:
    """The validation trajectory: a Lissajous figure over the same working region with other frequencies,
    phases and a smaller amplitude than :func:`training_trajectory` (neither training nor test trajectory).

    Examples
    --------
    >>> validation_trajectory().amplitude_m   # m
    (0.09, 0.1, 0.025)
    """
    return LissajousTrajectory(amplitude_m=(0.09, 0.10, 0.025), omega_rad_s=(2.6, 1.7, 2.3),
                               phase_rad=(0.6, 1.1, 0.3), ramp_s=0.4, name="validation-lissajous")
