"""Trajectories: the paper's circle (Eq. 35), the smooth start, waypoints (CSV) and segments (TOML), the one
resolver, and the whole-trajectory workspace check. Derivatives are checked against finite differences of
the position, continuity numerically from both sides of every knot and join."""

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control.base import Reference
from flexrobot.dynamics import DriveTable, PrescribedDriveRun, RunOptions
from flexrobot.errors import FlexrobotError, TrajectoryError, WorkspaceError
from flexrobot.kinematics import Kinematics
from flexrobot.trajectories import (
    TRAJECTORIES,
    CircleTrajectory,
    RestToRest,
    SegmentSequence,
    Trajectory,
    WaypointTrajectory,
    load_segments,
    load_waypoints,
    paper_circle,
    smooth_circle,
    smooth_step,
    trajectory_from,
)

EXAMPLES = Path(__file__).resolve().parents[1] / "examples" / "trajectories"
CFG = default_config()
KIN = Kinematics(CFG)
PTS = np.array([[0.1, 0, -0.7], [0, 0.1, -0.72], [-0.05, 0, -0.7]])


def derivatives_match(traj, t, h=1e-5, atol_v=1e-8, atol_a=1e-6):
    p, v, a = traj.state(t)
    fd_v = (traj.position(t + h) - traj.position(t - h)) / (2 * h)
    fd_a = (traj.state(t + h)[1] - traj.state(t - h)[1]) / (2 * h)
    return np.allclose(v, fd_v, atol=atol_v) and np.allclose(a, fd_a, atol=atol_a)


def jumps(traj, t, eps=1e-9):
    """Largest change of position, velocity, acceleration across t (from t - eps to t + eps)."""
    before, after = traj.state(t - eps), traj.state(t + eps)
    return [float(np.max(np.abs(x - y))) for x, y in zip(before, after)]


def assert_c2_at(traj, t):
    # across 2 ns a C2 curve changes its acceleration by ~ 2e-9 x jerk; a corner changes it by O(0.1) m/s^2
    dp, dv, da = jumps(traj, t)
    assert dp < 1e-9 and dv < 1e-8 and da < 1e-5, (t, dp, dv, da)


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


# -- circles (kept bit for bit) ------------------------------------------------------------------------
@pytest.mark.parametrize("traj", [paper_circle(), smooth_circle(), WaypointTrajectory([0, 1, 2], PTS)])
@pytest.mark.parametrize("t", [0.13, 0.42, 0.9, 1.7])
def test_velocity_and_acceleration_are_the_derivatives(traj, t):
    assert derivatives_match(traj, t)


def test_paper_circle_jumps_and_smooth_circle_starts_at_rest():
    p, v, _ = paper_circle().state(0.0)
    assert np.allclose(p, [0.1, 0.0, -0.7]) and np.allclose(v, [0.0, 0.2, 0.0])  # 0.1 m x 2 rad/s
    p, v, a = smooth_circle().state(0.0)
    assert np.allclose(p, [0.1, 0.0, -0.7]) and np.allclose(v, 0.0) and np.allclose(a, 0.0)
    # after the ramp it is the paper's circle, delayed in phase by omega T_r / 2
    assert np.allclose(smooth_circle().state(2.0)[1], paper_circle().state(2.0 - 0.25)[1])


def test_paper_circle_is_eq_35_exactly():
    for t in [0.0, 0.37, 1.9, 3.5]:
        p = paper_circle().position(t)
        np.testing.assert_array_equal(p, [0.1 * np.cos(2.0 * t), 0.1 * np.sin(2.0 * t), -0.7])
    assert paper_circle().duration_s is None and smooth_circle().duration_s is None


