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
