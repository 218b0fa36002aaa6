"""PID: the paper's gains, pole placement, and the tuning procedure (selection on a tuning trajectory)."""

import numpy as np
import pytest

from flexrobot.control import make_controller
from flexrobot.control.pid import (
    PAPER_PID,
    nominal_drive_inertia,
    paper_pid_gains,
    pid_gains_from_bandwidth,
    tune_pid,
    tuning_trajectory,
)
from flexrobot.errors import FlexrobotError
from flexrobot.trajectories import HoldTrajectory


def test_paper_gains_per_radian_and_per_degree():
    rad, deg = paper_pid_gains("rad"), paper_pid_gains("deg")
    np.testing.assert_array_equal(rad["kp_Nm_rad"], PAPER_PID["kp"])
    np.testing.assert_allclose(deg["kd_Nm_s_rad"], np.array(PAPER_PID["kd"]) * 180.0 / np.pi)
    with pytest.raises(FlexrobotError):
        paper_pid_gains("grad")


def test_bandwidth_rule_places_a_triple_pole():
    m = np.array([0.4, 0.5, 2.0])
    g = pid_gains_from_bandwidth(m, 3.0)
    w = 2 * np.pi * 3.0
    for i in range(3):
        roots = np.roots([m[i], g["kd_Nm_s_rad"][i], g["kp_Nm_rad"][i], g["ki_Nm_rad_s"][i]])
        np.testing.assert_allclose(roots.real, -w, rtol=1e-4)
        assert np.abs(roots.imag).max() < 1e-2 * w


@pytest.mark.slow
def test_integral_action_removes_the_gravity_offset(kinematics, nominal, standin):
    from flexrobot.control import Reference

    ref = Reference(kinematics, HoldTrajectory())
    gains = pid_gains_from_bandwidth(np.diag(nominal.M), 4.0)
    out = standin.run(make_controller("pid", reference=ref, **gains), standin.Plant(nominal), 1.5,
                      ref.joint(0.0)[0])
    e = out["theta"] - ref.joint(0.0)[0]
    # observed: it sags by 0.0133 rad first; at 1.5 s the integral has removed the offset to 1.8e-11 rad
    assert 0.0067 < np.abs(e).max() < 0.027
    assert np.abs(e[-1]).max() < 4e-11


def test_tune_pid_selects_the_best_bandwidth_on_the_tuning_trajectory(kinematics, nominal):
    seen = []

    def simulate(controller):  # a stand-in cost with a minimum at 2 Hz; fails above 3 Hz
        seen.append(controller.reference.trajectory.name)
        kp = controller.kp[0]
        if kp > 3.0 * inertia[0] * (2 * np.pi * 3.5) ** 2:
            raise FlexrobotError("diverged")
        return abs(np.log(kp / (3.0 * inertia[0] * (2 * np.pi * 2.0) ** 2)))

    inertia = nominal_drive_inertia(nominal, _ref(kinematics), 2.0)
    tuning = tune_pid(nominal, kinematics, simulate, bandwidths_hz=(4.0, 1.0, 2.0, 3.0))
    assert tuning.bandwidth_hz == 2.0
    assert tuning.candidates_hz == [1.0, 2.0, 3.0, 4.0]
    assert tuning.costs[-1] == float("inf")
    assert set(seen) == {tuning_trajectory(jump_start=True).name} and tuning.trajectory_name == "tuning-circle-jump"
    np.testing.assert_allclose(tuning.kp_Nm_rad, pid_gains_from_bandwidth(inertia, 2.0)["kp_Nm_rad"])
    again = tune_pid(nominal, kinematics, simulate, bandwidths_hz=(4.0, 1.0, 2.0, 3.0))
    np.testing.assert_array_equal(again.kd_Nm_s_rad, tuning.kd_Nm_s_rad)


def _ref(kinematics):
    from flexrobot.control import Reference

    return Reference(kinematics, tuning_trajectory(jump_start=True))


def test_pid_tuned_from_a_tuning(kinematics, reference, nominal):
    tuning = tune_pid(nominal, kinematics, lambda c: 1.0 / c.kp[0], bandwidths_hz=(1.0, 2.0))
    ctrl = make_controller("pid-tuned", reference=reference, model=nominal, tuning=tuning)
    np.testing.assert_array_equal(ctrl.kp, tuning.kp_Nm_rad)
    assert ctrl.tau0 is not None and ctrl.name == "pid-tuned"


def test_tune_pid_fails_clearly_when_every_candidate_fails(kinematics, nominal):
    def simulate(controller):
        raise FlexrobotError("diverged")

    with pytest.raises(FlexrobotError, match="every candidate"):
        tune_pid(nominal, kinematics, simulate, bandwidths_hz=(1.0,))


def test_task_space_gains_act_as_a_platform_force_through_the_drive_jacobian():
    """gain_space="task": tau = G^T F with F = -K_x e_P, e_P = G e_theta (virtual work tau . dtheta = F . dP)."""
    from flexrobot.config import default_config
    from flexrobot.control import Reference
    from flexrobot.kinematics import Kinematics
    from flexrobot.sensors import Measurement
    from flexrobot.trajectories import paper_circle

    ref = Reference(Kinematics(default_config()), paper_circle())
    kx = np.array([100.0, 150.0, 100.0])
    pid = make_controller("pid", ref, kp_Nm_rad=kx, ki_Nm_rad_s=0.0, kd_Nm_s_rad=0.0, gain_space="task")
    e_p = np.array([1e-3, -2e-3, 0.5e-3])  # a platform error (m)
    e_theta = ref.drive_jacobian(0.3) @ e_p
    m = Measurement(0.3, np.zeros(3), np.zeros(3), error_rad=e_theta, error_dot_rad_s=np.zeros(3))
    tau = pid.torque(0.3, m)
    force = -kx * e_p
    assert np.dot(tau, e_theta) == pytest.approx(np.dot(force, e_p), rel=1e-9)
    np.testing.assert_allclose(np.linalg.inv(ref.drive_jacobian(0.3)).T @ force, tau, rtol=1e-9)
    drive = make_controller("pid", ref, kp_Nm_rad=kx, ki_Nm_rad_s=0.0, kd_Nm_s_rad=0.0).torque(0.3, m)
    assert not np.allclose(drive, tau)
    with pytest.raises(FlexrobotError, match="gain_space"):
        make_controller("pid", ref, gain_space="joint")
