"""The sensors against their closed forms: white noise of the stated deviation in the generator's order, the rate
filter's response to a ramp, the platform error through J, the complementary filter's exponential, the
validations. Fast (no plant)."""

import numpy as np
import pytest

from flexrobot.errors import FlexrobotError
from flexrobot.sensors import NOISE_BLOCK, Measurement, SensorModel, Sensors

PERIOD = 1e-3
J = np.array([[-1.7, 0.28, -2.3], [1.2, -1.4, -2.2], [1.1, 1.8, -1.8]])  # rad/m


class LinearReference:
    """theta_d = theta0 + w t, P_d = P0 + v t, a constant drive Jacobian J (rad/m)."""

    theta0, w = np.array([0.2, 0.1, 0.4]), np.array([0.5, -0.3, 0.2])
    p0, v = np.array([0.05, -0.02, -0.7]), np.array([0.1, 0.05, -0.02])

    def joint(self, t):
        return self.theta0 + self.w * t, self.w.copy(), np.zeros(3)

    def task(self, t):
        return self.p0 + self.v * t, self.v.copy(), np.zeros(3)

    def drive_jacobian(self, t):
        return J


def quiet(**kwargs):
    return SensorModel(encoder_noise_rad=0.0, platform_noise_m=0.0, strain_noise=0.0, **kwargs)


def sample(t, theta, theta_dot, p=None, p_dot=None, strain=None):
    return Measurement(t, np.asarray(theta, float), np.asarray(theta_dot, float),
                       None if p is None else np.asarray(p, float), None if p_dot is None else np.asarray(p_dot, float),
                       strain=strain)


def test_rates_of_a_ramp_follow_the_first_order_filter():
    """Backward differences (= v) through y_k = (1 - a) y_(k-1) + a v, a = T / (T + tau_f): y_k = v (1 - (1 - a)^k)
    from y_0 = the first sample's true rate (0 here)."""
    ref = LinearReference()
    sensors = Sensors(quiet(velocity_filter_hz=50.0), PERIOD, ref, "platform")
    a = PERIOD / (PERIOD + 1.0 / (2 * np.pi * 50.0))
    v_theta, v_p = np.array([0.3, -0.2, 0.1]), np.array([0.02, 0.01, -0.03])
    for k in range(12):
        t = k * PERIOD
        m = sensors.read(sample(t, v_theta * t, np.zeros(3), v_p * t, np.zeros(3)))
        np.testing.assert_allclose(m.theta1_rad, v_theta * t, rtol=0, atol=1e-15)  # no noise: the true angle
        np.testing.assert_allclose(m.theta1_dot_rad_s, v_theta * (1 - (1 - a) ** k), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(m.platform_dot_m_s, v_p * (1 - (1 - a) ** k), rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(m.platform_m, v_p * t, atol=1e-15)


def test_encoder_error_is_the_drive_error():
    ref = LinearReference()
    sensors = Sensors(quiet(), PERIOD, ref, "encoders")
    theta, theta_dot = np.array([0.21, 0.08, 0.43]), np.array([0.1, 0.2, -0.1])
    m = sensors.read(sample(0.0, theta, theta_dot, np.zeros(3), np.zeros(3)))  # the plant tells P
    np.testing.assert_allclose(m.error_rad, theta - ref.theta0, rtol=1e-14)
    np.testing.assert_allclose(m.error_dot_rad_s, theta_dot - ref.w, rtol=1e-14)
    assert m.platform_m is None and m.platform_dot_m_s is None


def test_platform_error_is_the_task_error_through_the_drive_jacobian():
    ref = LinearReference()
    sensors = Sensors(quiet(), PERIOD, ref, "platform")
    t = 0.0
    p, p_dot = ref.p0 + [1e-3, -2e-3, 5e-4], np.array([0.12, 0.03, -0.01])
    m = sensors.read(sample(t, ref.theta0, ref.w, p, p_dot))
    np.testing.assert_allclose(m.error_rad, J @ (p - ref.p0), rtol=1e-13)
    np.testing.assert_allclose(m.error_dot_rad_s, J @ (p_dot - ref.v), rtol=1e-13)
    with pytest.raises(FlexrobotError, match="platform"):
        sensors.with_error(sample(t, ref.theta0, ref.w))


def test_fused_error_low_passes_the_platform_correction():
    """delta = J (P - P_d) - e_enc starts in steady state, then after a step follows
    delta_f = delta + (delta_0 - delta) exp(-w t), e = e_enc + delta_f, e_dot = e_enc_dot + w (delta - delta_f)."""
    ref = LinearReference()
    fusion_hz = 5.0
    sensors = Sensors(quiet(fusion_hz=fusion_hz), PERIOD, ref, "fused")
    w = 2 * np.pi * fusion_hz
    dp0, dp1 = np.array([1e-3, 0.0, -1e-3]), np.array([-2e-3, 1e-3, 0.0])
    e_enc = np.array([1e-3, -2e-3, 0.5e-3])
    delta0, delta1 = J @ dp0 - e_enc, J @ dp1 - e_enc
    for k in range(30):
        t = k * PERIOD
        theta_d, theta_dot_d, _ = ref.joint(t)
        p_d, p_dot_d, _ = ref.task(t)
        dp = dp0 if k == 0 else dp1
        m = sensors.with_error(sample(t, theta_d + e_enc, theta_dot_d, p_d + dp, p_dot_d))
        delta_f = delta0 if k == 0 else delta1 + (delta0 - delta1) * np.exp(-w * t)
        np.testing.assert_allclose(m.error_rad, e_enc + delta_f, rtol=1e-10, atol=1e-15)
        np.testing.assert_allclose(m.error_dot_rad_s, w * ((delta1 if k else delta0) - delta_f), rtol=1e-9, atol=1e-12)


def test_noise_is_the_seeded_generator_in_order_over_many_blocks():
    model = SensorModel(encoder_noise_rad=2e-5, platform_noise_m=3e-5, seed=7)
    sensors = Sensors(model, PERIOD, LinearReference(), "platform")
    n = NOISE_BLOCK // 6 * 3 + 5  # reads across several of the generator's blocks
    reads = [sensors.read(sample(k * PERIOD, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))) for k in range(n)]
    draws = np.random.default_rng(7).standard_normal(6 * n).reshape(n, 6)  # 3 for theta, 3 for P per read
    np.testing.assert_allclose([m.theta1_rad for m in reads], 2e-5 * draws[:, :3], rtol=1e-14)
    np.testing.assert_allclose([m.platform_m for m in reads], 3e-5 * draws[:, 3:], rtol=1e-14)
    sensors.reset()
    again = sensors.read(sample(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3)))
    np.testing.assert_array_equal(again.theta1_rad, reads[0].theta1_rad)


