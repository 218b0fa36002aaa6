"""The ASMNN's network step by step against Eqs. 19-22 (normalised inputs, units, the Euler step of the adaptive
law with leakage and projection), its centres, the pretraining targets and fit; no closed loop."""

import numpy as np
import pytest

from flexrobot.control.asmnn import (
    ASMNN,
    INPUT_CLIP,
    INPUT_NORMALISATION,
    WORKSPACE_CENTRE_M,
    asmnn_centers,
    fit_network,
    lyapunov,
    pretraining_samples,
)
from flexrobot.control.rbf import RBFNetwork, gaussian_units
from flexrobot.errors import FlexrobotError

E = np.array([0.01, -0.02, 0.005])  # rad
E_DOT = np.array([-0.3, 0.2, 0.1])  # rad/s


def units(ctrl, x):
    return gaussian_units(x, ctrl.network.centers, ctrl.network.widths)  # (3, n), Eq. 19


@pytest.mark.parametrize("trajectory_input", ["position", "task", "drive"])
def test_network_input_is_the_normalised_error_and_trajectory_part(standin, trajectory_input):
    ref = standin.AnalyticReference()
    ctrl = ASMNN(ref, standin.Model(), trajectory_input=trajectory_input, input_clip=None)
    t = 0.3
    offset, scale = INPUT_NORMALISATION[trajectory_input]
    if trajectory_input == "position":
        part = np.tile(ref.task(t)[0], (3, 1))
    else:
        part = np.column_stack(ref.task(t) if trajectory_input == "task" else ref.joint(t))
    raw = np.column_stack([E, E_DOT, part])
    offsets = np.tile(offset, (3, 1))
    if trajectory_input == "task":
        offsets[:, 2] = WORKSPACE_CENTRE_M  # drive i: axis i of the workspace centre
    np.testing.assert_allclose(ctrl.network_input(t, E, E_DOT), (raw - offsets) / scale, rtol=1e-14)


def test_network_input_is_clipped(standin):
    ctrl = ASMNN(standin.AnalyticReference(), standin.Model())
    x = ctrl.network_input(0.0, np.array([10.0, -10.0, 0.0]), np.zeros(3))  # 20 scales off
    assert x[0, 0] == INPUT_CLIP and x[1, 0] == -INPUT_CLIP and x[2, 0] == 0.0
    assert np.all(np.abs(x) <= INPUT_CLIP)


def test_adaptive_law_euler_step_with_leakage(standin):
    """tau_d = W^T h(x) (Eq. 21); between calls W += dt (-gamma h s - sigma W) (Eq. 22 with sigma-modification)."""
    ctrl = ASMNN(standin.AnalyticReference(), standin.Model(), gamma_Nm_rad=40.0, leakage_1_s=3.0, w_max_Nm=None,
                 weights=np.random.default_rng(2).normal(0.0, 5.0, (5, 3)))
    w0 = ctrl.weights.copy()
    s1, s2 = np.array([0.2, -0.1, 0.05]), np.array([-0.1, 0.3, 0.0])
    x1 = ctrl.network_input(0.0, E, E_DOT)
    h1 = units(ctrl, x1)
    np.testing.assert_allclose(ctrl.compensation(0.0, 0.0, E, E_DOT, s1), np.sum(w0.T * h1, axis=1), rtol=1e-13)
    np.testing.assert_array_equal(ctrl.weights, w0)  # no step before the first law
    dt = 1e-3
    w1 = w0 + dt * (-40.0 * h1.T * s1 - 3.0 * w0)
    h2 = units(ctrl, ctrl.network_input(dt, 2 * E, E_DOT))
    np.testing.assert_allclose(ctrl.compensation(dt, dt, 2 * E, E_DOT, s2), np.sum(w1.T * h2, axis=1), rtol=1e-12)
    np.testing.assert_allclose(ctrl.weights, w1, rtol=1e-13)


def test_projection_keeps_each_drives_weights_in_the_ball(standin):
    w0 = np.zeros((5, 3))
    w0[:, 0] = 1.0  # |W_0| = sqrt(5)
    w0[:, 1] = 0.1
    ctrl = ASMNN(standin.AnalyticReference(), standin.Model(), gamma_Nm_rad=0.0, w_max_Nm=1.0, weights=w0)
    ctrl.compensation(0.0, 0.0, E, E_DOT, np.zeros(3))
    ctrl.compensation(1e-3, 1e-3, E, E_DOT, np.zeros(3))  # gamma = 0: only the projection acts
    np.testing.assert_allclose(ctrl.weights[:, 0], np.full(5, 1.0 / np.sqrt(5.0)), rtol=1e-14)  # radially
    np.testing.assert_array_equal(ctrl.weights[:, 1:], w0[:, 1:])  # inside the ball: unchanged
    ctrl.reset()
    np.testing.assert_array_equal(ctrl.weights, w0)


