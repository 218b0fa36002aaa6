"""The model-based drive-rate observer: it converges to the true rate of a rigid drive integrated independently
(scipy) under a held torque and an unknown constant disturbance; its noise gain at 150-500 Hz is below the
sensors' differenced rate (flexrobot.sensors.Sensors, the other implementation); the sampled loop's matrix with
the observer is the recursion the controller runs."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm
from scipy.signal import welch

from flexrobot.config import default_config
from flexrobot.control.active_damping import SampledServoLoop
from flexrobot.control.rate_observer import DriveRateObserver, observer_gain
from flexrobot.errors import FlexrobotError
from flexrobot.linearization import linearize
from flexrobot.sensors import Measurement, SensorModel, Sensors
from flexrobot.system import RobotModel

T = 1e-3


def test_converges_to_the_true_rate_of_a_noise_free_drive_with_an_unknown_disturbance():
    inertia, disturbance = 0.7, 3.0  # kg m^2; N m the model does not know
    n = 400
    taus = 5.0 * np.sin(2 * np.pi * 2.0 * np.arange(n) * T)  # held over [kT, (k+1)T]
    obs = DriveRateObserver(50.0, T)
    x = np.array([0.2, 0.0])
    obs.reset(np.full(3, x[0]), np.zeros(3))
    errors = []
    for k in range(n):
        sol = solve_ivp(lambda t, y: [y[1], (taus[k] + disturbance) / inertia], (0.0, T), x, rtol=1e-12, atol=1e-14)
        x = sol.y[:, -1]
        omega = obs.update(np.full(3, x[0]), np.full(3, taus[k] / inertia))
        errors.append(abs(omega[0] - x[1]))
    assert errors[10] > 1e-3  # the disturbance is felt at first
    assert max(errors[-50:]) < 1e-7  # rad/s; the rate itself is ~1 rad/s


def _rate_noise(rates, band):
    f, p = welch(rates, fs=1.0 / T, nperseg=1024)
    inside = (f >= band[0]) & (f <= band[1])
    return float(np.sum(p[inside]))


@pytest.mark.parametrize("bandwidth_hz, order, bound", [(50.0, 3, 0.1), (100.0, 3, 0.8), (100.0, 2, 0.15)])
def test_noise_gain_at_150_to_500_hz_is_below_the_differenced_encoders(bandwidth_hz, order, bound):
    """Measured power ratios (observer / differencer, 150-500 Hz): 0.057, 0.62, 0.092."""
    class AtRest:  # a reference at rest at 0 (the error is the measured angle)
        def joint(self, t_s):
            return np.zeros(3), np.zeros(3), np.zeros(3)

    model = SensorModel(encoder_noise_rad=5e-6)
    sensors = Sensors(model, T, AtRest(), measurement="encoders")
    obs = DriveRateObserver(bandwidth_hz, T, order)
    obs.reset(np.zeros(3), np.zeros(3))
    diff, est = [], []
    for k in range(20000):
        meas = sensors.read(Measurement(k * T, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)))
        diff.append(meas.theta1_dot_rad_s[0])
        est.append(obs.update(meas.theta1_rad, np.zeros(3))[0])  # the drive at rest: the model's acceleration 0
    ratio = _rate_noise(np.array(est[1000:]), (150.0, 500.0)) / _rate_noise(np.array(diff[1000:]), (150.0, 500.0))
    assert ratio < bound


def test_bandwidth_outside_nyquist_and_bad_order_are_refused():
    with pytest.raises(FlexrobotError, match="rate observer"):
        observer_gain(600.0, T)
    with pytest.raises(FlexrobotError, match="order"):
        observer_gain(50.0, T, order=4)


def test_second_order_observer_converges_without_a_disturbance():
    """Without the model-error state: exact on the model's own acceleration (a double integrator)."""
    obs = DriveRateObserver(100.0, T, order=2)
    obs.reset(np.zeros(3), np.full(3, 0.3))  # a wrong initial rate (rad/s)
    acc = 4.0  # rad/s^2, known to the model
    for k in range(1, 101):
        omega = obs.update(np.full(3, 0.5 * acc * (k * T) ** 2), np.full(3, acc))
    assert np.allclose(omega, acc * 100 * T, atol=1e-9)


@pytest.mark.parametrize("order", [2, 3])
def test_sampled_loop_with_the_observer_is_the_recursion_the_controller_runs(order):
    """P(0)^k applied to an initial deviation against a step-by-step run of the discretised plant under
    tau = -K_P theta - K_D omega_hat with DriveRateObserver fed M0^-1 tau."""
    cfg = default_config().with_fem(elements=1)
    lin = linearize(cfg, np.array([0.0, 0.0, -0.7]))
    inertia = np.diag([0.66, 0.70, 0.70]) + 0.01
    kp, kd = 6000.0, 130.0
    loop = SampledServoLoop(lin, RobotModel.from_config(cfg).link, kp, kd, T, 200.0, 500.0,
                            rate_observer_hz=80.0, drive_inertia=inertia, rate_observer_order=order)
    n = lin.A.shape[0]
    aug = np.zeros((n + 3, n + 3))
    aug[:n, :n], aug[:n, n:] = lin.A, lin.B
    hold = expm(aug * T)
    ad, bd = hold[:n, :n], hold[:n, n:]
    x = np.zeros(n)
    x[0], x[n // 2 + 1] = 1e-3, 0.05  # a drive angle and a rate
    obs = DriveRateObserver(80.0, T, order)
    obs.reset(x[:3], x[n // 2:n // 2 + 3])
    z = np.zeros(loop.p0.shape[0])
    z[:n], z[n:n + 3], z[n + 3:n + 6], z[n + 18:n + 21] = x, x[:3], x[n // 2:n // 2 + 3], x[:3]
    p = loop.matrix(np.zeros((3, 6)))
    for _ in range(60):
        tau = -kp * x[:3] - kd * obs.state[1]
        x = ad @ x + bd @ tau
        omega = obs.update(x[:3], np.linalg.solve(inertia, tau))
        z = p @ z
    assert np.allclose(z[:n], x, rtol=1e-8, atol=1e-12)
    assert np.allclose(z[n + 3:n + 6], omega, rtol=1e-8, atol=1e-12)


@pytest.mark.parametrize("bandwidth_hz", [0.0, 500.0, -1.0, float("nan")])
def test_the_bandwidth_must_be_positive_and_below_nyquist(bandwidth_hz):
    """At T = 1 ms the observer's poles exp(-2 pi f_o T) need 0 < f_o < 500 Hz; the message gives the range."""
    with pytest.raises(FlexrobotError, match=r"must be in \(0, 500\) Hz"):
        observer_gain(bandwidth_hz, 1e-3)
    assert observer_gain(499.0, 1e-3).shape == (3,)
