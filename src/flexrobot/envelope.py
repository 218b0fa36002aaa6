"""The physical envelope of a run: a state outside it is a divergence, not a result.

:class:`Envelope` is the one per-step hook of the run loops: :meth:`Envelope.check` raises
:class:`~flexrobot.errors.SimulationError` naming the time, the quantity, its value and the limit (the
loops catch it and keep what they computed, as for a NaN), and lets a pending SIGINT / SIGTERM stop the
run there (:func:`flexrobot.interrupt.poll`). The limits are the config table ``[envelope]``.
"""

from __future__ import annotations

import math

import numpy as np

from . import interrupt
from .errors import SimulationError


class Envelope:
    """Limits on drive torque (N m), platform-centre error (m), tip deflection (m), strain energy (J).

    The quantities are checked at the first call and then every ``every`` calls (a step costs ~100 us,
    a full check ~15 us); a pending signal is seen at every call. One Envelope per run.

    Parameters
    ----------
    config : EnvelopeConfig
        ``RobotConfig.envelope``.
    every : int
        Check the quantities every this many calls (steps).

    Examples
    --------
    >>> from flexrobot.config import EnvelopeConfig
    >>> env = Envelope(EnvelopeConfig(), every=1)
    >>> env.check(0.1, [10.0, 0.0, 0.0], [0.1, 0.0, -0.7], [0.1, 0.0, -0.7])   # inside: returns
    >>> env.check(0.2, [2500.0, 0.0, 0.0], [0.1, 0.0, -0.7], [0.1, 0.0, -0.7])
    Traceback (most recent call last):
    ...
    flexrobot.errors.SimulationError: t = 0.2 s: drive torque 2500 N m is outside the envelope \
(envelope.max_drive_torque_Nm = 2000 N m)
    """

    def __init__(self, config, every: int = 10):
        self.config, self.every = config, int(every)
        self._calls = 0

    def _due(self) -> bool:
        interrupt.poll()
        self._calls += 1
        return (self._calls - 1) % self.every == 0

    @classmethod
    def of(cls, robot_config) -> "Envelope":
        """The envelope of a :class:`~flexrobot.config.RobotConfig`.

        Parameters
        ----------
        robot_config : RobotConfig
            The robot description (its ``[envelope]`` table).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> Envelope.of(default_config()).config.max_platform_error_m
        0.5
        """
        return cls(robot_config.envelope)

    def check(self, t: float, torque_Nm, platform_m, desired_m, tip_deflection_m=None, strain_energy_J=None):
        """Raise SimulationError if a quantity is outside the envelope (or not finite) at time ``t`` (s).

        ``torque_Nm`` (3,) drive torques; ``platform_m``, ``desired_m`` (3,) actual and desired platform
        centre; ``tip_deflection_m`` (3, 3) tip displacement per driven link, or (3,) its norms;
        ``strain_energy_J`` a number. The last two are skipped when None (a plant that does not tell its
        elastic state).

        Parameters
        ----------
        t : float
            Time (s).
        torque_Nm : array_like (3,)
            Drive torques (N m).
        platform_m, desired_m : array_like (3,)
            Actual and desired platform centre (m).
        tip_deflection_m : array_like (3, 3) or (3,), optional
            Tip displacement of each driven link, or its norms (m).
        strain_energy_J : float, optional
            Elastic strain energy (J).

        Examples
        --------
        >>> from flexrobot.config import EnvelopeConfig
        >>> env = Envelope(EnvelopeConfig(), every=1)
        >>> p, tips = [0.1, 0.0, -0.7], [0.01, 0.2, 0.0]
        >>> env.check(0.3, np.zeros(3), p, p, tip_deflection_m=tips)  # doctest: +ELLIPSIS
        Traceback (most recent call last):
        ...
        flexrobot.errors.SimulationError: t = 0.3 s: tip deflection 0.2 m is outside the envelope ...
        """
        if self._due():
            self._check(t, torque_Nm, platform_m, desired_m, tip_deflection_m, strain_energy_J)

    def _check(self, t, torque_Nm, platform_m, desired_m, tip_deflection_m, strain_energy_J):
        c = self.config
        torque = max(map(abs, np.asarray(torque_Nm, dtype=float).tolist()))
        self._within(t, "drive torque", "N m", torque, c.max_drive_torque_Nm, "max_drive_torque_Nm")
        error = math.dist(platform_m, desired_m)
        self._within(t, "platform error |p - p_d|", "m", error, c.max_platform_error_m, "max_platform_error_m")
        if tip_deflection_m is not None:
            tip = np.asarray(tip_deflection_m, dtype=float)
            deflection = math.sqrt(float(np.max(np.sum(tip * tip, axis=-1)))) if tip.ndim == 2 else float(np.max(tip))
            self._within(t, "tip deflection", "m", deflection, c.max_tip_deflection_m, "max_tip_deflection_m")
        if strain_energy_J is not None:
            self._within(t, "strain energy", "J", strain_energy_J, c.max_strain_energy_J, "max_strain_energy_J")

    def check_model(self, t: float, model, q, torque_Nm, trajectory):
        """:meth:`check` for a :class:`~flexrobot.system.RobotModel` at coordinates ``q`` following
        ``trajectory``; the strain energy is the model's own (``model.strain_energy_J``, with geometric
        stiffening when the model has it).

        Parameters
        ----------
        t : float
            Time (s).
        model : RobotModel
            The model whose coordinates ``q`` are.
        q : ndarray
            Generalized coordinates.
        torque_Nm : array_like (3,)
            Drive torques (N m).
        trajectory : Trajectory
            The desired trajectory (its position at ``t``).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.system import RobotModel
        >>> from flexrobot.trajectories import HoldTrajectory
        >>> cfg = default_config()
        >>> model, p = RobotModel.from_config(cfg), np.array([0.1, 0.0, -0.7])
        >>> q = model.rigid_coordinates(Kinematics(cfg).inverse(p), p)
        >>> Envelope.of(cfg).check_model(0.0, model, q, np.zeros(3), HoldTrajectory(point_m=(0.1, 0.0, -0.7)))
        """
        if not self._due():
            return
        p, desired = q[model.platform_slice], trajectory.position(t)
        if not model.n_elastic:
            return self._check(t, torque_Nm, p, desired, None, None)
        self._check(t, torque_Nm, p, desired, model.tip_deflection(q), model.strain_energy_J(q))

    @staticmethod
    def _within(t, what, unit, value, limit, key):
        if not value <= limit:  # also catches NaN
            raise SimulationError(f"t = {t:.6g} s: {what} {value:.4g} {unit} is outside the envelope "
                                  f"(envelope.{key} = {limit:g} {unit})")