def test_without_the_network_no_compensation_and_no_adaptation(standin):
    w0 = np.ones((5, 3))
    ctrl = ASMNN(standin.AnalyticReference(), standin.Model(), weights=w0, use_network=False)
    for k in range(3):
        np.testing.assert_array_equal(ctrl.compensation(1e-3 * k, 1e-3, E, E_DOT, np.ones(3)), np.zeros(3))
    np.testing.assert_array_equal(ctrl.weights, w0)


def test_centres_are_the_halton_points_in_the_trajectory_part():
    c = asmnn_centers(6)
    z = np.array([[1 / 2, 1 / 3, 1 / 5], [1 / 4, 2 / 3, 2 / 5], [3 / 4, 1 / 9, 3 / 5], [1 / 8, 4 / 9, 4 / 5],
                  [5 / 8, 7 / 9, 1 / 25]])
    np.testing.assert_array_equal(c[0], np.zeros(5))
    np.testing.assert_allclose(c[1:, 2:], 2 * z - 1, atol=1e-15)
    np.testing.assert_array_equal(c[:, :2], 0.0)


def test_lyapunov_refuses_a_non_positive_gamma():
    for gamma in (0.0, -1.0):
        with pytest.raises(FlexrobotError, match="gamma"):
            lyapunov(np.ones(3), np.ones((5, 3)), gamma)


@pytest.mark.parametrize("kwargs, match", [
    ({"trajectory_input": "velocity"}, "trajectory_input"), ({"input_scale": 0.0}, "input_scale"),
    ({"input_scale": [1, 1, -1, 1, 1]}, "input_scale"), ({"input_scale": np.inf}, "input_scale"),
    ({"weights": np.zeros((5, 2))}, "weights"), ({"w_max_Nm": 0.0}, "w_max"), ({"gamma_Nm_rad": -1.0}, "gamma"),
    ({"input_clip": 0.0}, "input_clip"), ({"leakage_1_s": -0.1}, "leakage"),
])
def test_asmnn_parameters_are_validated(standin, kwargs, match):
    with pytest.raises(FlexrobotError, match=match):
        ASMNN(standin.AnalyticReference(), standin.Model(), **kwargs)


def synthetic_log(n=6, period=1e-3, a=np.array([2.0, -1.0, 0.5])):
    """theta = a t^2 (theta_ddot = 2 a exactly), tau arbitrary."""
    rng = np.random.default_rng(0)
    return [{"t_s": k * period, "x": rng.normal(size=(3, 5)), "tau_Nm": rng.normal(size=3),
             "theta1_rad": a * (k * period) ** 2, "theta1_dot_rad_s": 2 * a * k * period} for k in range(n)]


class BatchModel:
    """The stand-in with the batch method of the project's RigidModel."""

    def __init__(self, model):
        self.model = model

    def torques_batch(self, theta, theta_dot, theta_ddot):
        return np.array([self.model.torques(*args) for args in zip(theta, theta_dot, theta_ddot)])


def test_pretraining_targets_are_the_torque_the_model_misses_over_each_hold(standin):
    model, a = standin.Model(), np.array([2.0, -1.0, 0.5])
    log = synthetic_log(a=a)
    x, targets = pretraining_samples(log, model)
    assert x.shape == (5, 3, 5) and targets.shape == (5, 3)
    np.testing.assert_array_equal(x, np.array([r["x"] for r in log[:-1]]))
    for k in range(5):
        t_mid = (k + 0.5) * 1e-3
        # mean of the end values: theta at t_mid + a h^2 / 4, theta_dot exactly at t_mid
        theta_mid = a * t_mid**2 + a * 1e-6 / 4
        expected = log[k]["tau_Nm"] - model.torques(theta_mid, 2 * a * t_mid, 2 * a)
        np.testing.assert_allclose(targets[k], expected, rtol=1e-12, atol=1e-12)
    _, batched = pretraining_samples(log, BatchModel(model))
    np.testing.assert_allclose(batched, targets, rtol=1e-13)
    with pytest.raises(FlexrobotError, match="fewer than 3"):
        pretraining_samples(log[:2], model)


def test_fit_network_trains_each_drive_on_its_own_targets():
    net = RBFNetwork(n_inputs=5, n_hidden=3, width=2.0, centers=asmnn_centers(3))
    rng = np.random.default_rng(1)
    x = rng.uniform(-1.0, 1.0, (40, 3, 5))
    w_true = rng.normal(0.0, 2.0, (3, 3))  # targets the network represents exactly, drive i by column i
    targets = np.column_stack([net.hidden(x[:, i, :]) @ w_true[:, i] for i in range(3)])
    res = fit_network(net, x, targets, n_samples=25, seed=3, eta=0.5, alpha=0.9, max_steps=3000)
    assert res.samples == 25 and res.weights.shape == (3, 3) and len(res.training) == 3
    np.testing.assert_array_equal(net.weights, np.zeros(3))  # the given network is not changed
    for i in range(3):
        predicted = net.hidden(x[:, i, :]) @ res.weights[:, i]
        np.testing.assert_allclose(predicted, targets[:, i], atol=0.02 * np.abs(targets).max())
    assert fit_network(net, x, targets, n_samples=100, max_steps=1).samples == 40  # all, if fewer
