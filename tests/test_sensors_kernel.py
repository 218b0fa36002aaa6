"""The sensors' compiled read against the per-sample numpy code it replaced (kept here only): the same noise
stream and the same measurements, to 1e-15, on a sequence recorded from the flexible plant."""

from dataclasses import replace

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control import Reference
from flexrobot.dynamics import RobotPlant
from flexrobot.kinematics import Kinematics
from flexrobot.sensors import MEASUREMENTS, Measurement, SensorModel, Sensors
from flexrobot.trajectories import paper_circle

FIELDS = ("theta1_rad", "theta1_dot_rad_s", "platform_m", "platform_dot_m_s", "error_rad", "error_dot_rad_s",
          "strain", "strain_rate_1_s")


class _NumpySensors:
    """The previous ``Sensors.read`` (numpy, one sample at a time), the reference of the compiled one."""

    def __init__(self, model, period_s, reference, measurement):
        self.model, self.period_s, self.reference, self.measurement = model, period_s, reference, measurement
        tau_f = 1.0 / (2.0 * np.pi * model.velocity_filter_hz)
        self._smoothing = self.period_s / (self.period_s + tau_f)
        self._strain_smoothing = 1.0 - np.exp(-2.0 * np.pi * model.strain_filter_hz * self.period_s)
        self._rng = np.random.default_rng(model.seed)
        self._last = self._fusion = self._strain = None

    def read(self, true):
        rng, sm = self._rng, self.model
        theta = true.theta1_rad + sm.encoder_noise_rad * rng.standard_normal(3)
        p = true.platform_m + sm.platform_noise_m * rng.standard_normal(3)
        if self._last is None:
            theta_dot, p_dot = np.array(true.theta1_dot_rad_s, dtype=float), np.array(true.platform_dot_m_s, dtype=float)
        else:
            a = self._smoothing
            theta_dot = (1 - a) * self._last[2] + a * (theta - self._last[0]) / self.period_s
            p_dot = (1 - a) * self._last[3] + a * (p - self._last[1]) / self.period_s
        self._last = (theta, p, theta_dot, p_dot)
        if self.measurement == "encoders":
            meas = Measurement(true.t_s, theta, theta_dot)
        else:
            meas = Measurement(true.t_s, theta, theta_dot, p, p_dot)
        if true.strain is not None:
            meas = replace(meas, **self._gauges(np.asarray(true.strain, dtype=float), rng))
        return self.with_error(meas)

    def _gauges(self, strain, rng):
        noisy = strain + self.model.strain_noise * rng.standard_normal(strain.shape)
        if self._strain is None:
            self._strain = (noisy, np.zeros_like(noisy))
            return {"strain": noisy, "strain_rate_1_s": np.zeros_like(noisy)}
        last, rate = self._strain
        filtered = last + self._strain_smoothing * (noisy - last)
        a = self._smoothing
        rate = (1 - a) * rate + a * (filtered - last) / self.period_s
        self._strain = (filtered, rate)
        return {"strain": filtered, "strain_rate_1_s": rate}

    def with_error(self, meas):
        t_s = meas.t_s
        if self.measurement == "platform":
            e, e_dot = self._platform_error(meas)
            return replace(meas, error_rad=e, error_dot_rad_s=e_dot)
        theta_d, theta_dot_d, _ = self.reference.joint(t_s)
        e, e_dot = meas.theta1_rad - theta_d, meas.theta1_dot_rad_s - theta_dot_d
        if self.measurement == "fused":
            delta = self._platform_error(meas)[0] - e
            if self._fusion is None:
                self._fusion = (float(t_s), delta.copy())
            t_prev, delta_f = self._fusion
            w = 2.0 * np.pi * self.model.fusion_hz
            delta_f = delta_f + (1.0 - np.exp(-w * max(float(t_s) - t_prev, 0.0))) * (delta - delta_f)
            self._fusion = (float(t_s), delta_f)
            e, e_dot = e + delta_f, e_dot + w * (delta - delta_f)
        return replace(meas, error_rad=e, error_dot_rad_s=e_dot)

    def _platform_error(self, meas):
        p_d, p_dot_d, _ = self.reference.task(meas.t_s)
        jac = self.reference.drive_jacobian(meas.t_s)
        return jac @ (meas.platform_m - p_d), jac @ (meas.platform_dot_m_s - p_dot_d)


@pytest.fixture(scope="module")
def recorded():
    """400 true samples of the flexible plant pushed off its static torques (it moves, its links vibrate), and the
    paper circle's reference (the plant starts at its first point, so the errors are of the order of the motion)."""
    cfg = default_config()
    trajectory = paper_circle()
    plant = RobotPlant(cfg, np.asarray(trajectory.state(0.0)[0]))
    samples = []
    for k in range(400):
        samples.append(plant.measure())
        t = k * 1e-3
        plant.advance((k + 1) * 1e-3, plant.holding_torques + 0.5 * np.sin(2 * np.pi * np.array([3.0, 5.0, 7.0]) * t))
    reference = Reference(Kinematics(cfg), trajectory)
    reference.tabulate(1e-3 * np.arange(200))  # half tabulated, half through the cache: both paths of the lookup
    return samples, reference


@pytest.mark.parametrize("measurement", MEASUREMENTS)
@pytest.mark.parametrize("model", [SensorModel(), SensorModel(encoder_noise_rad=1e-4, platform_noise_m=1e-4,
                                                               velocity_filter_hz=50.0, fusion_hz=3.0, seed=7)])
def test_the_compiled_read_gives_the_numpy_measurements(recorded, measurement, model):
    samples, reference = recorded
    new, old = Sensors(model, 1e-3, reference, measurement), _NumpySensors(model, 1e-3, reference, measurement)
    strainless = [replace(m, strain=None) for m in samples[:50]]
    for true in samples + strainless:  # a plant without gauges after 400 samples: their draws stop, the rest goes on
        a, b = new.read(true), old.read(true)
        assert a.t_s == b.t_s
        for name in FIELDS:
            x, y = getattr(a, name), getattr(b, name)
            assert (x is None) == (y is None), name
            if y is not None:
                assert x.shape == y.shape
                np.testing.assert_allclose(x, y, rtol=0, atol=1e-15 * max(1.0, np.abs(y).max()), err_msg=name)
    assert a.platform_m is None if measurement == "encoders" else a.platform_m is not None
    # the noise stream itself: the next draw of the generator is the same (nothing drawn ahead is lost in order)
    new.reset()
    assert np.array_equal(new.read(samples[0]).theta1_rad, _NumpySensors(model, 1e-3, reference, measurement)
                          .read(samples[0]).theta1_rad)


def test_measurements_do_not_share_their_arrays(recorded):
    """A controller may keep a measurement: the next read must not change it."""
    samples, reference = recorded
    sensors = Sensors(SensorModel(), 1e-3, reference, "fused")
    first = sensors.read(samples[0])
    kept = {name: getattr(first, name).copy() for name in FIELDS}
    sensors.read(samples[1])
    for name in FIELDS:
        assert np.array_equal(getattr(first, name), kept[name]), name
