"""Input shaping of the reference: zero-vibration impulse sequences (Singer and Seering 1990).

A shaper is a sequence of impulses A_i at times t_i (sum A_i = 1); the shaped reference is the reference
convolved with it, P_s(t) = sum_i A_i P_d(t - t_i) (at rest at P_d(0) before t = 0). For a mode of natural
frequency omega and damping ratio zeta, the residual vibration of the sequence relative to one impulse is

    V = exp(-zeta omega t_N) |sum_i A_i exp(zeta omega t_i) exp(j omega_d t_i)|,   omega_d = omega sqrt(1 - zeta^2)

* ZV: A = (1, K) / (1 + K), t = (0, T_d / 2), K = exp(-zeta pi / sqrt(1 - zeta^2)), T_d = 2 pi / omega_d:
  V = 0 at the design frequency;
* ZVD: A = (1, 2K, K^2) / (1 + K)^2, t = (0, T_d / 2, T_d): V = 0 and dV/d omega = 0 there (robust to a
  mistuned frequency, twice the delay).

The shaper delays the reference by sum A_i t_i (T_d / 4 for ZV): a tracking error of about v T_d / 4 on a
moving reference, so it belongs to rest-to-rest motions and to the start of a motion, not to continuous
tracking. The frequency to use is the robot's first elastic mode at its load (:func:`first_mode_hz`, from
the linearised flexible robot with the drives held by the servo).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import FlexrobotError
from ..trajectories.base import Trajectory

#: Shaper names.
SHAPERS = ("zv", "zvd")


@dataclass(frozen=True)
class Shaper:
    """An impulse sequence: amplitudes (sum 1) and times (s, ascending, the first 0).

    Attributes
    ----------
    amplitudes : tuple of float
        A_i, summing to 1.
    times_s : tuple of float
        t_i (s), ascending, the first 0.
    name : str
        Shown in the shaped trajectory's name.

    Examples
    --------
    >>> Shaper((0.5, 0.5), (0.0, 0.0125), "zv").delay_s   # s
    0.00625
    """

    amplitudes: tuple
    times_s: tuple
    name: str = "shaper"

    @property
    def delay_s(self) -> float:
        """Mean delay sum A_i t_i (s).

        Examples
        --------
        >>> zero_vibration_shaper(40.0).delay_s   # T_d / 4 of a 40 Hz mode (s)
        0.00625
        """
        return float(np.dot(self.amplitudes, self.times_s))

    def residual_vibration(self, frequency_hz: float, damping_ratio: float = 0.0) -> float:
        """V of the module docstring: the residual vibration amplitude relative to an unshaped impulse.

        Parameters
        ----------
        frequency_hz : float
            The mode's natural frequency (Hz).
        damping_ratio : float
            Its damping ratio zeta, in [0, 1).

        Examples
        --------
        >>> zv = zero_vibration_shaper(40.0)
        >>> round(zv.residual_vibration(40.0), 12), round(zv.residual_vibration(44.0), 3)   # 10 % off: 16 %
        (0.0, 0.156)
        """
        w = 2 * np.pi * frequency_hz
        wd = w * np.sqrt(1.0 - damping_ratio**2)
        a, t = np.asarray(self.amplitudes), np.asarray(self.times_s)
        z = np.sum(a * np.exp(damping_ratio * w * t) * np.exp(1j * wd * t))
        return float(np.exp(-damping_ratio * w * t[-1]) * abs(z))


def zero_vibration_shaper(frequency_hz: float, damping_ratio: float = 0.0, kind: str = "zv") -> Shaper:
    """The ZV or ZVD shaper (module docstring) of a mode.

    Parameters
    ----------
    frequency_hz : float
        The mode's natural frequency (Hz), > 0.
    damping_ratio : float
        Its damping ratio zeta, in [0, 1).
    kind : {"zv", "zvd"}
        Zero vibration, or zero vibration and derivative (robust to a mistuned frequency).

    Examples
    --------
    >>> zvd = zero_vibration_shaper(40.0, 0.02, "zvd")
    >>> len(zvd.amplitudes), round(zvd.residual_vibration(44.0), 3)   # 10 % off: 2.6 %
    (3, 0.026)
    """
    if kind not in SHAPERS:
        raise FlexrobotError(f"input shaper '{kind}': expected one of {', '.join(SHAPERS)}")
    if not (np.isfinite(frequency_hz) and frequency_hz > 0):
        raise FlexrobotError(f"input shaper: frequency {frequency_hz!r} Hz must be > 0")
    if not 0.0 <= damping_ratio < 1.0:
        raise FlexrobotError(f"input shaper: damping ratio {damping_ratio!r} must be in [0, 1)")
    root = np.sqrt(1.0 - damping_ratio**2)
    k = np.exp(-damping_ratio * np.pi / root)
    half = 0.5 / (frequency_hz * root)
    if kind == "zv":
        return Shaper((1 / (1 + k), k / (1 + k)), (0.0, half), "zv")
    d = (1 + k) ** 2
    return Shaper((1 / d, 2 * k / d, k * k / d), (0.0, half, 2 * half), "zvd")


class ShapedTrajectory(Trajectory):
    """P_s(t) = sum_i A_i P_d(t - t_i), at rest at P_d(0) before t = 0 (position, velocity, acceleration).

    Parameters
    ----------
    trajectory : Trajectory
        The reference P_d(t).
    shaper : Shaper
        The impulse sequence.

    Examples
    --------
    >>> from flexrobot.trajectories import smooth_circle
    >>> shaped = ShapedTrajectory(smooth_circle(), zero_vibration_shaper(40.0))
    >>> shaped.name, shaped.position(0.0)   # m
    ('smooth-circle+zv', array([ 0.1,  0. , -0.7]))
    """

    def __init__(self, trajectory, shaper: Shaper):
        self.trajectory, self.shaper = trajectory, shaper
        self.name = f"{getattr(trajectory, 'name', 'trajectory')}+{shaper.name}"
        d = getattr(trajectory, "duration_s", None)
        self.duration_s = None if d is None else d + shaper.times_s[-1]
        self._start = np.asarray(trajectory.position(0.0), dtype=float)

    def state(self, t: float):
        p, v, a = np.zeros(3), np.zeros(3), np.zeros(3)
        for amp, ti in zip(self.shaper.amplitudes, self.shaper.times_s):
            if t - ti < 0.0:
                p += amp * self._start
                continue
            pi, vi, ai = self.trajectory.state(t - ti)
            p += amp * np.asarray(pi)
            v += amp * np.asarray(vi)
            a += amp * np.asarray(ai)
        return p, v, a


def first_mode_hz(config, point_m) -> float:
    """The robot's first elastic mode (Hz) at ``point_m`` with its payload, drives held (linearised flexible
    robot, :func:`flexrobot.linearize`): the mode a shaper of the reference is tuned to.

    Parameters
    ----------
    config : RobotConfig
        The robot (with its payload).
    point_m : array_like (3,)
        Platform centre (m).

    Examples
    --------
    >>> from dataclasses import replace
    >>> from flexrobot.config import default_config
    >>> cfg = default_config()
    >>> coarse = replace(cfg, fem=replace(cfg.fem, elements=1))   # one beam element per link: fast
    >>> round(first_mode_hz(coarse, (0.1, 0.0, -0.7)))   # Hz (43 with the default 4 elements too)
    43
    """
    from ..linearization import linearize

    return float(linearize(config, point_m).locked_drive_modes_hz[0])
