"""Online identification of the payload mass (composite adaptive law, Slotine and Li 1989).

The payload is one point mass m on the platform centre, so the robot's inverse dynamics in drive
coordinates are linear in it (SPEC section 1; the platform only translates):

    tau = tau_nom(theta, theta_dot, theta_ddot) + m Y(theta, theta_dot, theta_ddot),
    Y   = J_d^-T (P_ddot - g)     (N m/kg: the drive torques that carry and accelerate one kilogram)

:class:`PayloadRegressor` evaluates Y with the rigid model itself (the torques of a unit payload), and
:class:`LoadedModel` is a nominal model plus an estimated payload (the NominalModel protocol, so it feeds the
feedforward tau_0, the inertia M0 of the sliding term and the network's target unchanged).

:class:`PayloadEstimator` combines the two errors of a composite adaptive law (docs/control.md):

    m_hat_dot = -gamma_t Y_d^T s  -  gamma_p y_f^T eps / (y_f^T y_f + y_0^2),     eps = m_hat y_f - r_f

* tracking: Y_d = Y(theta_d, theta_d_dot, theta_d_ddot) along the reference and s the sliding variable
  (rad/s) of the controller that applies m_hat Y_d (Lyapunov: V = 1/2 s^T M s + m_tilde^2 / (2 gamma_t));
* prediction: r = tau - tau_model(theta, theta_dot, theta_ddot) the torque the model without the payload
  fails to explain over a hold interval and y = Y at the same state (theta_ddot from the difference of the
  measured rates over the interval), both through the same first-order low-pass filter (the relation
  r = m y stays exact through a linear filter; the filter removes the differentiated rate noise); a
  normalised gradient with the time constant 1/gamma_p once y_f^T y_f >> y_0^2 (gravity alone gives
  |y| ~ 10 N m/kg).

Projection: m_hat stays in [mass_min_kg, mass_max_kg] (for one parameter the projection of the update is the
clip of the integrated value), which keeps the composite law's Lyapunov bound (the clip never increases
|m_hat - m| when m is in the range).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import FlexrobotError
from .base import gain_scalar

#: Default gains: prediction time constant 1/gamma_p = 25 ms (about 40 ms with the filter) ("a fraction of a second"), tracking gain
#: gamma_t (kg^2/(N m rad)): with |Y_d| ~ 10 N m/kg and s ~ 1e-3 rad/s it moves m_hat by ~1 kg/s, a slow
#: correction of what the prediction misses; y_0 (N m/kg) switches the prediction off without excitation.
DEFAULT_GAMMA_PREDICTION_1_S = 40.0
DEFAULT_GAMMA_TRACKING = 5.0
DEFAULT_REGRESSOR_FLOOR_NM_KG = 1.0
#: Cut-off of the prediction error's low-pass filter (Hz): far below the first elastic mode (12 Hz at 5x), so
#: the start's transient (where the rigid prediction fails: the links bend) is averaged out (measured: with
#: 5 Hz the estimate fell from 33 to 21 kg during the paper circle's velocity jump at k = 3).
DEFAULT_PREDICTION_FILTER_HZ = 2.0
#: Physical range of the payload (kg): up to ten times the links' mass of the paper robot (108 kg).
DEFAULT_MASS_RANGE_KG = (0.0, 108.0)


class PayloadRegressor:
    """Y(theta_1, theta_1_dot, theta_1_ddot) (3,), N m/kg: the drive torques per kilogram of payload.

    Parameters
    ----------
    config : RobotConfig
        The nominal robot (its own payload is ignored): Y is the difference of the rigid model's torques with a
        1 kg payload and without, exact because the dynamics are linear in the payload mass.
    kinematics : Kinematics, optional
        The rigid mechanism's kinematics of ``config``'s geometry (a run passes its own); default: built here.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> regressor = PayloadRegressor(default_config())
    >>> theta1 = regressor.unloaded.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]   # rad
    >>> regressor.torques(theta1, np.zeros(3), np.zeros(3)).round(3)   # at rest: carrying 1 kg (N m/kg)
    array([-2.021, -1.295, -1.295])
    """

    def __init__(self, config, kinematics=None):
        from ..inverse_dynamics import RigidModel
        from ..kinematics import Kinematics

        unit = 1.0 / config.total_link_mass_kg
        kinematics = Kinematics(config) if kinematics is None else kinematics  # the payload changes no geometry
        self.unloaded = RigidModel(config.with_load(0.0), kinematics)
        self.unit = RigidModel(config.with_load(unit), kinematics)

    def torques(self, theta1, theta1_dot, theta1_ddot) -> np.ndarray:
        """Y (3,), N m/kg.

        Parameters
        ----------
        theta1, theta1_dot, theta1_ddot : array_like (3,)
            Drive angles (rad), rates (rad/s), accelerations (rad/s^2).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> regressor = PayloadRegressor(default_config())
        >>> theta1 = regressor.unloaded.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]   # rad
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> cfg = default_config()
        >>> with_2kg = RigidModel(cfg.with_load(2.0 / cfg.total_link_mass_kg))
        >>> zero = np.zeros(3)
        >>> tau = RigidModel(cfg).torques(theta1, zero, zero) + 2.0 * regressor.torques(theta1, zero, zero)
        >>> bool(np.allclose(tau, with_2kg.torques(theta1, zero, zero)))   # linear in the payload mass
        True
        """
        return self.unit.torques(theta1, theta1_dot, theta1_ddot) - self.unloaded.torques(theta1, theta1_dot, theta1_ddot)

    def drive_dynamics_batch(self, theta1, theta1_dot):
        """Y = dM theta1_ddot + dh for N samples at once: the differences (N, 3, 3) m^2 and (N, 3) N m/kg of the
        two rigid models' batch (:meth:`RigidModel.drive_dynamics_batch`; a :class:`~.feedforward.Tau0Table` of
        the regressor precomputes its grid with it).

        Parameters
        ----------
        theta1, theta1_dot : array_like (N, 3)
            Drive angles (rad), rates (rad/s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> regressor = PayloadRegressor(default_config())
        >>> theta1 = regressor.unloaded.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]   # rad
        >>> d_inertia, d_h = regressor.drive_dynamics_batch(theta1[None], np.zeros((1, 3)))
        >>> bool(np.allclose(d_h[0], regressor.torques(theta1, np.zeros(3), np.zeros(3))))   # at rest: Y = dh
        True
        """
        unit_inertia, unit_h = self.unit.drive_dynamics_batch(theta1, theta1_dot)
        unloaded_inertia, unloaded_h = self.unloaded.drive_dynamics_batch(theta1, theta1_dot)
        return unit_inertia - unloaded_inertia, unit_h - unloaded_h

    def mass_matrix(self, theta1) -> np.ndarray:
        """The payload's reduced inertia per kilogram, J_d^-T J_d^-1 (3, 3), m^2 (kg m^2 per kg).

        Parameters
        ----------
        theta1 : array_like (3,)
            Drive angles (rad).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> regressor = PayloadRegressor(default_config())
        >>> theta1 = regressor.unloaded.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]   # rad
        >>> regressor.mass_matrix(theta1).diagonal().round(4)   # m^2
        array([0.1436, 0.1583, 0.1583])
        """
        return self.unit.mass_matrix(theta1) - self.unloaded.mass_matrix(theta1)


class LoadedModel:
    """A nominal model plus a payload of ``estimator.mass_kg`` (the NominalModel protocol).

    torques = base.torques + m Y, mass_matrix = base.mass_matrix + m dM/dm, with m read at every call, so a
    controller holding it follows the estimate.

    Parameters
    ----------
    base : NominalModel
        The model without the payload.
    regressor : PayloadRegressor
        Y and dM/dm.
    estimator : PayloadEstimator
        Gives ``mass_kg``, the estimate (kg).

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> regressor = PayloadRegressor(default_config())
    >>> theta1 = regressor.unloaded.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]   # rad
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> estimator = PayloadEstimator(None, initial_mass_kg=2.0)   # holds m_hat = 2 kg
    >>> loaded = LoadedModel(RigidModel(default_config()), regressor, estimator)
    >>> loaded.torques(theta1, np.zeros(3), np.zeros(3)).round(2)   # N m: the nominal robot with 2 kg
    array([-18.18, -13.84, -13.84])
    """

    def __init__(self, base, regressor: PayloadRegressor, estimator):
        self.base, self.regressor, self.estimator = base, regressor, estimator

    def torques(self, theta1, theta1_dot, theta1_ddot) -> np.ndarray:
        """Drive torques (3,), N m, of the base model plus the estimated payload: tau + m_hat Y.

        Parameters
        ----------
        theta1, theta1_dot, theta1_ddot : array_like (3,)
            Drive angles (rad), rates (rad/s), accelerations (rad/s^2).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> regressor = PayloadRegressor(default_config())
        >>> theta1 = regressor.unloaded.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]   # rad
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> estimator = PayloadEstimator(None, initial_mass_kg=2.0)   # holds m_hat = 2 kg
        >>> loaded = LoadedModel(RigidModel(default_config()), regressor, estimator)
        >>> zero = np.zeros(3)
        >>> bool(np.allclose(loaded.torques(theta1, zero, zero),
        ...                  loaded.base.torques(theta1, zero, zero) + 2.0 * regressor.torques(theta1, zero, zero)))
        True
        """
        m = self.estimator.mass_kg
        tau = self.base.torques(theta1, theta1_dot, theta1_ddot)
        return tau if m == 0.0 else tau + m * self.regressor.torques(theta1, theta1_dot, theta1_ddot)

    def mass_matrix(self, theta1) -> np.ndarray:
        """Reduced inertia (3, 3), kg m^2, of the base model plus the estimated payload.

        Parameters
        ----------
        theta1 : array_like (3,)
            Drive angles (rad).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> regressor = PayloadRegressor(default_config())
        >>> theta1 = regressor.unloaded.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]   # rad
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> estimator = PayloadEstimator(None, initial_mass_kg=2.0)   # holds m_hat = 2 kg
        >>> loaded = LoadedModel(RigidModel(default_config()), regressor, estimator)
        >>> extra = loaded.mass_matrix(theta1) - loaded.base.mass_matrix(theta1)
        >>> bool(np.allclose(extra, 2.0 * regressor.mass_matrix(theta1)))   # kg m^2
        True
        """
        m = self.estimator.mass_kg
        mass = self.base.mass_matrix(theta1)
        return mass if m == 0.0 else mass + m * self.regressor.mass_matrix(theta1)


class StatePrediction:
    """The prediction's (model torque, regressor) at the measured state: exact, one forward kinematics per call.

    Parameters
    ----------
    model : NominalModel
        The robot without the payload.
    regressor : PayloadRegressor
        Y at the state.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> regressor = PayloadRegressor(default_config())
    >>> theta1 = regressor.unloaded.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0]   # rad
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> prediction = StatePrediction(RigidModel(default_config()), regressor)
    >>> tau_model, y = prediction(0.0, theta1, np.zeros(3), np.zeros(3))
    >>> y.round(3)   # N m/kg
    array([-2.021, -1.295, -1.295])
    """

    def __init__(self, model, regressor):
        self.model, self.regressor = model, regressor

    def __call__(self, t_s, theta, theta_dot, theta_ddot):
        """(tau_model, Y) at (theta, theta_dot, theta_ddot), N m and N m/kg."""
        return (np.asarray(self.model.torques(theta, theta_dot, theta_ddot), float),
                np.asarray(self.regressor.torques(theta, theta_dot, theta_ddot), float))


@njit(cache=True)
def reference_prediction_kernel(tau0, inertia, regressor, regressor_inertia, acc, tau_model, y):
    """tau_model = tau_0 + M0 a and Y = Y_d + M_p a (3,) about the reference, a the acceleration's departure from
    it (:class:`ReferencePrediction`; the compiled law's too)."""
    for i in range(3):
        tm, yi = 0.0, 0.0
        for j in range(3):
            tm += inertia[i, j] * acc[j]
            yi += regressor_inertia[i, j] * acc[j]
        tau_model[i] = tau0[i] + tm
        y[i] = regressor[i] + yi


@njit(cache=True)
def composite_step_kernel(mass, dt, r, y, regressor_desired, s, tracking, gamma_p, gamma_t, y0, filter_hz, mass_min,
                          mass_max, started, r_f, y_f):
    """One step of the composite law (:meth:`PayloadEstimator.update`): the prediction's filters ``r_f``, ``y_f`` (3,)
    advance in place (start at rest, r_f = m Y, if not ``started``); returns the new estimate (kg), projected on
    [mass_min, mass_max]; the tracking term -gamma_t Y_d . s if ``tracking``."""
    a = 1.0 - np.exp(-2.0 * np.pi * filter_hz * dt)
    for i in range(3):
        if started:
            r_f[i] = r_f[i] + a * (r[i] - r_f[i])
            y_f[i] = y_f[i] + a * (y[i] - y_f[i])
        else:
            r_f[i], y_f[i] = mass * y[i], y[i]
    num, den, track = 0.0, 0.0, 0.0
    for i in range(3):
        num += y_f[i] * (mass * y_f[i] - r_f[i])
        den += y_f[i] * y_f[i]
        track += regressor_desired[i] * s[i]
    m_dot = -gamma_p * num / (den + y0 ** 2)
    if tracking:
        m_dot -= gamma_t * track
    return min(max(mass + dt * m_dot, mass_min), mass_max)


class ReferencePrediction:
    """The prediction's (model torque, regressor) linearised about the reference, from tables (no kinematics):

    tau_model = tau_0(t) + M0(theta_d) (theta_ddot - theta_d_ddot),   Y = Y_d(t) + M_p(theta_d) (theta_ddot - theta_d_ddot)

    (M_p = dM/dm, the payload's reduced inertia per kg), exact but for terms of the order of the tracking error
    (1e-3 rad for the controllers here) times the torques.

    Parameters
    ----------
    reference : Reference
        The desired motion.
    tau0 : Tau0Table
        tau_0 and M0 along the reference (the model without the payload).
    regressor_table : Tau0Table
        The same table of the :class:`PayloadRegressor` (Y_d and M_p).

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> nominal = RigidModel(default_config())
    >>> from flexrobot.control import Tau0Table
    >>> regressor = PayloadRegressor(default_config())
    >>> prediction = ReferencePrediction(reference, Tau0Table(reference, nominal), Tau0Table(reference, regressor))
    >>> theta, theta_dot, theta_ddot = reference.joint(0.0)
    >>> tau_model, y = prediction(0.0, theta, theta_dot, theta_ddot)   # on the reference: the tables' values
    >>> bool(np.allclose(tau_model, nominal.torques(theta, theta_dot, theta_ddot)))
    True
    """

    def __init__(self, reference, tau0, regressor_table):
        self.reference, self.tau0, self.regressor_table = reference, tau0, regressor_table

    def __call__(self, t_s, theta, theta_dot, theta_ddot):
        node_s = round(float(t_s) / self.tau0.dt_s) * self.tau0.dt_s  # a control instant: the reference is cached
        acc = np.array(theta_ddot - self.reference.joint(node_s)[2], dtype=float)
        tau_model, y = np.empty(3), np.empty(3)
        reference_prediction_kernel(self.tau0(t_s), self.tau0.inertia(t_s), self.regressor_table(t_s),
                                    self.regressor_table.inertia(t_s), acc, tau_model, y)
        return tau_model, y


class PayloadEstimator:
    """The composite adaptive law of the module docstring, one call per control period.

    Parameters
    ----------
    prediction : callable
        ``prediction(t_s, theta, theta_dot, theta_ddot) -> (tau_model, Y)``: the torque of the model without
        the payload and the regressor at a state (:class:`StatePrediction`, :class:`ReferencePrediction`).
    gamma_prediction_1_s : float
        gamma_p (1/s), >= 0.
    gamma_tracking : float
        gamma_t (kg^2/(N m rad)), >= 0.
    regressor_floor_Nm_kg : float
        y_0 (N m/kg), > 0.
    filter_hz : float
        Cut-off of the prediction's low-pass filter (Hz).
    mass_range_kg : (float, float)
        Projection range [min, max] (kg).
    initial_mass_kg : float
        m_hat at t = 0 (clipped to the range).

    Attributes
    ----------
    mass_kg : float
        The current estimate m_hat.

    Examples
    --------
    >>> import numpy as np
    >>> y = np.array([0.0, 0.0, 10.0])   # N m/kg
    >>> estimator = PayloadEstimator(lambda t_s, theta, theta_dot, theta_ddot: (np.zeros(3), y))
    >>> held = 3.0 * y   # N m: what a 3 kg payload needs beyond the model
    >>> for k in range(500):   # 0.5 s of control periods at rest
    ...     _ = estimator.update(1e-3 * k, np.zeros(3), np.zeros(3), held)
    >>> round(estimator.mass_kg, 2)   # kg
    2.99
    """

    def __init__(self, prediction, gamma_prediction_1_s: float = DEFAULT_GAMMA_PREDICTION_1_S,
                 gamma_tracking: float = DEFAULT_GAMMA_TRACKING, regressor_floor_Nm_kg: float = DEFAULT_REGRESSOR_FLOOR_NM_KG,
                 filter_hz: float = DEFAULT_PREDICTION_FILTER_HZ, mass_range_kg=DEFAULT_MASS_RANGE_KG,
                 initial_mass_kg: float = 0.0):
        self.prediction = prediction
        self.gamma_p = gain_scalar("gamma_prediction_1_s", gamma_prediction_1_s)
        self.gamma_t = gain_scalar("gamma_tracking", gamma_tracking)
        self.y0 = gain_scalar("regressor_floor_Nm_kg", regressor_floor_Nm_kg, positive=True)
        self.filter_hz = gain_scalar("filter_hz", filter_hz, positive=True)
        lo, hi = (float(v) for v in mass_range_kg)
        if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
            raise FlexrobotError(f"payload mass range {mass_range_kg!r} kg: expected 0 <= min < max")
        self.mass_range_kg = (lo, hi)
        self.initial_mass_kg = float(np.clip(initial_mass_kg, lo, hi))
        self.reset()

    def reset(self) -> None:
        """Back to the initial estimate, filters empty.

        Examples
        --------
        >>> import numpy as np
        >>> y = np.array([0.0, 0.0, 10.0])   # N m/kg
        >>> estimator = PayloadEstimator(lambda t_s, theta, theta_dot, theta_ddot: (np.zeros(3), y))
        >>> held = 3.0 * y   # N m: what a 3 kg payload needs beyond the model
        >>> _ = [estimator.update(1e-3 * k, np.zeros(3), np.zeros(3), held) for k in range(10)]
        >>> estimator.reset()
        >>> estimator.mass_kg
        0.0
        """
        self.mass_kg = self.initial_mass_kg
        self._last = None
        self._r_f = None
        self._y_f = None

    def prediction_sample(self, t_s, theta, theta_dot, tau_held):
        """(dt, r, y) of the hold interval ending at ``t_s`` (None at the first call): the torque held over it,
        ``tau_held``, minus the model's torque, and the regressor, at the interval's mean state.

        Parameters
        ----------
        t_s : float
            End of the interval (s).
        theta, theta_dot : array_like (3,)
            Measured drive angles (rad) and rates (rad/s) at ``t_s``.
        tau_held : array_like (3,) or None
            The torque applied over the interval (N m).

        Examples
        --------
        >>> import numpy as np
        >>> y = np.array([0.0, 0.0, 10.0])   # N m/kg
        >>> estimator = PayloadEstimator(lambda t_s, theta, theta_dot, theta_ddot: (np.zeros(3), y))
        >>> held = 3.0 * y   # N m: what a 3 kg payload needs beyond the model
        >>> estimator.prediction_sample(0.0, np.zeros(3), np.zeros(3), held) is None   # no interval yet
        True
        >>> dt, r, y = estimator.prediction_sample(0.001, np.zeros(3), np.zeros(3), held)
        >>> round(dt, 6), r   # s; N m
        (0.001, array([ 0.,  0., 30.]))
        """
        last, self._last = self._last, (float(t_s), np.array(theta, float), np.array(theta_dot, float))
        if last is None or tau_held is None or t_s <= last[0]:
            return None
        dt = float(t_s) - last[0]
        th, thd = 0.5 * (theta + last[1]), 0.5 * (theta_dot + last[2])
        thdd = (theta_dot - last[2]) / dt
        tau_model, y = self.prediction(float(t_s) - 0.5 * dt, th, thd, thdd)
        return dt, np.asarray(tau_held, float) - tau_model, y

    def update(self, t_s, theta, theta_dot, tau_held, regressor_desired=None, s=None) -> float:
        """One step of the law; returns the new ``mass_kg``.

        Parameters
        ----------
        t_s : float
            Time of the measurement (s).
        theta, theta_dot : (3,)
            Measured drive angles and rates.
        tau_held : (3,) or None
            The torque applied since the previous call (N m).
        regressor_desired : (3,), optional
            Y_d at ``t_s`` (tracking term; needs ``s``).
        s : (3,), optional
            The controller's sliding variable (rad/s).

        Examples
        --------
        >>> import numpy as np
        >>> y = np.array([0.0, 0.0, 10.0])   # N m/kg
        >>> estimator = PayloadEstimator(lambda t_s, theta, theta_dot, theta_ddot: (np.zeros(3), y))
        >>> held = 3.0 * y   # N m: what a 3 kg payload needs beyond the model
        >>> [round(estimator.update(1e-3 * k, np.zeros(3), np.zeros(3), held), 4) for k in range(4)]   # kg
        [0.0, 0.0, 0.0015, 0.0044]
        """
        sample = self.prediction_sample(t_s, theta, theta_dot, tau_held)
        if sample is None:
            return self.mass_kg
        dt, r, y = sample
        started = self._r_f is not None  # else the filters start at rest, consistent with the estimate (eps = 0)
        r_f = self._r_f.copy() if started else np.zeros(3)
        y_f = self._y_f.copy() if started else np.zeros(3)
        tracking = regressor_desired is not None and s is not None
        self.mass_kg = float(composite_step_kernel(
            float(self.mass_kg), float(dt), np.array(r, dtype=float), np.array(y, dtype=float),
            np.array(regressor_desired if tracking else np.zeros(3), dtype=float),
            np.array(s if tracking else np.zeros(3), dtype=float), tracking, self.gamma_p, self.gamma_t, self.y0,
            self.filter_hz, self.mass_range_kg[0], self.mass_range_kg[1], started, r_f, y_f))
        self._r_f, self._y_f = r_f, y_f
        return self.mass_kg
