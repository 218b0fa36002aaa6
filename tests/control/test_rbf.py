"""RBF network: Gaussian units (Eq. 19) and offline gradient descent with momentum (Eqs. 24-25)."""

import numpy as np
import pytest

from flexrobot.control.rbf import RBFNetwork, asmnn_input, default_centers, gaussian_units, train_momentum
from flexrobot.errors import FlexrobotError


def test_gaussian_units_eq19():
    c = np.array([[0.0, 0.0], [1.0, 1.0]])
    h = gaussian_units(np.array([0.0, 0.0]), c, 2.0)
    np.testing.assert_allclose(h, [1.0, np.exp(-2.0 / 4.0)])
    assert gaussian_units(np.zeros((7, 2)), c, 2.0).shape == (7, 2)


def test_default_centres_and_input_layout():
    c = default_centers(3, 5)
    np.testing.assert_allclose(c[:, 0], [-1.0, 0.0, 1.0])
    assert np.all(c == c[:, :1])
    x = asmnn_input([1, 2, 3], [4, 5, 6], [7, 8, 9], [10, 11, 12], [13, 14, 15])
    np.testing.assert_array_equal(x[1], [2, 5, 8, 11, 14])


def sine_samples(n=500, seed=3):
    x = np.random.default_rng(seed).uniform(-np.pi, np.pi, (n, 1))
    return x, np.sin(x[:, 0])


def test_momentum_descent_fits_a_sine():
    x, y = sine_samples()
    net = RBFNetwork(n_inputs=1, n_hidden=9, width=1.0, centers=np.linspace(-np.pi, np.pi, 9)[:, None])
    result = net.fit(x, y, eta=0.5, alpha=0.8, max_steps=3000, target_error=1e-3, seed=0)
    assert result.final_error < 0.01 * result.error_index[0]
    assert result.steps_to_target is not None and 0 < result.steps_to_target <= 3000
    assert result.error_index[result.steps_to_target] <= 1e-3 < result.error_index[result.steps_to_target - 1]
    xt = np.array([[0.5], [-1.0], [2.0]])
    np.testing.assert_allclose(net.predict(xt), np.sin(xt[:, 0]), atol=0.08)


def test_momentum_speeds_up_descent():
    x, y = sine_samples()
    net = RBFNetwork(n_inputs=1, n_hidden=9, width=1.0, centers=np.linspace(-np.pi, np.pi, 9)[:, None])
    h = net.hidden(x)
    plain = train_momentum(h, y, eta=0.5, alpha=0.0, max_steps=500, seed=0)
    momentum = train_momentum(h, y, eta=0.5, alpha=0.8, max_steps=500, seed=0)
    assert momentum.final_error < plain.final_error


def test_training_is_reproducible_with_a_seed():
    x, y = sine_samples()
    h = RBFNetwork(n_inputs=1, n_hidden=5, width=1.5, centers=np.linspace(-3, 3, 5)[:, None]).hidden(x)
    a = train_momentum(h, y, max_steps=200, batch_size=50, seed=11)
    b = train_momentum(h, y, max_steps=200, batch_size=50, seed=11)
    c = train_momentum(h, y, max_steps=200, batch_size=50, seed=12)
    np.testing.assert_array_equal(a.error_index, b.error_index)
    np.testing.assert_array_equal(a.weights, b.weights)
    assert not np.array_equal(a.weights, c.weights)
    assert a.seed == 11 and a.steps == 200


def test_training_errors():
    x, y = sine_samples(50)
    h = RBFNetwork(n_inputs=1, n_hidden=5).hidden(x)
    with pytest.raises(FlexrobotError, match="diverged"):
        train_momentum(h, y, eta=50.0, alpha=0.9, max_steps=2000)
    with pytest.raises(FlexrobotError, match="alpha"):
        train_momentum(h, y, alpha=1.0)
    with pytest.raises(FlexrobotError, match="eta"):
        train_momentum(h, y, eta=0.0)
    with pytest.raises(FlexrobotError, match="do not match"):
        train_momentum(h, y[:-1])
    for bad in (0, -3, 2.5, True):
        with pytest.raises(FlexrobotError, match="hidden units"):
            RBFNetwork(n_hidden=bad)
    with pytest.raises(FlexrobotError, match="width"):
        RBFNetwork(width=0.0)
