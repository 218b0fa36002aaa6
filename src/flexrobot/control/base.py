"""Interfaces of the controller library: reference, nominal model, measurement, controller (paper Section 4).

Conventions used by every controller
------------------------------------
* Control is in the drive coordinates theta_1 (the three actuated angles, rad), the coordinates of the
  paper's sliding surface (Eqs. 15-16). Torques are the drive torques tau_i (N m) about +t_i (SPEC 1).
* The tracking error is e = theta_1 - theta_1d (paper Eq. 15, rad) and e_dot = theta_1_dot - theta_1d_dot.
* The measurement (:class:`flexrobot.sensors.Measurement`) carries the tracking error e, e_dot that the
  sensors formed for the controller's declared ``measurement`` ("encoders", "platform" or "fused"; see
  :mod:`flexrobot.sensors`), and the encoder angles and rates for what needs the robot's configuration
  (the nominal inertia M0(theta_1), the model's h0).

A controller is called once per control period (zero-order hold) and never sees plant internals.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Protocol

import numpy as np

from ..errors import FlexrobotError
from ..sensors import MEASUREMENTS, Measurement

#: Time resolution of the reference cache (s): calls at t and t + 1e-13 share an entry.
_TIME_KEY_DECIMALS = 12


class NominalModel(Protocol):
    """The controller's model of the robot in drive coordinates (the paper's M0, C0, K0, G0, Eq. 12).

    The project's implementation is ``flexrobot.inverse_dynamics.RigidModel(config)``.
    """

    def torques(self, theta1: np.ndarray, theta1_dot: np.ndarray, theta1_ddot: np.ndarray) -> np.ndarray:
        """Inverse dynamics: the drive torques (3,), N m, that move the nominal robot as given."""

    def mass_matrix(self, theta1: np.ndarray) -> np.ndarray:
        """Reduced inertia (3, 3), kg m^2, in drive coordinates: tau = M0 theta1_ddot + h0(theta1, theta1_dot)."""


class Reference:
    """The desired motion, in task space (platform centre) and in drive coordinates.

    Parameters
    ----------
    kinematics : flexrobot.kinematics.Kinematics
        Rigid-mechanism kinematics (IK, Jacobians).
    trajectory : flexrobot.trajectories.Trajectory
        Desired platform-centre trajectory with ``state(t) -> (p, p_dot, p_ddot)``.

    Notes
    -----
    Results are cached per time (rounded to 1e-12 s), so several controllers or a feedforward table
    that share one reference compute the inverse kinematics once per instant. :meth:`tabulate` computes
    many instants at once (batch inverse kinematics) before a run, so that the run only looks them up.
    """

    def __init__(self, kinematics, trajectory, cache_size: int = 65536):
        self.kinematics = kinematics
        self.trajectory = trajectory
        self._state = lru_cache(maxsize=cache_size)(self._state_uncached)
        self._table = {}

    def tabulate(self, times_s) -> None:
        """Compute and keep the desired motion at all ``times_s`` (s) at once: the inverse kinematics, rates,
        accelerations and drive Jacobians of every instant not yet tabulated in one broadcast pass (the same
        numbers as one instant at a time). Raises WorkspaceError naming the first unreachable or ill-conditioned point."""
        times = np.array([t for t in np.asarray(times_s, dtype=float).ravel()
                          if round(float(t), _TIME_KEY_DECIMALS) not in self._table])
        if not len(times):
            return
        states = [self.trajectory.state(t) for t in times]
        p, p_dot, p_ddot = (np.array([np.asarray(s[j], dtype=float) for s in states]).reshape(-1, 3)
                            for j in range(3))
        kin = self.kinematics
        theta, theta_dot, theta_ddot = kin.joint_states(p, p_dot, p_ddot)
        jac = np.stack([np.linalg.inv(c.tip_jacobian(theta[:, i]))[:, 0, :] for i, c in enumerate(kin.chains)],
                       axis=1)
        for arr in (theta, theta_dot, theta_ddot, p, p_dot, p_ddot, jac):
            arr.setflags(write=False)
        for k, t in enumerate(times):
            self._table[round(float(t), _TIME_KEY_DECIMALS)] = (
                (theta[k, :, 0], theta_dot[k, :, 0], theta_ddot[k, :, 0]), (p[k], p_dot[k], p_ddot[k]), jac[k])

    def _state_uncached(self, t_key: float):
        p, p_dot, p_ddot = (np.asarray(a, dtype=float) for a in self.trajectory.state(t_key))
        theta, theta_dot, theta_ddot = self.kinematics.joint_trajectory(p, p_dot, p_ddot)
        jac = self.kinematics.drive_jacobian_from_theta(theta)
        joint = (theta[:, 0].copy(), theta_dot[:, 0].copy(), theta_ddot[:, 0].copy())
        for a in joint + (p, p_dot, p_ddot, jac):
            a.setflags(write=False)
        return joint, (p, p_dot, p_ddot), jac

    def _lookup(self, t_s: float):
        key = round(float(t_s), _TIME_KEY_DECIMALS)
        entry = self._table.get(key)
        return self._state(key) if entry is None else entry

    def joint(self, t_s: float):
        """Desired drive angles, rates, accelerations (each (3,), rad, rad/s, rad/s^2) at ``t_s``."""
        return self._lookup(t_s)[0]

    def task(self, t_s: float):
        """Desired platform centre, velocity, acceleration (each (3,), m, m/s, m/s^2) at ``t_s``."""
        return self._lookup(t_s)[1]

    def drive_jacobian(self, t_s: float) -> np.ndarray:
        """d(theta_1)/dP (3, 3), rad/m, at the desired platform centre at ``t_s``."""
        return self._lookup(t_s)[2]


def check_rate(control_rate_hz) -> float:
    """Validated control rate (Hz): finite and > 0."""
    rate = float(control_rate_hz)
    if not (np.isfinite(rate) and rate > 0.0):
        raise FlexrobotError(f"control rate {control_rate_hz!r} Hz: must be > 0")
    return rate


def gain_vector(name: str, value, positive: bool = False) -> np.ndarray:
    """A gain as a (3,) float array; a scalar is broadcast. Raises FlexrobotError if negative or non-finite."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 0:
        arr = np.full(3, float(arr))
    if arr.shape != (3,):
        raise FlexrobotError(f"gain {name} = {value!r}: expected a number or 3 numbers (one per drive)")
    if not np.all(np.isfinite(arr)):
        raise FlexrobotError(f"gain {name} = {value!r}: must be finite")
    if positive and not np.all(arr > 0.0):
        raise FlexrobotError(f"gain {name} = {value!r}: must be > 0")
    if np.any(arr < 0.0):
        raise FlexrobotError(f"gain {name} = {value!r}: must be >= 0 (a negative gain destabilises the loop)")
    return arr