def test_circle_with_a_stop_ramp_ends_at_rest_after_whole_turns():
    circle = CircleTrajectory(ramp_s=0.5, stop_ramp_s=0.4, duration_s=np.pi + 0.45)  # one turn at 2 rad/s
    # before the stop ramp it is the smooth-start circle, bit for bit
    for t in [0.2, 1.0, 2.5]:
        np.testing.assert_array_equal(np.concatenate(circle.state(t)), np.concatenate(smooth_circle().state(t)))
    p, v, a = circle.state(circle.duration_s)
    assert np.allclose(p, [0.1, 0.0, -0.7], atol=1e-12) and np.allclose(v, 0, atol=1e-15) and np.allclose(a, 0)
    for t in [circle.duration_s - 0.4, circle.duration_s]:
        assert_c2_at(circle, t)
    for t in [circle.duration_s - 0.3, circle.duration_s - 0.05]:
        assert derivatives_match(circle, t)
    with pytest.raises(TrajectoryError, match="shorter than its ramps"):
        CircleTrajectory(ramp_s=0.5, stop_ramp_s=0.5, duration_s=0.9)


@pytest.mark.parametrize("circle", [
    paper_circle(), smooth_circle(),
    CircleTrajectory(ramp_s=0.5, stop_ramp_s=0.4, duration_s=np.pi + 0.45, start_angle_rad=0.3),
    CircleTrajectory(radius_m=0.05, omega_rad_s=-3.0, center_xy_m=(0.02, -0.01), duration_s=2.0),  # abrupt stop
], ids=["paper", "smooth", "stop-ramp", "abrupt-stop"])
def test_circle_states_at_once_are_its_states_one_by_one(circle):
    """The vectorised states against the scalar state on a grid through every regime (start ramp, full rate,
    stop ramp, the end itself, at rest after it), to rounding."""
    times = np.concatenate([np.linspace(0.0, 4.0, 801), [0.5, 2.0, np.pi + 0.05, np.pi + 0.45]])
    at_once = circle.states(times)
    one_by_one = [np.array([circle.state(t)[j] for t in times]) for j in range(3)]
    for a, b in zip(at_once, one_by_one):
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-14)


# -- the Trajectory protocol: a user's subclass goes everywhere --------------------------------------
class UserCircle(Trajectory):
    """A user's trajectory in a few lines: the smooth-start circle written out by hand."""

    name = "user-circle"

    def state(self, t):
        return smooth_circle().state(t)


def test_a_user_subclass_works_wherever_a_named_trajectory_does():
    user, named = UserCircle(), smooth_circle()
    assert trajectory_from(user) is user
    times, states, theta = KIN.check_trajectory(user, 0.5, 0.01)
    assert len(times) == 51
    np.testing.assert_allclose(theta, KIN.check_trajectory(named, 0.5, 0.01)[2])
    np.testing.assert_allclose(DriveTable(KIN, user, 1e-3, 0.1).table, DriveTable(KIN, named, 1e-3, 0.1).table)
    for t in [0.0, 0.3]:
        np.testing.assert_allclose(Reference(KIN, user).joint(t), Reference(KIN, named).joint(t))
    opts = RunOptions(step_s=2e-3)
    res_user = PrescribedDriveRun(CFG, user, 0.02, rigid=True, options=opts).run()
    res_named = PrescribedDriveRun(CFG, named, 0.02, rigid=True, options=opts).run()
    np.testing.assert_allclose(res_user.tau_Nm, res_named.tau_Nm)


# -- waypoints (CSV) -------------------------------------------------------------------------------------
T_PP = [0.0, 0.4, 0.6, 1.2, 1.8, 2.0, 3.0]
P_PP = np.array([[0.08, 0, -0.68], [0.08, 0, -0.72], [0.08, 0, -0.72], [0.02, 0.03, -0.68],
                 [-0.06, 0.05, -0.72], [-0.06, 0.05, -0.72], [0.08, 0, -0.68]])


@pytest.fixture(params=["positions", "velocities"])
def waypoints(request):
    if request.param == "positions":
        return WaypointTrajectory(T_PP, P_PP)
    vel = np.zeros_like(P_PP)
    vel[3] = [-0.1, 0.05, 0.02]  # passes the middle waypoint moving; the others are stops
    return WaypointTrajectory(T_PP, P_PP, vel)


def test_waypoints_pass_through_every_waypoint_at_its_time(waypoints):
    for t, p in zip(T_PP, P_PP):
        np.testing.assert_allclose(waypoints.position(t), p, atol=1e-15)


def test_waypoints_are_c2_at_every_knot_and_at_the_ends(waypoints):
    for t in T_PP:
        assert_c2_at(waypoints, t)


