"""PID tuning helpers on stub costs (no closed loop): the candidate grid, the selection, the tuning circle,
the per-degree reading of the paper's gains, the validations. Fast enough for ``make mutation``."""

import numpy as np
import pytest

from flexrobot.control.pid import (
    DEFAULT_PID_KD_NM_S_RAD,
    DEFAULT_PID_KI_RATIOS_1_S,
    DEFAULT_PID_KP_NM_RAD,
    PAPER_PID,
    default_pid_candidates,
    paper_pid_gains,
    pid_gains_from_bandwidth,
    select_tuning,
    tune_pid,
    tuning_trajectory,
)
from flexrobot.errors import FlexrobotError


def test_paper_gains_read_per_degree_scale_all_three_gains():
    deg = paper_pid_gains("deg")
    per_rad = 180.0 / np.pi
    for key, paper in (("kp_Nm_rad", "kp"), ("ki_Nm_rad_s", "ki"), ("kd_Nm_s_rad", "kd")):
        np.testing.assert_allclose(deg[key], per_rad * np.array(PAPER_PID[paper]), rtol=1e-15)


def test_default_candidates_are_the_kp_by_ki_ratio_grid_at_the_damping_budget():
    grid = {(kp, r * kp) for kp in DEFAULT_PID_KP_NM_RAD for r in DEFAULT_PID_KI_RATIOS_1_S}
    cands = default_pid_candidates()
    assert len(cands) == len(grid)
    for c in cands:
        for key in ("kp_Nm_rad", "ki_Nm_rad_s", "kd_Nm_s_rad"):
            assert c[key].shape == (3,) and np.all(c[key] == c[key][0])  # the same gain on every drive
        assert c["kd_Nm_s_rad"][0] == DEFAULT_PID_KD_NM_S_RAD
    assert {(c["kp_Nm_rad"][0], c["ki_Nm_rad_s"][0]) for c in cands} == grid
    # K_I / K_P is the ratio (1/s): an integral time of a fraction of a second, not K_I = r / K_P
    assert all(c["ki_Nm_rad_s"][0] / c["kp_Nm_rad"][0] in DEFAULT_PID_KI_RATIOS_1_S for c in cands)


@pytest.mark.parametrize("jump_start", [False, True])
def test_tuning_circle_centre_radius_and_height(jump_start):
    tr = tuning_trajectory(jump_start=jump_start)
    period = 2.0 * np.pi / 3.0  # omega = 3 rad/s
    t0 = 1.0  # after the ramp of the smooth start
    p = np.array([tr.position(t0 + period * k / 64) for k in range(64)])
    np.testing.assert_allclose(p.mean(axis=0), [0.02, -0.01, -0.66], atol=1e-12)  # centre (m)
    np.testing.assert_allclose(np.linalg.norm(p[:, :2] - [0.02, -0.01], axis=1), 0.06, atol=1e-12)  # radius (m)


def test_tuning_circle_jump_start_is_at_full_speed_the_smooth_one_at_rest():
    h = 1e-6
    for jump, speed in ((True, 0.18), (False, 0.0)):
        tr = tuning_trajectory(jump_start=jump)
        v = (tr.position(h) - tr.position(0.0)) / h  # m/s
        assert np.linalg.norm(v) == pytest.approx(speed, abs=1e-4)


def test_tune_pid_without_simulation_takes_the_last_candidate(kinematics, nominal):
    cands = default_pid_candidates()[:3]
    tuning = tune_pid(nominal, kinematics, candidates=cands, feedforward=False)
    np.testing.assert_array_equal(tuning.kp_Nm_rad, cands[-1]["kp_Nm_rad"])
    np.testing.assert_array_equal(tuning.ki_Nm_rad_s, cands[-1]["ki_Nm_rad_s"])
    assert tuning.bandwidth_hz is None and tuning.inertia_kg_m2 is None and len(tuning.candidates) == 3


def test_tune_pid_on_bandwidths_without_simulation_takes_the_highest(kinematics, nominal):
    tuning = tune_pid(nominal, kinematics, bandwidths_hz=[4.0, 1.0, 2.0], t_end_s=0.2, feedforward=False)
    assert tuning.bandwidth_hz == 4.0 and tuning.candidates_hz == [1.0, 2.0, 4.0]
    expected = pid_gains_from_bandwidth(tuning.inertia_kg_m2, 4.0)
    np.testing.assert_allclose(tuning.kp_Nm_rad, expected["kp_Nm_rad"], rtol=1e-14)
    assert tuning.inertia_kg_m2.shape == (3,) and np.all(tuning.inertia_kg_m2 > 0)


def test_tune_pid_on_stub_costs_failed_runs_cost_inf(kinematics, nominal):
    cands = default_pid_candidates()[:4]

    def cost(controller):  # the second candidate's run fails, the third is the cheapest
        kp, ki = controller.kp[0], controller.ki[0]
        if (kp, ki) == (3000.0, 18000.0):
            raise FlexrobotError("diverged")
        return {(3000.0, 6000.0): 2.0, (6000.0, 12000.0): 1.0, (6000.0, 36000.0): 1.5}[(kp, ki)]

    tuning = tune_pid(nominal, kinematics, simulate=cost, candidates=cands, feedforward=False)
    assert tuning.costs == [2.0, float("inf"), 1.0, 1.5]
    np.testing.assert_array_equal(tuning.kp_Nm_rad, cands[2]["kp_Nm_rad"])
    assert tuning.feedforward is False and tuning.trajectory_name == "tuning-circle-jump"


def test_select_tuning_records_the_inertia_and_the_feedforward_default():
    cands = default_pid_candidates()[:2]
    m = [0.6, 0.7, 0.8]
    tuning = select_tuning(cands, [1.0, 2.0], bandwidths_hz=[1.0, 2.0], inertia_kg_m2=m)
    np.testing.assert_array_equal(tuning.inertia_kg_m2, m)
    assert tuning.bandwidth_hz == 1.0
    assert tuning.feedforward is True  # as tune_pid's default: the pid-tuned controller uses tau_0
    assert select_tuning(cands, [1.0, 2.0]).inertia_kg_m2 is None


def test_select_tuning_needs_one_cost_per_candidate():
    cands = default_pid_candidates()[:2]
    for costs in ([1.0], [1.0, 2.0, 3.0]):
        with pytest.raises(FlexrobotError, match="one cost"):
            select_tuning(cands, costs)
    with pytest.raises(FlexrobotError, match="one cost"):
        select_tuning([], [])


@pytest.mark.parametrize("bandwidth_hz", [0.0, -1.0, float("nan"), float("inf")])
def test_bandwidth_must_be_positive_and_finite(bandwidth_hz):
    with pytest.raises(FlexrobotError, match="bandwidth"):
        pid_gains_from_bandwidth([0.7, 0.7, 0.7], bandwidth_hz)


@pytest.mark.parametrize("inertia", [[0.7, 0.0, 0.7], [0.7, 0.7, -0.1]])
def test_pole_placement_needs_a_positive_inertia_per_drive(inertia):
    # m = 0 would give zero gains (an open loop) without a word
    with pytest.raises(FlexrobotError, match="inertia_kg_m2"):
        pid_gains_from_bandwidth(inertia, 3.0)
