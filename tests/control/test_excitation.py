"""The training and validation trajectories: their vectorised states are their states one by one."""

import numpy as np
import pytest

from flexrobot.control.excitation import training_trajectory, validation_trajectory


@pytest.mark.parametrize("trajectory", [training_trajectory(), validation_trajectory()], ids=["training", "validation"])
def test_lissajous_states_at_once_are_its_states_one_by_one(trajectory):
    """On a grid through the start ramp (and before it), its end and after it, to rounding."""
    times = np.concatenate([np.linspace(-0.1, 7.0, 711), [0.0, 0.5 * trajectory.ramp_s, trajectory.ramp_s]])
    at_once = trajectory.states(times)
    one_by_one = [np.array([trajectory.state(t)[j] for t in times]) for j in range(3)]
    for a, b in zip(at_once, one_by_one):
        assert a.shape == (len(times), 3)
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-14)


@pytest.mark.parametrize("trajectory", [training_trajectory(), validation_trajectory()], ids=["training", "validation"])
def test_lissajous_rates_are_the_derivatives_and_the_figure_its_closed_form(trajectory):
    """v = dP/dt and a = dv/dt (central differences) in the ramp and after it; after the ramp the motion is
    P_j = c_j + a_j sin(omega_j (t - ramp / 2) + phi_j); it starts at rest at c + a sin(phi)."""
    h = 1e-5
    for t in (0.25 * trajectory.ramp_s, 0.8 * trajectory.ramp_s, 1.7, 4.2):
        _, v, a = trajectory.state(t)
        fd_v = (trajectory.state(t + h)[0] - trajectory.state(t - h)[0]) / (2 * h)
        fd_a = (trajectory.state(t + h)[1] - trajectory.state(t - h)[1]) / (2 * h)
        np.testing.assert_allclose(v, fd_v, rtol=0.0, atol=1e-9)  # m/s (h^2 x jerk ~ 1e-10)
        np.testing.assert_allclose(a, fd_a, rtol=0.0, atol=1e-7)  # m/s^2
    c, amp = np.array(trajectory.center_m), np.array(trajectory.amplitude_m)
    w, phase = np.array(trajectory.omega_rad_s), np.array(trajectory.phase_rad)
    t = 3.0
    np.testing.assert_allclose(trajectory.state(t)[0], c + amp * np.sin(w * (t - 0.5 * trajectory.ramp_s) + phase),
                               rtol=0.0, atol=1e-15)
    p0, v0, _ = trajectory.state(0.0)
    np.testing.assert_allclose(p0, c + amp * np.sin(phase), rtol=0.0, atol=1e-15)
    assert not v0.any()


def test_a_lissajous_figure_needs_three_values_per_axis():
    from flexrobot.control.excitation import LissajousTrajectory
    from flexrobot.errors import FlexrobotError

    for field in ("center_m", "amplitude_m", "omega_rad_s", "phase_rad"):
        with pytest.raises(FlexrobotError, match="3 values each"):
            LissajousTrajectory(**{field: (0.1, 0.2)})


def test_a_lissajous_figure_is_immutable():
    """A trajectory is part of a case's spec (hashed into its cache key): it cannot change after it is built."""
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        training_trajectory().ramp_s = 0.1