def test_waypoints_are_at_rest_at_the_ends_and_held_after(waypoints):
    for t in [T_PP[0], T_PP[-1], -1.0, 5.0]:
        _, v, a = waypoints.state(t)
        assert np.allclose(v, 0.0, atol=1e-12) and np.allclose(a, 0.0, atol=1e-10)
    np.testing.assert_allclose(waypoints.position(5.0), P_PP[-1], atol=1e-15)
    assert waypoints.duration_s == 3.0


def test_waypoint_derivatives_are_those_of_the_position(waypoints):
    for t in np.linspace(0.05, 2.95, 17):
        assert derivatives_match(waypoints, t)


def test_a_repeated_waypoint_is_a_stop(waypoints):
    for t in np.linspace(0.4, 0.6, 7):
        p, v, a = waypoints.state(t)
        np.testing.assert_allclose(p, P_PP[1], atol=1e-15)
        assert np.allclose(v, 0, atol=1e-14) and np.allclose(a, 0, atol=1e-12)


def test_the_jerk_is_continuous_where_the_path_passes_a_waypoint_moving(waypoints):
    # positions only: the quintic spline (C4); with velocities: the accelerations chosen for C3
    jerk = lambda t: (waypoints.state(t + 1e-6)[2] - waypoints.state(t - 1e-6)[2]) / 2e-6  # noqa: E731
    assert np.linalg.norm(jerk(T_PP[3] - 1e-4) - jerk(T_PP[3] + 1e-4)) < 0.05
    assert np.linalg.norm(jerk(T_PP[2] - 1e-4) - jerk(T_PP[2] + 1e-4)) > 1.0  # at a stop it need not be


def test_given_velocities_are_met():
    vel = np.zeros_like(P_PP)
    vel[3] = [-0.1, 0.05, 0.02]
    np.testing.assert_allclose(WaypointTrajectory(T_PP, P_PP, vel).state(T_PP[3])[1], vel[3], atol=1e-14)


def test_two_waypoints_are_the_quintic_rest_to_rest_move():
    a, b = np.array([0.1, 0, -0.7]), np.array([0.0, 0.05, -0.66])
    traj, line = WaypointTrajectory([0.0, 1.5], [a, b]), RestToRest(tuple(a), tuple(b), 1.5)
    for t in [0.1, 0.7, 1.2]:
        s, ds, dds = smooth_step(t / 1.5)
        expected = (a + s * (b - a), ds * (b - a) / 1.5, dds * (b - a) / 1.5**2)
        for got_traj, got_line, exp in zip(traj.state(t), line.state(t), expected):
            np.testing.assert_allclose(got_traj, exp, atol=1e-14)
            np.testing.assert_allclose(got_line, exp, atol=1e-14)


def test_csv_file_with_and_without_velocities(tmp_path):
    path = write(tmp_path, "w.csv", "# a comment\nt_s, x_m, y_m, z_m\n0, 0.1, 0, -0.7\n\n1, 0, 0.1, -0.72  # mid\n"
                                    "2, -0.05, 0, -0.7\n")
    traj = load_waypoints(path)
    assert traj.name == "w.csv" and traj.duration_s == 2.0
    np.testing.assert_allclose(traj.position(1.0), [0, 0.1, -0.72])
    path = write(tmp_path, "v.csv", "t_s,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s\n0,0.1,0,-0.7,0,0,0\n"
                                    "1,0,0.1,-0.72,-0.1,0,0\n2,-0.05,0,-0.7,0,0,0\n")
    np.testing.assert_allclose(load_waypoints(path).state(1.0)[1], [-0.1, 0, 0], atol=1e-14)


