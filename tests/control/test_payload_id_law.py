"""The composite adaptive law of payload_id on synthetic regressions (no robot, no closed loop on the flexible
plant): each step against the law written out (docs/control.md, Slotine & Li 1989), the sign of the tracking
term by a Lyapunov-stable loop that identifies a known mass, the projection, the hold interval's sample, the
regressor against the kinematics (virtual work), the linearised prediction about the reference."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control.payload_id import (LoadedModel, PayloadEstimator, PayloadRegressor, ReferencePrediction,
                                          StatePrediction)
from flexrobot.errors import FlexrobotError
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.kinematics import Kinematics

DT = 1e-3


class Regression:
    """A synthetic plant linear in the mass: tau_model = b(state), Y = y(state), both known; records the calls."""

    def __init__(self):
        self.calls = []

    @staticmethod
    def y(theta, theta_dot, theta_ddot):
        return np.array([3.0 + theta[0], -2.0 + 0.5 * theta_dot[1], 0.8 + 0.1 * theta_ddot[2]])

    @staticmethod
    def b(theta, theta_dot, theta_ddot):
        return np.array([1.0, -0.5, 0.25]) + theta

    def __call__(self, t_s, theta, theta_dot, theta_ddot):
        self.calls.append((t_s, np.array(theta), np.array(theta_dot), np.array(theta_ddot)))
        return self.b(theta, theta_dot, theta_ddot), self.y(theta, theta_dot, theta_ddot)


def _path(k):
    """Drive angles and rates at step k (rad, rad/s): a smooth, exciting motion."""
    t = k * DT
    return 0.3 * np.sin(2 * np.pi * np.array([1.0, 1.7, 2.3]) * t), \
        0.3 * 2 * np.pi * np.array([1.0, 1.7, 2.3]) * np.cos(2 * np.pi * np.array([1.0, 1.7, 2.3]) * t)


def test_each_step_is_the_composite_law():
    """m_hat_dot = -gamma_t Y_d^T s - gamma_p y_f^T eps / (y_f^T y_f + y_0^2), eps = m_hat y_f - r_f, filters
    x_f += (1 - exp(-2 pi f dt)) (x - x_f) started at (m_hat y, y), Euler over the interval, written out here."""
    m_true, gp, gt, y0, fc = 4.0, 30.0, 2.0, 1.5, 3.0
    reg = Regression()
    est = PayloadEstimator(reg, gamma_prediction_1_s=gp, gamma_tracking=gt, regressor_floor_Nm_kg=y0, filter_hz=fc,
                           mass_range_kg=(0.0, 50.0), initial_mass_kg=1.0)
    m, r_f, y_f = 1.0, None, None
    prev = None
    rng = np.random.default_rng(0)
    for k in range(40):
        theta, theta_dot = _path(k)
        y_d, s = rng.standard_normal(3), 1e-2 * rng.standard_normal(3)
        if prev is None:
            tau_held = None
        else:  # the torque a plant with m_true needs at the interval's mean state, plus a small misfit
            th, thd = 0.5 * (theta + prev[0]), 0.5 * (theta_dot + prev[1])
            thdd = (theta_dot - prev[1]) / DT
            tau_held = reg.b(th, thd, thdd) + m_true * reg.y(th, thd, thdd) + 0.01 * np.sin(k)
        got = est.update(k * DT, theta, theta_dot, tau_held, y_d, s)
        if prev is not None:
            r = tau_held - reg.b(th, thd, thdd)
            y = reg.y(th, thd, thdd)
            a = 1.0 - np.exp(-2 * np.pi * fc * DT)
            if r_f is None:
                r_f, y_f = m * y, y
            else:
                r_f, y_f = r_f + a * (r - r_f), y_f + a * (y - y_f)
            eps = m * y_f - r_f
            m = m + DT * (-gt * y_d @ s - gp * (y_f @ eps) / (y_f @ y_f + y0 ** 2))
        prev = (theta, theta_dot)
        assert got == pytest.approx(m, rel=1e-13, abs=1e-15)
        assert est.mass_kg == got
    assert abs(m - 1.0) > 0.05  # the law really moved the estimate


def test_prediction_alone_converges_to_the_true_mass_at_its_rate():
    """Without the tracking term the error is a two-pole response: the filter's (2 pi 20 Hz, fast here) and the
    normalised gradient's, gamma_p |y|^2 / (|y|^2 + y_0^2) (1/s), which sets the late decay rate: gamma_p for
    |y| >> y_0, half of it for |y| = y_0. The estimate ends on the true mass, from below without overshoot."""
    m_true = 7.5
    for y_norm, y0, fastest in ((10.0, 1.0, 1.0), (1.0, 1.0, 0.5)):
        y = np.array([0.0, 0.6, 0.8]) * y_norm
        est = PayloadEstimator(lambda *args: (np.zeros(3), y), gamma_prediction_1_s=40.0, regressor_floor_Nm_kg=y0,
                               filter_hz=20.0)
        history = [est.update(k * DT, np.zeros(3), np.zeros(3), m_true * y) for k in range(1500)]
        err = np.abs(m_true - np.array(history))
        assert err[-1] < 1e-3 * m_true
        # the gain is gamma_p |y|^2 / (|y|^2 + y_0^2): the late decay rate (per s) of the error
        late = np.log(err[200] / err[400]) / 0.2
        gain = 40.0 * y_norm ** 2 / (y_norm ** 2 + y0 ** 2)
        assert late == pytest.approx(gain, rel=0.05)  # (Euler: -ln(1 - gain dt) / dt, 2 % above)
        assert gain == pytest.approx(40.0 * fastest, rel=0.02)
        assert np.all(np.diff(history[1:]) >= -1e-12)  # from below, monotonic (no overshoot of this 2-pole law)


def test_tracking_term_alone_identifies_the_payload_in_a_stable_loop():
    """The tracking term's sign is the Lyapunov one: a three-drive plant M theta_ddot = tau - m Y (Y: the weight
    of one kilogram on the drives), controlled by tau = m_hat Y - M (c e_dot + K s) with s = e_dot + c e, e =
    theta - theta_d, theta_d = 0: V = s^T M s / 2 + (m_hat - m)^2 / (2 gamma_t) decreases, m_hat -> m. The
    opposite sign drives m_hat away."""
    mass_matrix = np.diag([0.4, 0.35, 0.45]) + 0.05
    y = np.array([-2.0, -1.3, -1.3])  # N m/kg
    m_true, c, k = 12.0, 20.0, 30.0

    def run(sign):
        est = PayloadEstimator(lambda *args: (np.zeros(3), y), gamma_prediction_1_s=0.0,
                               gamma_tracking=sign * 10.0, mass_range_kg=(0.0, 100.0))
        theta, theta_dot, tau = np.full(3, 0.01), np.zeros(3), np.zeros(3)
        lyapunov = []
        for step in range(3000):
            s = theta_dot + c * theta
            est.update(step * DT, theta, theta_dot, tau, y, s)
            tau = est.mass_kg * y - mass_matrix @ (c * theta_dot + k * s)
            theta_dot = theta_dot + DT * np.linalg.solve(mass_matrix, tau - m_true * y)
            theta = theta + DT * theta_dot
            lyapunov.append(0.5 * s @ mass_matrix @ s + (est.mass_kg - m_true) ** 2 / (2 * 10.0))
        return est.mass_kg, np.array(lyapunov)

    m_hat, v = run(1.0)
    assert m_hat == pytest.approx(m_true, rel=1e-3)
    assert v[-1] < 1e-6 * v[0] and np.all(np.diff(v) <= 1e-9 * v[0])  # V never grows (to the Euler step's error)
    with pytest.raises(FlexrobotError):  # a negative gain is refused: the law's sign is fixed
        run(-1.0)


def test_projection_clips_at_both_bounds():
    y = np.array([0.0, 0.0, 10.0])
    pull_down = PayloadEstimator(lambda *args: (np.zeros(3), y), mass_range_kg=(2.0, 9.0), initial_mass_kg=5.0)
    pull_up = PayloadEstimator(lambda *args: (np.zeros(3), y), mass_range_kg=(2.0, 9.0), initial_mass_kg=5.0)
    for k in range(400):
        pull_down.update(k * DT, np.zeros(3), np.zeros(3), 0.0 * y)  # the torque of no payload
        pull_up.update(k * DT, np.zeros(3), np.zeros(3), 50.0 * y)  # of 50 kg
    assert pull_down.mass_kg == 2.0 and pull_up.mass_kg == 9.0
    assert PayloadEstimator(None, mass_range_kg=(2.0, 9.0), initial_mass_kg=-1.0).mass_kg == 2.0
    assert PayloadEstimator(None, mass_range_kg=(2.0, 9.0), initial_mass_kg=3.5).mass_kg == 3.5
    for bad in ((-1.0, 5.0), (3.0, 3.0), (3.0, 1.0), (0.0, np.inf), (np.nan, 1.0)):
        with pytest.raises(FlexrobotError, match="mass range"):
            PayloadEstimator(None, mass_range_kg=bad)
    assert PayloadEstimator(None, mass_range_kg=(0.0, 1.0)).mass_range_kg == (0.0, 1.0)
    for name, kwargs in (("regressor_floor", dict(regressor_floor_Nm_kg=0.0)), ("filter_hz", dict(filter_hz=0.0)),
                         ("gamma_prediction", dict(gamma_prediction_1_s=-1.0))):
        with pytest.raises(FlexrobotError, match=name):
            PayloadEstimator(None, **kwargs)


def test_prediction_sample_is_the_hold_interval_at_its_mean_state():
    reg = Regression()
    est = PayloadEstimator(reg)
    th0, thd0 = np.array([0.1, 0.2, 0.3]), np.array([1.0, -1.0, 0.5])
    th1, thd1 = np.array([0.12, 0.19, 0.33]), np.array([1.4, -1.2, 0.5])
    tau = np.array([5.0, 6.0, 7.0])
    assert est.prediction_sample(0.010, th0, thd0, tau) is None  # no interval yet
    dt, r, y = est.prediction_sample(0.012, th1, thd1, tau)
    t_mid, th, thd, thdd = reg.calls[-1]
    assert dt == pytest.approx(0.002, rel=1e-12) and t_mid == pytest.approx(0.011, rel=1e-12)
    np.testing.assert_allclose(th, 0.5 * (th0 + th1), rtol=1e-15)
    np.testing.assert_allclose(thd, 0.5 * (thd0 + thd1), rtol=1e-15)
    np.testing.assert_allclose(thdd, (thd1 - thd0) / 0.002, rtol=1e-12)
    np.testing.assert_allclose(r, tau - reg.b(th, thd, thdd), rtol=1e-15)
    np.testing.assert_allclose(y, reg.y(th, thd, thdd), rtol=1e-15)
    # the same instant again, an earlier one, or no torque held: no sample (and the estimate stays)
    assert est.prediction_sample(0.012, th1, thd1, tau) is None
    assert est.prediction_sample(0.011, th1, thd1, tau) is None
    assert est.prediction_sample(0.013, th1, thd1, None) is None
    assert est.update(0.014, th1, thd1, None, np.ones(3), None) == 0.0  # tracking term needs s too
    est.reset()
    assert est.prediction_sample(0.015, th1, thd1, tau) is None  # reset forgets the last sample


@pytest.fixture(scope="module")
def robot():
    cfg = default_config()
    kin = Kinematics(cfg)
    p = np.array([0.04, -0.03, -0.72])
    return cfg, kin, p, kin.inverse(p)[:, 0], PayloadRegressor(cfg, kin)


def test_regressor_is_the_virtual_work_of_one_accelerated_kilogram(robot):
    """At rest with drive accelerations theta_ddot: P_ddot = J^-1 theta_ddot (J = d theta/dP), and one kilogram
    needs Y = J^-T (P_ddot - g); its reduced inertia per kilogram is J^-T J^-1."""
    cfg, kin, p, theta1, regressor = robot
    jac = kin.drive_jacobian(p)
    theta_ddot = np.array([0.5, -1.0, 2.0])
    p_ddot = np.linalg.solve(jac, theta_ddot)
    y = regressor.torques(theta1, np.zeros(3), theta_ddot)
    np.testing.assert_allclose(y, np.linalg.solve(jac.T, p_ddot - cfg.gravity), rtol=1e-8, atol=1e-9)
    inv = np.linalg.inv(jac)
    np.testing.assert_allclose(regressor.mass_matrix(theta1), inv.T @ inv, rtol=1e-8, atol=1e-10)


def test_loaded_model_adds_the_estimate_and_nothing_at_zero(robot):
    cfg, kin, p, theta1, regressor = robot
    base = RigidModel(cfg.with_load(0.0), kin)
    est = PayloadEstimator(None, initial_mass_kg=0.0)
    loaded = LoadedModel(base, regressor, est)
    args = (theta1, np.array([0.1, 0.0, -0.1]), np.array([1.0, 2.0, -1.0]))
    np.testing.assert_array_equal(loaded.torques(*args), base.torques(*args))
    np.testing.assert_array_equal(loaded.mass_matrix(theta1), base.mass_matrix(theta1))
    est.mass_kg = 7.0  # the model follows the estimate at every call
    heavy = RigidModel(cfg.with_load(7.0 / cfg.total_link_mass_kg), kin)
    np.testing.assert_allclose(loaded.torques(*args), heavy.torques(*args), rtol=1e-9)
    np.testing.assert_allclose(loaded.mass_matrix(theta1), heavy.mass_matrix(theta1), rtol=1e-9)
    tau_model, y = StatePrediction(base, regressor)(0.0, *args)
    np.testing.assert_allclose(tau_model + 7.0 * y, heavy.torques(*args), rtol=1e-9)


class _Table:
    """A stand-in Tau0Table: value(t) and inertia(t) linear in t, on a grid of dt_s."""

    dt_s = 0.004

    def __init__(self, value, inertia):
        self.value, self.inertia_0 = np.asarray(value, float), np.asarray(inertia, float)

    def __call__(self, t_s):
        return self.value * (1.0 + t_s)

    def inertia(self, t_s):
        return self.inertia_0 * (1.0 + t_s)


class _Reference:
    def __init__(self):
        self.asked = []

    def joint(self, t_s):
        self.asked.append(t_s)
        return np.zeros(3), np.zeros(3), np.array([1.0, 2.0, 3.0]) * (1.0 + t_s)


def test_reference_prediction_is_linear_about_the_reference_at_the_nearest_control_instant():
    """tau_model = tau_0(t) + M0(t) (theta_ddot - theta_d_ddot(node)), Y = Y_d(t) + M_p(t) (...), with the
    reference's acceleration at the grid node nearest t (the controller's instants, where it is cached)."""
    ref = _Reference()
    tau0 = _Table([1.0, 2.0, 3.0], np.diag([0.5, 0.6, 0.7]) + 0.1)
    reg = _Table([-2.0, -1.0, -1.5], np.diag([0.2, 0.3, 0.1]))
    pred = ReferencePrediction(ref, tau0, reg)
    t = 0.0135  # nodes at multiples of 0.004: the nearest is 0.012
    acc = np.array([4.0, -1.0, 0.5])
    tau_model, y = pred(t, np.zeros(3), np.zeros(3), acc)
    assert ref.asked[-1] == pytest.approx(0.012, abs=1e-15)
    d = acc - np.array([1.0, 2.0, 3.0]) * 1.012
    np.testing.assert_allclose(tau_model, tau0(t) + tau0.inertia(t) @ d, rtol=1e-14)
    np.testing.assert_allclose(y, reg(t) + reg.inertia(t) @ d, rtol=1e-14)
    pred(0.0142, np.zeros(3), np.zeros(3), acc)
    assert ref.asked[-1] == pytest.approx(0.016, abs=1e-15)


def test_tracking_term_needs_both_the_desired_regressor_and_s():
    """Y_d without s (or s without Y_d): the prediction law alone, as if neither were given."""
    y = np.array([0.0, 3.0, 4.0])
    runs = []
    for y_d, s in ((None, None), (np.ones(3), None), (None, np.ones(3))):
        est = PayloadEstimator(lambda *args: (np.zeros(3), y), gamma_tracking=50.0)
        runs.append([est.update(k * DT, np.zeros(3), np.zeros(3), 2.0 * y, y_d, s) for k in range(20)])
    assert runs[0] == runs[1] == runs[2] and runs[0][-1] > 0.0