def gain_scalar(name: str, value, positive: bool = False) -> float:
    """A scalar gain. Raises FlexrobotError if negative (or not > 0 when ``positive``) or non-finite."""
    if np.ndim(value) != 0:
        raise FlexrobotError(f"gain {name} = {value!r}: expected one number")
    x = float(value)
    if not np.isfinite(x):
        raise FlexrobotError(f"gain {name} = {value!r}: must be finite")
    if positive and not x > 0.0:
        raise FlexrobotError(f"gain {name} = {value!r}: must be > 0")
    if x < 0.0:
        raise FlexrobotError(f"gain {name} = {value!r}: must be >= 0")
    return x


class Controller:
    """Base class of the registry's controllers: state, reset, the declared measurement.

    The closed loop needs only what :class:`ControllerProtocol` lists; this base class adds the reference and the
    time since the previous call, which every law of the registry uses.

    Parameters
    ----------
    reference : Reference
        The desired motion.
    control_rate_hz : float
        Rate at which the closed loop calls :meth:`torque` (> 0).
    measurement : {"encoders", "platform", "fused"}
        The tracking error the controller asks the sensors for (see :mod:`flexrobot.sensors`).

    Attributes
    ----------
    name : str
        Registry name of the controller.
    """

    name = "controller"

    def __init__(self, reference, control_rate_hz: float = 1000.0, measurement: str = "encoders"):
        if measurement not in MEASUREMENTS:
            raise FlexrobotError(f"measurement '{measurement}': expected one of {', '.join(MEASUREMENTS)}")
        self.reference = reference
        self.control_rate_hz = check_rate(control_rate_hz)
        self.measurement = measurement
        self._t_prev_s = None

    def reset(self) -> None:
        """Forget the controller's state (integrators, adapted weights) before a new run."""
        self._t_prev_s = None

    def torque(self, t_s: float, measurement: Measurement) -> np.ndarray:
        """Drive torques (3,), N m, to hold until the next call."""
        raise NotImplementedError

    def _elapsed_s(self, t_s: float) -> float:
        """Time since the previous call (0 at the first call) and remember ``t_s``."""
        dt = 0.0 if self._t_prev_s is None else float(t_s) - self._t_prev_s
        self._t_prev_s = float(t_s)
        return dt

    @staticmethod
    def tracking_error(measurement: Measurement):
        """Tracking error e (rad) and its rate e_dot (rad/s) in drive coordinates (paper Eq. 15), as the sensors
        formed it."""
        if measurement.error_rad is None or measurement.error_dot_rad_s is None:
            raise FlexrobotError("the measurement carries no tracking error: read it through flexrobot.sensors.Sensors")
        return measurement.error_rad, measurement.error_dot_rad_s


class ControllerProtocol(Protocol):
    """What the closed loop asks of a controller (a user's own needs nothing else).

    The registry's controllers compute their laws in compiled kernels (``pid_kernel``, ``sliding_torque_kernel``,
    ``network_kernel``; the nominal model's ``drive_dynamics_kernel``) with their state in arrays; a user's own
    controller is called the same way and runs at Python speed.

    Attributes
    ----------
    name : str
        Shown in results.
    control_rate_hz : float
        Calls per second (zero-order hold between calls).
    measurement : {"encoders", "platform", "fused"}
        The tracking error it wants from the sensors.
    """

    name: str
    control_rate_hz: float
    measurement: str

    def reset(self) -> None:
        """Forget the state of a previous run."""

    def torque(self, t_s: float, measurement: Measurement) -> np.ndarray:
        """Drive torques (3,), N m, from the measurement sampled at ``t_s``."""


def require_model(model, who: str):
    """Refuse a model-based controller without a nominal model."""
    if model is None:
        raise FlexrobotError(f"controller '{who}' needs model= (the nominal model, e.g. inverse_dynamics.RigidModel)")
    return model