@pytest.mark.parametrize("text, message", [
    ("t_s,x_m,y_m\n0,0,0\n1,0,0\n", r"line 1: missing column 'z_m'"),
    ("t_s,x_m,y_m,z_m,w_m\n0,0,0,0,0\n1,0,0,0,0\n", r"line 1: unknown column 'w_m'"),
    ("t_s,x_m,y_m,z_m,vx_m_s\n0,0,0,0,0\n1,0,0,0,0\n", r"line 1: missing column 'vy_m_s'"),
    ("t_s,x_m,y_m,z_m\n0,0.1,0,-0.7\n1,abc,0,-0.7\n", r"line 3, column x_m: 'abc' is not a number"),
    ("t_s,x_m,y_m,z_m\n0,0.1,0,-0.7\n1,0.1,,-0.7\n", r"line 3, column y_m: '' is not a number"),
    ("t_s,x_m,y_m,z_m\n0,0.1,0,-0.7\n1,0.1,nan,-0.7\n", r"line 3, column y_m: nan is not finite"),
    ("t_s,x_m,y_m,z_m\n0,0.1,0,-0.7\n1,0.1,0,inf\n", r"line 3, column z_m: inf is not finite"),
    ("t_s,x_m,y_m,z_m\n0,0.1,0,-0.7\n1,0.1,0,-0.7\n1,0,0,-0.7\n", r"line 4: t_s = 1 does not come after 1"),
    ("t_s,x_m,y_m,z_m\n0,0.1,0,-0.7\n2,0.1,0,-0.7\n1,0,0,-0.7\n", r"line 4: t_s = 1 does not come after 2"),
    ("t_s,x_m,y_m,z_m\n0,0.1,0,-0.7\n", r"1 waypoint\(s\); need at least 2"),
    ("t_s,x_m,y_m,z_m\n0,0.1,0,-0.7\n1,0.1,0\n", r"line 3: 3 values for 4 columns"),
    ("# nothing\n", r"empty file"),
])
def test_bad_csv_files_name_the_file_and_the_line(tmp_path, text, message):
    path = write(tmp_path, "bad.csv", text)
    with pytest.raises(TrajectoryError, match=message) as err:
        trajectory_from(str(path))
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_bad_waypoint_arrays_are_refused():
    with pytest.raises(FlexrobotError, match="strictly increasing"):
        WaypointTrajectory([0, 0, 1], np.zeros((3, 3)))
    with pytest.raises(FlexrobotError, match=r"\(n, 3\)"):
        WaypointTrajectory([0, 1], np.zeros((2, 2)))


# -- segments (TOML) -------------------------------------------------------------------------------------
SEGMENTS = """
start_m = [0.1, 0.0, -0.7]
[[segment]]
type = "circle"
center_xy_m = [0.0, 0.0]
height_m = -0.7
radius_m = 0.1
omega_rad_s = 2.0
ramp_s = 0.5
stop_ramp_s = 0.5
revolutions = 1.0
[[segment]]
type = "line"
to_m = [0.0, 0.05, -0.66]
duration_s = 1.0
[[segment]]
type = "point-to-point"
points_m = [[0.05, 0.05, -0.7], [0.1, 0.0, -0.7]]
durations_s = [0.8, 0.6]
[[segment]]
type = "hold"
duration_s = 0.5
"""
JOINS = np.cumsum([0.0, np.pi + 0.5, 1.0, 0.8, 0.6, 0.5])


def test_segments_play_one_after_another(tmp_path):
    traj = load_segments(write(tmp_path, "s.toml", SEGMENTS))
    assert isinstance(traj, SegmentSequence) and traj.name == "s.toml"
    assert traj.duration_s == pytest.approx(JOINS[-1])
    # the circle segment is the smooth-start circle until its stop ramp
    np.testing.assert_allclose(traj.state(1.3)[0], smooth_circle().state(1.3)[0], atol=1e-15)
    # each point reached at rest at its time; the hold keeps the last point
    for t, p in [(JOINS[1], [0.1, 0, -0.7]), (JOINS[2], [0, 0.05, -0.66]), (JOINS[3], [0.05, 0.05, -0.7]),
                 (JOINS[4], [0.1, 0, -0.7]), (JOINS[5] - 0.2, [0.1, 0, -0.7]), (JOINS[5] + 3, [0.1, 0, -0.7])]:
        q, v, a = traj.state(t)
        np.testing.assert_allclose(q, p, atol=1e-12)
        assert np.allclose(v, 0, atol=1e-12) and np.allclose(a, 0, atol=1e-10)
    for t in JOINS:
        assert_c2_at(traj, t)
    for t in np.linspace(0.05, JOINS[-1] - 0.05, 23):
        assert derivatives_match(traj, t)
    # the vectorised states are the states
    times = np.linspace(-0.5, JOINS[-1] + 1, 101)
    batch = traj.states(times)
    for k, t in enumerate(times):
        for arr, one in zip(batch, traj.state(t)):
            np.testing.assert_allclose(arr[k], one, atol=1e-15)


