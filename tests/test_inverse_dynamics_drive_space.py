"""The nominal model in drive coordinates equals the one in task coordinates along a motion (paper Eq. 12).

RigidModel gives tau two ways: from the platform state (virtual work, J_d^T tau = M_x P_ddot + h_x) and from the
drive state (tau = M_d theta1_ddot + h_d with the velocity term b of theta1_ddot = J_d P_ddot - b). For one
and the same motion they must agree to rounding; the drive angles, rates and accelerations come from the
inverse kinematics, and once from finite differences of the drive angles alone (no Jacobian involved).
"""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.kinematics import Kinematics
from flexrobot.trajectories import CircleTrajectory, smooth_circle

CFG = default_config().with_load(3)
TIMES_S = np.linspace(0.3, 3.5, 17)


@pytest.fixture(scope="module")
def model():
    return RigidModel(CFG)


def _motion(trajectory, times):
    st = [trajectory.state(t) for t in times]
    p, p_dot, p_ddot = (np.array([s[j] for s in st]) for j in range(3))
    theta, theta_dot, theta_ddot = Kinematics(CFG).joint_states(p, p_dot, p_ddot)
    return (p, p_dot, p_ddot), (theta[:, :, 0], theta_dot[:, :, 0], theta_ddot[:, :, 0])


@pytest.mark.parametrize("trajectory", [smooth_circle(), CircleTrajectory(radius_m=0.08, omega_rad_s=5.0)],
                         ids=["paper-circle", "fast-circle"])
def test_drive_space_torques_equal_task_space_torques(model, trajectory):
    task, drive = _motion(trajectory, TIMES_S)
    tau_task = np.array([model.torques_task(*x) for x in zip(*task)])
    tau_drive = np.array([model.torques(*x) for x in zip(*drive)])
    scale = np.abs(tau_task).max()
    np.testing.assert_allclose(tau_drive, tau_task, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(model.torques_batch(*drive), tau_task, rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(model.torques_task_batch(*task), tau_task, rtol=0, atol=1e-9 * scale)
    # the velocity-dependent part is large here (else its sign could not be seen): tau at zero rates differs
    tau_static = np.array([model.torques(th, np.zeros(3), thdd) for th, _, thdd in zip(*drive)])
    assert np.abs(tau_static - tau_task).max() > 1e-3 * scale


def test_drive_velocity_term_against_finite_differences_of_the_drive_angles(model):
    """theta1(t) of the inverse kinematics differentiated numerically (h = 1e-4 s: error ~1e-8 rad/s^2)."""
    trajectory, h = CircleTrajectory(radius_m=0.08, omega_rad_s=5.0), 1e-4
    kin = Kinematics(CFG)
    worst = 0.0
    for t in TIMES_S[::4]:
        th = [kin.inverse(trajectory.position(t + k * h))[:, 0] for k in (-1, 0, 1)]
        th_dot, th_ddot = (th[2] - th[0]) / (2 * h), (th[2] - 2 * th[1] + th[0]) / h**2
        tau_task = model.torques_task(*trajectory.state(t))
        worst = max(worst, np.abs(model.torques(th[1], th_dot, th_ddot) - tau_task).max() / np.abs(tau_task).max())
    assert worst < 1e-6, worst


def test_drive_space_inertia_is_the_task_inertia_mapped_by_the_drive_jacobian(model):
    """M_d = J_d^-T M_x J_d^-1: the kinetic energy of a platform velocity is the same in both coordinates."""
    kin = Kinematics(CFG)
    for p in ([0.05, 0.03, -0.7], [-0.1, 0.08, -0.62]):
        m_x, _, _ = model.task_dynamics(p, np.zeros(3))
        theta1 = kin.inverse(p)[:, 0]
        m_d = model.mass_matrix(theta1)
        jac = kin.drive_jacobian(p)
        for p_dot in np.eye(3):
            th_dot = jac @ p_dot
            assert th_dot @ m_d @ th_dot == pytest.approx(p_dot @ m_x @ p_dot, rel=1e-10)
        np.testing.assert_allclose(model.mass_matrix_batch(theta1[None])[0], m_d, rtol=1e-10, atol=0)
