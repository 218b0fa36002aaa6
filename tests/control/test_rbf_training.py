"""RBF training (Eqs. 24-25) against its closed forms on small problems: the batch-gradient momentum step, the
error index, mini-batches, the target and stop rules, the convex optimum; the network's validations."""

from itertools import combinations

import numpy as np
import pytest

from flexrobot.control.rbf import RBFNetwork, default_centers, gaussian_units, train_momentum
from flexrobot.errors import FlexrobotError


def problem(n_samples=12, n_hidden=3, seed=5):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.1, 1.0, (n_samples, n_hidden)), rng.normal(size=n_samples)


def error_index(h, y, w):
    return 0.5 * np.mean((h @ w - y) ** 2)  # Eq. 24


def test_momentum_steps_are_eq25_and_the_error_index_eq24():
    h, y = problem()
    w0 = np.array([0.3, -0.2, 0.1])
    eta, alpha = 0.4, 0.7
    res = train_momentum(h, y, eta=eta, alpha=alpha, max_steps=3, initial_weights=w0)
    ws = [w0, w0 - eta * h.T @ (h @ w0 - y) / len(y)]  # the first step: no previous update
    for _ in range(2):
        w, w_prev = ws[-1], ws[-2]
        ws.append(w - eta * h.T @ (h @ w - y) / len(y) + alpha * (w - w_prev))
    np.testing.assert_allclose(res.weights, ws[-1], rtol=1e-13)
    np.testing.assert_allclose(res.error_index, [error_index(h, y, w) for w in ws], rtol=1e-13)
    assert res.steps == 3 and res.steps_to_target is None


def test_a_batch_of_every_sample_is_the_batch_gradient():
    h, y = problem()
    w0 = np.array([0.3, -0.2, 0.1])
    full = train_momentum(h, y, eta=0.4, alpha=0.7, max_steps=4, initial_weights=w0)
    batched = train_momentum(h, y, eta=0.4, alpha=0.7, max_steps=4, initial_weights=w0, batch_size=len(y) + 5)
    np.testing.assert_allclose(batched.weights, full.weights, rtol=1e-12)
    np.testing.assert_allclose(batched.error_index, full.error_index, rtol=1e-12)


def test_a_mini_batch_step_uses_the_mean_gradient_of_its_samples():
    h, y = problem()
    w0 = np.array([0.3, -0.2, 0.1])
    res = train_momentum(h, y, eta=0.4, alpha=0.0, max_steps=1, initial_weights=w0, batch_size=4, seed=2)
    step = w0 - res.weights  # = eta * mean over the batch of h_j r_j: some 4 of the 12 samples
    grads = h * (h @ w0 - y)[:, None]
    best = min(np.linalg.norm(step - 0.4 * grads[list(s)].mean(axis=0))
               for s in combinations(range(len(y)), 4))
    assert best < 1e-14


def test_descent_reaches_the_least_squares_optimum():
    h, y = problem(n_samples=20)
    res = train_momentum(h, y, eta=0.5, alpha=0.8, max_steps=1500, initial_weights=np.zeros(3))
    w_star = np.linalg.lstsq(h, y, rcond=None)[0]
    np.testing.assert_allclose(res.weights, w_star, atol=1e-6)
    assert res.final_error == pytest.approx(error_index(h, y, w_star), rel=1e-9)


def test_target_is_the_first_step_at_or_below_it_and_stop_ends_there():
    h, y = problem()
    w0 = np.zeros(3)
    free = train_momentum(h, y, eta=0.5, alpha=0.5, max_steps=200, initial_weights=w0)
    target = free.error_index[7]  # reached first at step 7 (the error decreases here)
    assert np.all(free.error_index[:7] > target)
    res = train_momentum(h, y, eta=0.5, alpha=0.5, max_steps=200, initial_weights=w0, target_error=target)
    assert res.steps_to_target == 7 and res.steps == 200
    stopped = train_momentum(h, y, eta=0.5, alpha=0.5, max_steps=200, initial_weights=w0, target_error=target,
                             stop_at_target=True)
    assert stopped.steps_to_target == 7 and stopped.steps == 7
    np.testing.assert_array_equal(stopped.error_index, free.error_index[:8])


def test_a_start_on_the_target_reaches_it_at_step_zero():
    h = np.eye(3)
    y = np.array([1.0, 2.0, 3.0])
    res = train_momentum(h, y, max_steps=5, initial_weights=y, target_error=0.0, stop_at_target=True)
    assert res.steps_to_target == 0 and res.steps == 0
    np.testing.assert_array_equal(res.weights, y)


def test_divergence_names_its_step():
    h, y = problem()
    with pytest.raises(FlexrobotError, match=r"diverged at step \d+"):
        train_momentum(h, y, eta=1e3, alpha=0.9, max_steps=500, initial_weights=np.ones(3))


@pytest.mark.parametrize("kwargs, match", [
    ({"alpha": -0.1}, "alpha"), ({"alpha": 1.0}, "alpha"), ({"eta": float("nan")}, "eta"),
    ({"eta": -0.1}, "eta"),
])
def test_training_parameters_are_validated(kwargs, match):
    h, y = problem()
    with pytest.raises(FlexrobotError, match=match):
        train_momentum(h, y, **kwargs)


def test_training_shapes_are_validated():
    h, y = problem()
    for bad_h, bad_y in ((h[:, 0], y), (h[:0], y[:0]), (h, y[:, None])):
        with pytest.raises(FlexrobotError, match="do not match"):
            train_momentum(bad_h, bad_y)
    assert train_momentum(h, y, alpha=0.0, max_steps=1).steps == 1  # alpha = 0: plain descent is allowed


def test_default_centres_one_unit_at_the_middle_and_any_range():
    np.testing.assert_array_equal(default_centers(1, 2, low=-1.0, high=3.0), [[1.0, 1.0]])
    np.testing.assert_allclose(default_centers(3, 1, low=0.0, high=4.0)[:, 0], [0.0, 2.0, 4.0])


def test_gaussian_units_with_a_width_per_unit():
    c = np.array([[0.0], [0.0]])
    np.testing.assert_allclose(gaussian_units([1.0], c, np.array([1.0, 2.0])), [np.exp(-1.0), np.exp(-0.25)])


def test_network_prediction_and_validations():
    net = RBFNetwork(n_inputs=2, n_hidden=3, width=1.5, weights=[1.0, -2.0, 0.5])
    x = np.array([[0.2, -0.3], [0.9, 0.1]])
    np.testing.assert_allclose(net.predict(x), gaussian_units(x, default_centers(3, 2), 1.5) @ [1.0, -2.0, 0.5])
    for width in (-1.0, float("nan"), float("inf")):
        with pytest.raises(FlexrobotError, match="width"):
            RBFNetwork(width=width)
    with pytest.raises(FlexrobotError, match="centres"):
        RBFNetwork(n_inputs=2, n_hidden=3, centers=np.zeros((3, 3)))