@pytest.mark.parametrize("edit, message", [
    (('type = "line"', 'type = "spiral"'), r"segment 2: unknown segment type 'spiral' \(known: circle, line, "),
    (('type = "line"\n', ''), r"segment 2: missing key 'type'"),
    (('duration_s = 1.0', 'duration_s = 1.0\nspeed = 2'), r"segment 2 \(line\): unknown key 'speed' \(known: "),
    (('to_m = [0.0, 0.05, -0.66]\n', ''), r"segment 2 \(line\): missing key 'to_m'"),
    (('duration_s = 1.0', 'duration_s = "1 s"'), r"segment 2 \(line\): key 'duration_s': expected a number"),
    (('duration_s = 1.0', 'duration_s = true'), r"key 'duration_s': expected a number"),
    (('duration_s = 1.0', 'duration_s = -1.0'), r"key 'duration_s': expected a number > 0"),
    (('to_m = [0.0, 0.05, -0.66]', 'to_m = [0.0, 0.05]'), r"key 'to_m': expected a list of 3 numbers"),
    (('duration_s = 1.0', 'duration_s = 1.0\nlaw = "cubic"'), r"key 'law': expected one of quintic"),
    (('durations_s = [0.8, 0.6]', 'durations_s = [0.8]'), r"segment 3 \(point-to-point\).*1 durations for 2 points"),
    (('revolutions = 1.0', 'revolutions = 1.0\nduration_s = 3.0'), r"segment 1 \(circle\): give exactly one"),
    (('height_m = -0.7', 'height_m = -0.6'), r"segment 1 \(circle\) starts at \(0.1, 0, -0.6\) m but start_m ends"),
    (('start_m = [0.1, 0.0, -0.7]', 'start_m = [0.1, 0.0]'), r"key 'start_m': expected a list of 3"),
    (('start_m = [0.1, 0.0, -0.7]', 'start = [0.1, 0.0, -0.7]'), r"unknown key 'start'"),
    (('stop_ramp_s = 0.5', 'stop_ramp_s = 0.0'), r"segment 2 \(line\) starts at velocity .* but segment 1 \(circle\)"),
    (('= 2.0', '= '), r"invalid TOML"),
])
def test_bad_segment_files_name_the_file_the_segment_and_the_key(tmp_path, edit, message):
    old, new = edit
    assert old in SEGMENTS
    path = write(tmp_path, "bad.toml", SEGMENTS.replace(old, new, 1))
    with pytest.raises(TrajectoryError, match=message) as err:
        trajectory_from(path)
    assert str(err.value).startswith(str(path)) and "\n" not in str(err.value)


def test_segment_jumps_and_an_end_in_motion_are_refused(tmp_path):
    jump = ('[[segment]]\ntype = "hold"\nduration_s = 0.5\n[[segment]]\ntype = "circle"\ncenter_xy_m = [0.0, 0.0]\n'
            'height_m = -0.7\nradius_m = 0.1\nomega_rad_s = 2.0\nramp_s = 0.5\nstop_ramp_s = 0.5\nduration_s = 2\n')
    path = write(tmp_path, "jump.toml", 'start_m = [0.0, 0.0, -0.7]\n' + jump)
    with pytest.raises(TrajectoryError, match=r"segment 2 \(circle\) starts at \(0.1, 0, -0.7\) m but segment 1 "
                                              r"\(hold\) ends at \(0, 0, -0.7\) m \(a jump of 0.1 m\)"):
        trajectory_from(path)
    moving = ('[[segment]]\ntype = "circle"\ncenter_xy_m = [0.0, 0.0]\nheight_m = -0.7\nradius_m = 0.1\n'
              'omega_rad_s = 2.0\nduration_s = 2\n')
    with pytest.raises(TrajectoryError, match=r"segment 1 \(circle\) ends moving at 0.2 m/s"):
        trajectory_from(write(tmp_path, "moving.toml", moving))
    with pytest.raises(TrajectoryError, match=r"segment 1 \(line\): needs a start point"):
        trajectory_from(write(tmp_path, "nostart.toml", '[[segment]]\ntype = "line"\nto_m = [0, 0, -0.7]\n'
                                                        'duration_s = 1\n'))
    with pytest.raises(TrajectoryError, match=r"no segments"):
        trajectory_from(write(tmp_path, "empty.toml", 'name = "x"\n'))


