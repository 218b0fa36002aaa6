"""Input shaping: no residual vibration of the mode it is tuned to (an undamped oscillator, solved by lsim)."""

import numpy as np
import pytest
from scipy import signal

from flexrobot.control.input_shaping import Shaper, ShapedTrajectory, zero_vibration_shaper
from flexrobot.errors import FlexrobotError
from flexrobot.trajectories import paper_circle


def _residual_amplitude(shaper, frequency_hz, damping_ratio=0.0):
    """Vibration amplitude of x'' + 2 zeta w x' + w^2 x = w^2 u after the last impulse, u the shaped unit step."""
    w = 2 * np.pi * frequency_hz
    system = signal.lti([w * w], [1.0, 2 * damping_ratio * w, w * w])
    t = np.linspace(0.0, shaper.times_s[-1] + 5.0 / frequency_hz, 20001)
    u = sum(a * (t >= ti - 1e-12) for a, ti in zip(shaper.amplitudes, shaper.times_s))
    _, x, _ = signal.lsim(system, u, t)
    tail = x[t > shaper.times_s[-1] + 1e-3]
    return 0.5 * (tail.max() - tail.min())


@pytest.mark.parametrize("kind", ["zv", "zvd"])
def test_shaped_step_leaves_no_residual_vibration_on_the_undamped_mode(kind):
    shaper = zero_vibration_shaper(12.0, kind=kind)
    unshaped = _residual_amplitude(Shaper((1.0,), (0.0,)), 12.0)
    assert unshaped == pytest.approx(1.0, rel=1e-3)  # an unshaped step rings with amplitude 1
    assert _residual_amplitude(shaper, 12.0) < 2e-3
    assert shaper.residual_vibration(12.0) < 1e-12
    assert sum(shaper.amplitudes) == pytest.approx(1.0)
    assert _residual_amplitude(shaper, 20.0) > 0.1  # a mode it is not tuned to still rings


def test_damped_mode_and_zvd_robustness():
    zv, zvd = zero_vibration_shaper(10.0, 0.05, "zv"), zero_vibration_shaper(10.0, 0.05, "zvd")
    assert _residual_amplitude(zv, 10.0, 0.05) < 2e-3
    assert zvd.residual_vibration(11.0, 0.05) < zv.residual_vibration(11.0, 0.05)  # 10 % mistuned
    with pytest.raises(FlexrobotError, match="input shaper"):
        zero_vibration_shaper(10.0, kind="zx")


def test_shaped_trajectory_is_the_convolution():
    traj = paper_circle()
    shaper = zero_vibration_shaper(10.0)
    shaped = ShapedTrajectory(traj, shaper)
    t = 0.7
    expected = sum(a * traj.state(t - ti)[0] for a, ti in zip(shaper.amplitudes, shaper.times_s))
    np.testing.assert_allclose(shaped.position(t), expected)
    np.testing.assert_allclose(shaped.position(0.0), traj.position(0.0))  # at rest at the start before t = 0


@pytest.mark.parametrize("kind", ["zv", "zvd"])
def test_heavily_damped_mode_designed_shaper_has_no_residual(kind):
    """At zeta = 0.2 the damped frequency and the impulses' decay weights matter: the shaper designed for the
    mode leaves none of it, by the oscillator's response (lsim) and by the residual-vibration formula."""
    shaper = zero_vibration_shaper(10.0, 0.2, kind)
    assert shaper.residual_vibration(10.0, 0.2) < 1e-12
    assert _residual_amplitude(shaper, 10.0, 0.2) < 2e-3
    assert shaper.residual_vibration(10.0, 0.0) > 0.05  # the same shaper on the undamped mode does leave some


def test_shaped_trajectory_rates_are_the_derivatives_of_its_position_and_it_ends_later(tmp_path):
    """The shaped motion sum_i A_i P(t - t_i): its velocity and acceleration are the derivatives of its position
    (central differences), and a motion of finite duration ends the shaper's length later."""
    from flexrobot.trajectories import smooth_circle, trajectory_from

    shaper = zero_vibration_shaper(12.0, 0.05, "zvd")
    shaped = ShapedTrajectory(smooth_circle(), shaper)
    h = 1e-5
    for t in (0.03, 0.2, 0.9):
        p_minus, v_minus, _ = shaped.state(t - h)
        p_plus, v_plus, _ = shaped.state(t + h)
        _, v, a = shaped.state(t)
        np.testing.assert_allclose(v, (p_plus - p_minus) / (2 * h), rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(a, (v_plus - v_minus) / (2 * h), rtol=1e-5, atol=1e-7)
    (tmp_path / "moves.csv").write_text("t_s,x_m,y_m,z_m\n0,0.1,0,-0.7\n1,0,0.05,-0.72\n2.5,0.05,0,-0.7\n")
    pick = trajectory_from(tmp_path / "moves.csv")
    assert ShapedTrajectory(pick, shaper).duration_s == pytest.approx(pick.duration_s + shaper.times_s[-1])


def test_residual_vibration_of_a_mistuned_zvd_on_a_damped_mode_by_superposition():
    """The formula against the free vibration summed from the impulses' responses e^(-s t) sin(w_d t): its
    amplitude after the last impulse, relative to one unit impulse at that time."""
    shaper = zero_vibration_shaper(10.0, 0.1, "zvd")
    f, zeta = 12.0, 0.1
    w = 2 * np.pi * f
    sigma, wd = zeta * w, w * np.sqrt(1 - zeta**2)
    t_n = shaper.times_s[-1]

    def undamped_envelope(t):  # e^(sigma t) times the summed response: a pure sinusoid after t_n
        return sum(a * np.exp(sigma * ti) * np.sin(wd * (t - ti)) for a, ti in zip(shaper.amplitudes, shaper.times_s))

    t = t_n + 0.013
    amplitude = np.hypot(undamped_envelope(t), undamped_envelope(t + np.pi / (2 * wd)))
    assert shaper.residual_vibration(f, zeta) == pytest.approx(amplitude * np.exp(-sigma * t_n), rel=1e-9)
    assert 0.01 < shaper.residual_vibration(f, zeta) < 0.5


def test_shaped_position_is_the_weighted_sum_of_delayed_positions_held_at_the_start():
    from flexrobot.trajectories import smooth_circle

    circle, shaper = smooth_circle(), zero_vibration_shaper(12.0, 0.05, "zvd")
    shaped = ShapedTrajectory(circle, shaper)
    t1, t2 = shaper.times_s[1], shaper.times_s[2]
    for t in (0.0, 0.5 * t1, 0.5 * (t1 + t2), t2 + 0.1):
        expected = sum(a * np.asarray(circle.position(max(t - ti, 0.0))) for a, ti in zip(shaper.amplitudes, shaper.times_s))
        np.testing.assert_allclose(shaped.position(t), expected, atol=1e-15)


def test_a_shaper_needs_a_positive_frequency():
    with pytest.raises(FlexrobotError, match="input shaper"):
        zero_vibration_shaper(0.0)
