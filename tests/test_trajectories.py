"""Trajectories: the paper's circle (Eq. 35), the smooth start, waypoints; derivatives by finite differences."""

import numpy as np
import pytest

from flexrobot.errors import FlexrobotError
from flexrobot.trajectories import WaypointTrajectory, paper_circle, smooth_circle, trajectory_by_name


@pytest.mark.parametrize("traj", [paper_circle(), smooth_circle(),
                                  WaypointTrajectory([0, 1, 2], [[0.1, 0, -0.7], [0, 0.1, -0.72], [-0.05, 0, -0.7]])])
@pytest.mark.parametrize("t", [0.13, 0.42, 0.9, 1.7])
def test_velocity_and_acceleration_are_the_derivatives(traj, t):
    h = 1e-5
    p, v, a = traj.state(t)
    assert np.allclose(v, (traj.position(t + h) - traj.position(t - h)) / (2 * h), atol=1e-8)
    assert np.allclose(a, (traj.state(t + h)[1] - traj.state(t - h)[1]) / (2 * h), atol=1e-6)


def test_paper_circle_jumps_and_smooth_circle_starts_at_rest():
    p, v, _ = paper_circle().state(0.0)
    assert np.allclose(p, [0.1, 0.0, -0.7]) and np.allclose(v, [0.0, 0.2, 0.0])  # 0.1 m x 2 rad/s
    p, v, a = smooth_circle().state(0.0)
    assert np.allclose(p, [0.1, 0.0, -0.7]) and np.allclose(v, 0.0) and np.allclose(a, 0.0)
    # after the ramp it is the paper's circle, delayed in phase by omega T_r / 2
    assert np.allclose(smooth_circle().state(2.0)[1], paper_circle().state(2.0 - 0.25)[1])


def test_waypoints_pass_through_their_points_at_rest_at_the_ends():
    pts = np.array([[0.1, 0, -0.7], [0, 0.1, -0.72], [-0.05, 0, -0.7]])
    tr = WaypointTrajectory([0, 1, 2], pts)
    for t, p in zip([0, 1, 2], pts):
        assert np.allclose(tr.position(t), p)
    assert np.allclose(tr.state(0.0)[1], 0.0) and np.allclose(tr.state(2.0)[1], 0.0)
    assert np.allclose(tr.state(5.0)[0], pts[-1]) and np.allclose(tr.state(5.0)[1], 0.0)


def test_bad_trajectories_are_refused():
    with pytest.raises(FlexrobotError, match="strictly increasing"):
        WaypointTrajectory([0, 0, 1], np.zeros((3, 3)))
    with pytest.raises(FlexrobotError, match=r"\(n, 3\)"):
        WaypointTrajectory([0, 1], np.zeros((2, 2)))
    with pytest.raises(FlexrobotError, match="unknown trajectory"):
        trajectory_by_name("figure-eight")