# -- the one resolver ----------------------------------------------------------------------------------
def test_trajectory_from_resolves_names_files_and_instances():
    for name, factory in TRAJECTORIES.items():
        assert trajectory_from(name) == factory() and trajectory_from(name).name == name
    assert isinstance(trajectory_from(EXAMPLES / "pick_and_place.csv"), WaypointTrajectory)
    assert isinstance(trajectory_from(str(EXAMPLES / "segments.toml")), SegmentSequence)
    with pytest.raises(TrajectoryError, match=r"unknown trajectory 'figure-eight': known names are paper-circle, "
                                              r"smooth-circle; a path to a .csv or .toml file"):
        trajectory_from("figure-eight")
    with pytest.raises(TrajectoryError, match=r"missing\.csv: cannot read"):
        trajectory_from("missing.csv")


@pytest.mark.parametrize("name", ["pick_and_place.csv", "segments.toml"])
def test_example_files_stay_inside_the_workspace(name):
    traj = trajectory_from(EXAMPLES / name)
    times, (p, v, a), theta = KIN.check_trajectory(traj, traj.duration_s + 0.2, 1e-3)
    assert times[-1] >= traj.duration_s + 0.2 and np.all(np.abs(p[:, 2] + 0.7) < 0.06)
    np.testing.assert_allclose(theta[-1], KIN.inverse(p[-1]))
    assert np.allclose(v[[0, -1]], 0, atol=1e-12)


# -- the whole-trajectory check --------------------------------------------------------------------------
def _first_bad_depth(z_ok, z_bad):
    """Depth (m) where the vertical through the base centre leaves the workspace, by bisection on the IK."""
    for _ in range(60):
        z = 0.5 * (z_ok + z_bad)
        try:
            KIN.inverse([0.0, 0.0, z])
            z_ok = z
        except WorkspaceError:
            z_bad = z
    return z_bad


def test_a_trajectory_leaving_the_workspace_stops_at_the_time_it_leaves():
    line = RestToRest((0.0, 0.0, -0.7), (0.0, 0.0, -1.3), 1.0, name="descent")
    z_exit = _first_bad_depth(-0.7, -1.3)
    # the time where S(t / T) reaches the exit depth, by bisection on the motion law
    lo, hi = 0.0, 1.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if -0.7 - 0.6 * smooth_step(mid)[0] > z_exit else (lo, mid)
    period = 0.01
    with pytest.raises(WorkspaceError, match=r"trajectory at t = ([0-9.]+) s: chain \d") as err:
        KIN.check_trajectory(line, 1.0, period)
    t_reported = float(str(err.value).split("t = ")[1].split(" s")[0])
    assert hi <= t_reported + 1e-4 and t_reported < hi + period + 1e-4
    with pytest.raises(WorkspaceError, match="trajectory at t ="):
        PrescribedDriveRun(CFG, line, 1.0)  # the drive table refuses it through the same check


def test_a_trajectory_through_a_folded_elbow_is_stopped_naming_the_chain():
    # (-0.274, -0.007, -0.372) m is within every chain's reach, but chain 3's elbow is folded to ~177 deg
    line = RestToRest((-0.1, 0.0, -0.55), (-0.274, -0.007, -0.372), 1.0)
    with pytest.raises(WorkspaceError, match=r"trajectory at t = 0\.\d+ s: chain 3 at P=\(.*\) is too close to a "
                                             r"singularity: elbow angle"):
        KIN.check_trajectory(line, 1.0, 0.01)
    KIN.check_trajectory(line, 0.3, 0.01)  # its first part is fine