def test_too_many_gauges_are_refused():
    sensors = Sensors(quiet(), PERIOD, LinearReference(), "encoders")
    with pytest.raises(FlexrobotError, match="strain gauges"):
        sensors.read(sample(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3), strain=np.zeros(13)))
    assert len(sensors.read(sample(0.0, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3),
                                   strain=np.zeros(12))).strain) == 12


@pytest.mark.parametrize("key", ["encoder_noise_rad", "platform_noise_m", "strain_noise"])
@pytest.mark.parametrize("value", [-1e-6, float("nan"), float("inf")])
def test_noise_levels_must_be_finite_and_non_negative(key, value):
    with pytest.raises(FlexrobotError, match=key):
        SensorModel(**{key: value})
    SensorModel(**{key: 0.0})  # no noise is allowed


@pytest.mark.parametrize("key", ["velocity_filter_hz", "fusion_hz", "strain_filter_hz"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan"), float("inf")])
def test_filter_frequencies_must_be_finite_and_positive(key, value):
    with pytest.raises(FlexrobotError, match=key):
        SensorModel(**{key: value})


def test_unknown_measurement_is_refused():
    with pytest.raises(FlexrobotError, match="measurement 'gps'"):
        Sensors(SensorModel(), PERIOD, LinearReference(), "gps")


def test_gauge_noise_follows_the_angles_and_positions_draws():
    """Each read draws 3 (theta), 3 (P), then one per gauge; with a wide amplifier (a = 1) the strain is the draw."""
    model = SensorModel(encoder_noise_rad=0.0, platform_noise_m=0.0, strain_noise=2e-7, strain_filter_hz=1e6, seed=3)
    sensors = Sensors(model, PERIOD, LinearReference(), "encoders")
    n, gauges = 50, 4
    reads = [sensors.read(sample(k * PERIOD, np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3),
                                 strain=np.full(gauges, 1e-5))) for k in range(n)]
    draws = np.random.default_rng(3).standard_normal((6 + gauges) * n).reshape(n, 6 + gauges)
    np.testing.assert_allclose([m.strain for m in reads], 1e-5 + 2e-7 * draws[:, 6:], rtol=1e-12)
