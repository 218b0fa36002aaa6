"""The closed loop on a stub plant (no robot, no compiled code): what it logs, and the disturbance's sign.

The stub is three unit inertias in drive coordinates, theta_ddot = tau (exact over a held torque), whose
platform position is theta itself; it records what it is advanced with.
"""

import numpy as np

from flexrobot.control import Reference
from flexrobot.results import STATES_EVERY_S
from flexrobot.sensors import Measurement, SensorModel, Sensors
from flexrobot.simulation import closed_loop


class StubPlant:
    def __init__(self):
        self.t, self.theta, self.rate, self.torques = 0.0, np.zeros(3), np.zeros(3), []

    def reset(self, p0_m):
        pass

    def advance(self, t_end_s, tau):
        h = t_end_s - self.t
        tau = np.asarray(tau, dtype=float)
        self.torques.append(tau.copy())
        self.theta = self.theta + h * self.rate + 0.5 * h * h * tau
        self.rate = self.rate + h * tau
        self.t = t_end_s

    def measure(self):
        return Measurement(self.t, self.theta.copy(), self.rate.copy(), self.theta.copy(), self.rate.copy())

    def outputs(self):
        return {"stub_angle_rad": float(self.theta[0])}

    def snapshot(self):
        return self.theta.copy()

    def description(self):
        return {"rigid": True, "config_toml": "stub"}


class Constant:
    name, measurement, control_rate_hz = "constant", "encoders", 1000.0

    def reset(self):
        pass

    def torque(self, t_s, measurement):
        return np.array([1.0, -2.0, 0.5])


class StaticReference:
    def joint(self, t_s):
        return np.zeros(3), np.zeros(3), np.zeros(3)

    def task(self, t_s):
        return np.zeros(3), np.zeros(3), np.zeros(3)

    def drive_jacobian(self, t_s):
        return np.eye(3)


class Origin:
    def position(self, t_s):
        return np.zeros(3)


def test_the_disturbance_adds_to_the_controllers_torque_and_the_log_is_complete():
    plant = StubPlant()
    sensors = Sensors(SensorModel(encoder_noise_rad=0.0, platform_noise_m=0.0), 1e-3, StaticReference())
    push = np.array([0.25, 0.5, -1.0])
    res = closed_loop(plant, Constant(), sensors, Origin(), 0.05, disturbance=lambda t: push * t)
    n = 50
    assert len(plant.torques) == n and res.info["status"] == "ok"
    t = 1e-3 * np.arange(n)
    np.testing.assert_allclose(plant.torques, np.array([1.0, -2.0, 0.5]) + np.outer(t, push), atol=1e-15)
    np.testing.assert_allclose(res.tau_Nm, np.tile([1.0, -2.0, 0.5], (n, 1)))  # the controller's own torque
    np.testing.assert_allclose(res.extra["stub_angle_rad"], res.p_m[:, 0])  # the plant's outputs, per sample
    every = int(round(STATES_EVERY_S / 1e-3))
    np.testing.assert_allclose(res.states["t_s"], t[::every], atol=1e-15)  # a snapshot every 10 ms
    np.testing.assert_allclose(res.states["q"], res.p_m[::every])
    assert res.config_toml == "stub" and res.states["rigid"] is True
    assert 0.0 <= res.info["wall_s"] < 60.0