def test_an_ill_conditioned_point_is_stopped_at_the_condition_number_limit():
    # near the top of the workspace the drive Jacobian's condition number is ~12.5 at (0.105, -0.265, -0.375)
    # (chain 3's leg nearly singular): reachable, and refused by a limit of 10
    limits = dataclasses.replace(CFG.limits, max_condition_number=10.0)
    strict = Kinematics(dataclasses.replace(CFG, limits=limits))
    line = RestToRest((0.0, 0.0, -0.6), (0.105, -0.2649, -0.3754), 1.0)
    KIN.check_trajectory(line, 1.0, 0.01)  # within the default limit (50) everywhere
    with pytest.raises(WorkspaceError, match=r"trajectory at t = 0\.\d+ s: P=\(.*\) is too close to a singularity: "
                                             r"condition number of d\(theta_1\)/dP is 1\d\.?\d* \(limit 10; chain 3"):
        strict.check_trajectory(line, 1.0, 0.01)


def test_the_check_samples_every_period_and_agrees_with_the_point_ik():
    times, (p, v, a), theta = KIN.check_trajectory(smooth_circle(), 0.35, 0.1)
    np.testing.assert_allclose(times, [0.0, 0.1, 0.2, 0.3, 0.4])
    for k, t in enumerate(times):
        np.testing.assert_allclose(theta[k], KIN.inverse(smooth_circle().position(t)), atol=1e-14)
    with pytest.raises(WorkspaceError, match="period > 0"):
        KIN.check_trajectory(smooth_circle(), 1.0, 0.0)


# -- the documented examples run as written ------------------------------------------------------------
DOCS = Path(__file__).resolve().parents[1] / "docs" / "trajectories.md"


def test_the_documented_segment_format_loads_and_stays_in_the_workspace(tmp_path):
    import flexrobot.trajectories.segments as segments_module

    in_docs = DOCS.read_text().split("```toml\n")[1].split("```")[0]
    in_docstring = "\n".join(line[4:] for line in segments_module.__doc__.split("::\n")[1].splitlines()
                             if line.startswith("    ") or not line.strip())
    for k, text in enumerate([in_docs, in_docstring]):
        traj = trajectory_from(write(tmp_path, f"doc{k}.toml", text))
        assert len(traj.segments) == 5  # circle, line, two point-to-point moves, hold
        KIN.check_trajectory(traj, traj.duration_s, 0.01)


def test_the_documented_python_trajectory_runs(tmp_path):
    source = DOCS.read_text().split("```python\nimport numpy as np\n")[1].split("```")[0]
    scope = {}
    exec("import numpy as np\n" + source, scope)
    fig8 = scope["Figure8"]()
    for t in [0.3, 1.1, 2.7]:
        assert derivatives_match(fig8, t)
    KIN.check_trajectory(trajectory_from(fig8), 4.0, 0.01)


def test_a_trajectory_that_gives_nan_is_stopped_at_that_time():
    class Broken(Trajectory):
        def state(self, t):
            p = np.array([0.1, 0.0, -0.7]) if t < 0.25 else np.array([np.nan, 0.0, -0.7])
            return p, np.zeros(3), np.zeros(3)

    with pytest.raises(WorkspaceError, match=r"trajectory at t = 0.3 s: non-finite position"):
        KIN.check_trajectory(Broken(), 1.0, 0.1)


def test_bad_lines_are_refused():
    with pytest.raises(TrajectoryError, match="must be > 0"):
        RestToRest((0, 0, -0.7), (0.1, 0, -0.7), 0.0)
    with pytest.raises(TrajectoryError, match="unknown motion law 'cubic'"):
        RestToRest((0, 0, -0.7), (0.1, 0, -0.7), 1.0, law="cubic")


@pytest.mark.parametrize("module", ["flexrobot.trajectories", "flexrobot.trajectories.base",
                                    "flexrobot.trajectories.waypoints", "flexrobot.trajectories.segments",
                                    "flexrobot.kinematics"])
def test_the_docstring_examples_run(module):
    import doctest
    import importlib

    result = doctest.testmod(importlib.import_module(module), optionflags=doctest.NORMALIZE_WHITESPACE)
    assert result.failed == 0 and (result.attempted > 0)
