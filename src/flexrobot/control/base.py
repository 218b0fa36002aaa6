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

    Examples
    --------
        >>> from flexrobot.config import default_config
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> nominal = RigidModel(default_config())   # the project's NominalModel
    >>> theta1 = nominal.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]
    >>> hasattr(nominal, "torques") and hasattr(nominal, "mass_matrix")
    True
    """

    def torques(self, theta1: np.ndarray, theta1_dot: np.ndarray, theta1_ddot: np.ndarray) -> np.ndarray:
        """Inverse dynamics: the drive torques (3,), N m, that move the nominal robot as given.

        Parameters
        ----------
        theta1, theta1_dot, theta1_ddot : ndarray (3,)
            Drive angles (rad), rates (rad/s), accelerations (rad/s^2).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())   # the project's NominalModel
        >>> theta1 = nominal.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]
        >>> nominal.torques(theta1, np.zeros(3), np.zeros(3)).round(2)   # holding it at rest (N m)
        array([-14.14, -11.25, -11.25])
        """

    def mass_matrix(self, theta1: np.ndarray) -> np.ndarray:
        """Reduced inertia (3, 3), kg m^2, in drive coordinates: tau = M0 theta1_ddot + h0(theta1, theta1_dot).

        Parameters
        ----------
        theta1 : ndarray (3,)
            Drive angles (rad).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())   # the project's NominalModel
        >>> theta1 = nominal.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]
        >>> nominal.mass_matrix(theta1).shape
        (3, 3)
        """


class Reference:
    """The desired motion, in task space (platform centre) and in drive coordinates.

    Parameters
    ----------
    kinematics : flexrobot.kinematics.Kinematics
        Rigid-mechanism kinematics (IK, Jacobians).
    trajectory : flexrobot.trajectories.Trajectory
        Desired platform-centre trajectory with ``state(t) -> (p, p_dot, p_ddot)``.
    cache_size : int
        Instants kept by the per-time cache (least recently used dropped).

    Notes
    -----
    Results are cached per time (rounded to 1e-12 s), so several controllers or a feedforward table
    that share one reference compute the inverse kinematics once per instant. :meth:`tabulate` computes
    many instants at once (batch inverse kinematics) before a run, so that the run only looks them up.

    Examples
    --------
        >>> from flexrobot.config import default_config
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> reference.task(0.0)[0]   # the paper circle's first point (m)
    array([ 0.1,  0. , -0.7])
    """

    def __init__(self, kinematics, trajectory, cache_size: int = 65536):
        self.kinematics = kinematics
        self.trajectory = trajectory
        self._state = lru_cache(maxsize=cache_size)(self._state_uncached)
        self._table = {}
        self._batches = []  # (times, arrays) of each tabulate call: the table's values as arrays

    def table(self, times_s) -> tuple:
        """The desired motion at all ``times_s`` (s) as arrays: theta_d, theta_d_dot, theta_d_ddot, P_d, P_d_dot,
        P_d_ddot (N, 3 each) and J(P_d) (N, 3, 3), the values :meth:`joint`, :meth:`task` and
        :meth:`drive_jacobian` give (taken from one :meth:`tabulate` batch that holds these very instants, else
        instant by instant).

        Parameters
        ----------
        times_s : array_like (N,)
            The instants (s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> reference.tabulate([0.0, 0.001, 0.002])
        >>> theta, _, _, p, _, _, jac = reference.table([0.001, 0.002])
        >>> bool(np.array_equal(p[1], reference.task(0.002)[0])), jac.shape
        (True, (2, 3, 3))
        """
        times = np.asarray(times_s, dtype=float).ravel()
        for batch_times, arrays in self._batches:
            if len(batch_times) < len(times):
                continue
            idx = np.searchsorted(batch_times, times)
            if np.all(idx < len(batch_times)) and np.array_equal(batch_times[np.minimum(idx, len(batch_times) - 1)],
                                                                   times):
                return tuple(a[idx] for a in arrays)
        rows = [self._lookup(t) for t in times]
        joint = tuple(np.array([r[0][j] for r in rows]).reshape(-1, 3) for j in range(3))
        task = tuple(np.array([r[1][j] for r in rows]).reshape(-1, 3) for j in range(3))
        return joint + task + (np.array([r[2] for r in rows]).reshape(-1, 3, 3),)

    def tabulate(self, times_s) -> None:
        """Compute and keep the desired motion at all ``times_s`` (s) at once: the inverse kinematics, rates,
        accelerations and drive Jacobians of every instant not yet tabulated in one broadcast pass (the same
        numbers as one instant at a time, to rounding: the broadcast inverse kinematics can differ from the
        per-instant one in the last bit, e.g. 4.4e-16 rad; a run tabulates its instants before it reads them).

        Parameters
        ----------
        times_s : array_like (N,)
            The instants (s).

        Raises
        ------
        WorkspaceError
            Naming the first unreachable or ill-conditioned point.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> reference.tabulate([0.0, 0.001, 0.002])
        >>> bool(np.array_equal(reference.joint(0.001)[0], Reference(reference.kinematics, paper_circle()).joint(0.001)[0]))
        True
        """
        times = np.array([t for t in np.asarray(times_s, dtype=float).ravel()
                          if round(float(t), _TIME_KEY_DECIMALS) not in self._table])
        if not len(times):
            return
        p, p_dot, p_ddot = (np.asarray(a, dtype=float).reshape(-1, 3) for a in self.trajectory.states(times))
        kin = self.kinematics
        theta, theta_dot, theta_ddot = kin.joint_states(p, p_dot, p_ddot)
        jac = np.stack([np.linalg.inv(c.tip_jacobian(theta[:, i]))[:, 0, :] for i, c in enumerate(kin.chains)],
                       axis=1)
        for arr in (theta, theta_dot, theta_ddot, p, p_dot, p_ddot, jac):
            arr.setflags(write=False)
        self._batches.append((times, (theta[:, :, 0], theta_dot[:, :, 0], theta_ddot[:, :, 0], p, p_dot, p_ddot, jac)))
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
        """Desired drive angles, rates, accelerations (each (3,), rad, rad/s, rad/s^2).

        Parameters
        ----------
        t_s : float
            Time (s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> theta, theta_dot, theta_ddot = reference.joint(0.0)
        >>> theta.round(4)   # rad
        array([0.0758, 0.3599, 0.3599])
        """
        return self._lookup(t_s)[0]

    def task(self, t_s: float):
        """Desired platform centre, velocity, acceleration (each (3,), m, m/s, m/s^2).

        Parameters
        ----------
        t_s : float
            Time (s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> p, p_dot, p_ddot = reference.task(0.0)
        >>> p_dot.round(3) + 0.0   # the paper circle starts moving (m/s)
        array([0. , 0.2, 0. ])
        """
        return self._lookup(t_s)[1]

    def drive_jacobian(self, t_s: float) -> np.ndarray:
        """d(theta_1)/dP (3, 3), rad/m, at the desired platform centre.

        Parameters
        ----------
        t_s : float
            Time (s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> theta_dot = reference.drive_jacobian(0.0) @ reference.task(0.0)[1]
        >>> bool(np.allclose(theta_dot, reference.joint(0.0)[1]))   # J_d P_dot = theta_1_dot
        True
        """
        return self._lookup(t_s)[2]


def check_rate(control_rate_hz) -> float:
    """Validated control rate (Hz): finite and > 0.

    Parameters
    ----------
    control_rate_hz : float
        The rate (Hz).

    Examples
    --------
    >>> check_rate(500)
    500.0
    >>> check_rate(0)
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: control rate 0 Hz: must be > 0
    """
    rate = float(control_rate_hz)
    if not (np.isfinite(rate) and rate > 0.0):
        raise FlexrobotError(f"control rate {control_rate_hz!r} Hz: must be > 0")
    return rate


def gain_vector(name: str, value, positive: bool = False) -> np.ndarray:
    """A gain as a (3,) float array; a scalar is broadcast.

    Parameters
    ----------
    name : str
        The gain's name (for the error message).
    value : float or array_like (3,)
        One number for every drive, or one per drive.
    positive : bool
        Require > 0 (else >= 0).

    Raises
    ------
    FlexrobotError
        If negative (or not > 0 when ``positive``), non-finite, or of the wrong shape.

    Examples
    --------
    >>> gain_vector("kp", 2.0)
    array([2., 2., 2.])
    >>> gain_vector("kp", [1.0, -1.0, 1.0])
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: gain kp = [1.0, -1.0, 1.0]: must be >= 0 (a negative gain destabilises the loop)
    """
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
    """A scalar gain.

    Parameters
    ----------
    name : str
        The gain's name (for the error message).
    value : float
        The gain.
    positive : bool
        Require > 0 (else >= 0).

    Raises
    ------
    FlexrobotError
        If negative (or not > 0 when ``positive``) or non-finite.

    Examples
    --------
    >>> gain_scalar("gamma", 3)
    3.0
    >>> gain_scalar("gamma", 0.0, positive=True)
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: gain gamma = 0.0: must be > 0
    """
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

    Examples
    --------
        >>> from flexrobot.config import default_config
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> c = Controller(reference, control_rate_hz=500.0)
    >>> c.name, c.control_rate_hz, c.measurement
    ('controller', 500.0, 'encoders')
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
        """Forget the controller's state (integrators, adapted weights) before a new run.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> c = Controller(reference)
        >>> c.reset()   # the next call's elapsed time is 0 again
        """
        self._t_prev_s = None

    def torque(self, t_s: float, measurement: Measurement) -> np.ndarray:
        """Drive torques (3,), N m, to hold until the next call (each subclass's law).

        Parameters
        ----------
        t_s : float
            Time of the sample (s).
        measurement : Measurement
            What the sensors formed for the controller (:class:`flexrobot.sensors.Sensors`).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> Controller(reference).torque(0.0, on_track)   # the base class has no law
        Traceback (most recent call last):
        ...
        NotImplementedError
        """
        raise NotImplementedError

    def compiled(self, times_s):
        """The law for the compiled closed loop at the control instants ``times_s`` (s), or None: the base class
        has none (a subclass's law that :mod:`flexrobot.control.compiled` reproduces returns its
        :class:`~flexrobot.control.compiled.CompiledLaw`; a controller without one runs on the Python loop).

        Parameters
        ----------
        times_s : ndarray (n,)
            The run's control instants k T (s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> Controller(Reference(Kinematics(default_config()), paper_circle())).compiled(np.zeros(3)) is None
        True
        """
        return None

    def _table(self, times_s) -> tuple:
        """The reference's :meth:`Reference.table` at ``times_s`` (instant by instant for a reference without one)."""
        table = getattr(self.reference, "table", None)
        if table is not None:
            return table(times_s)
        rows = [(self.reference.joint(t), self.reference.task(t), self.reference.drive_jacobian(t)) for t in times_s]
        return (tuple(np.array([r[0][j] for r in rows]).reshape(-1, 3) for j in range(3))
                + tuple(np.array([r[1][j] for r in rows]).reshape(-1, 3) for j in range(3))
                + (np.array([r[2] for r in rows]).reshape(-1, 3, 3),))

    def _finish_compiled(self, calls: int, times_s) -> None:
        """After ``calls`` calls of the compiled law at ``times_s``: the time of the last one (as :meth:`_elapsed_s`
        would have kept it)."""
        if calls:
            self._t_prev_s = float(times_s[calls - 1])

    def _elapsed_s(self, t_s: float) -> float:
        """Time since the previous call (0 at the first call) and remember ``t_s``."""
        dt = 0.0 if self._t_prev_s is None else float(t_s) - self._t_prev_s
        self._t_prev_s = float(t_s)
        return dt

    @staticmethod
    def tracking_error(measurement: Measurement):
        """Tracking error e (rad) and its rate e_dot (rad/s) in drive coordinates (paper Eq. 15), as the sensors
        formed it.

        Parameters
        ----------
        measurement : Measurement
            A measurement read through :class:`flexrobot.sensors.Sensors`.

        Raises
        ------
        FlexrobotError
            If it carries no tracking error (the plant's raw measurement).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> Controller.tracking_error(on_track)
        (array([0., 0., 0.]), array([0., 0., 0.]))
        """
        if measurement.error_rad is None or measurement.error_dot_rad_s is None:
            raise FlexrobotError("the measurement carries no tracking error: read it through flexrobot.sensors.Sensors")
        return measurement.error_rad, measurement.error_dot_rad_s


class ControllerProtocol(Protocol):
    """What the closed loop asks of a controller (a user's own needs nothing else).

    The registry's controllers compute their laws in compiled kernels (``pid_kernel``, ``sliding_torque_kernel``,
    ``network_kernel``; the nominal model's ``drive_dynamics_kernel``) with their state in arrays, and offer them
    to the compiled closed loop through an optional ``compiled(times_s)`` (:mod:`flexrobot.control.compiled`);
    a user's own controller, with the members below only, runs on the Python loop, at Python speed.

    Attributes
    ----------
    name : str
        Shown in results.
    control_rate_hz : float
        Calls per second (zero-order hold between calls).
    measurement : {"encoders", "platform", "fused"}
        The tracking error it wants from the sensors.

    Examples
    --------
    >>> class Hold:   # a user's controller: constant torques
    ...     name, control_rate_hz, measurement = "hold", 1000.0, "encoders"
    ...     def reset(self):
    ...         pass
    ...     def torque(self, t_s, measurement):
    ...         return np.array([-14.1, -11.3, -11.3])
    >>> Hold().torque(0.0, None)   # anything with these members runs in the closed loop (N m)
    array([-14.1, -11.3, -11.3])
    """

    name: str
    control_rate_hz: float
    measurement: str

    def reset(self) -> None:
        """Forget the state of a previous run.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.control import PIDController
        >>> PIDController(reference).reset()
        """

    def torque(self, t_s: float, measurement: Measurement) -> np.ndarray:
        """Drive torques (3,), N m, from the measurement sampled at ``t_s``.

        Parameters
        ----------
        t_s : float
            Time of the sample (s).
        measurement : Measurement
            What the sensors formed for the controller's declared ``measurement``.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> from flexrobot.control import PIDController
        >>> PIDController(reference).torque(0.0, on_track) + 0.0   # on track: no correction (N m)
        array([0., 0., 0.])
        """


def require_model(model, who: str):
    """Refuse a model-based controller without a nominal model.

    Parameters
    ----------
    model : NominalModel or None
        The nominal model given.
    who : str
        The controller's name (for the error message).

    Examples
    --------
    >>> require_model(None, "ctc")
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: controller 'ctc' needs model= (the nominal model, e.g. inverse_dynamics.RigidModel)
    """
    if model is None:
        raise FlexrobotError(f"controller '{who}' needs model= (the nominal model, e.g. inverse_dynamics.RigidModel)")
    return model
