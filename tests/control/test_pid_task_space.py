"""Task-space PID: each of the three terms is the platform force -K_x (G e, G int e, G e_dot) mapped by G^T
(G = dP/dtheta_1), so by virtual work tau . e_theta = F . e_P for each term alone."""

import numpy as np
import pytest

from flexrobot.control.pid import PIDController
from flexrobot.sensors import Measurement


@pytest.mark.parametrize("term", ["kp_Nm_rad", "ki_Nm_rad_s", "kd_Nm_s_rad"])
def test_each_task_space_term_is_a_restoring_platform_force(reference, term):
    gains = {"kp_Nm_rad": 0.0, "ki_Nm_rad_s": 0.0, "kd_Nm_s_rad": 0.0, term: np.array([100.0, 150.0, 120.0])}
    pid = PIDController(reference, gain_space="task", **gains)
    e_p = np.array([1e-3, -2e-3, 0.5e-3])  # m (and m/s): a constant platform error
    t0, dt, n = 0.3, 1e-3, 5
    integral = np.zeros(3)
    for k in range(n + 1):  # rectangle rule over the time since the previous call (0 at the first)
        e_theta = reference.drive_jacobian(t0 + k * dt) @ e_p
        integral += e_theta * (dt if k else 0.0)
        tau = pid.torque(t0 + k * dt, Measurement(t0 + k * dt, np.zeros(3), np.zeros(3), error_rad=e_theta,
                                                  error_dot_rad_s=e_theta))
    g = np.linalg.inv(reference.drive_jacobian(t0 + n * dt))
    error_p = g @ integral if term == "ki_Nm_rad_s" else e_p  # m s for the integral term, else m (m/s)
    force = -gains[term] * error_p
    np.testing.assert_allclose(tau, g.T @ force, rtol=1e-9)
    assert np.dot(force, error_p) < 0.0  # a restoring force
