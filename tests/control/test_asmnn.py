"""ASMNN: the Lyapunov function decreases along a closed-loop run; pretraining; the helper."""

import numpy as np
import pytest

from flexrobot.control import make_controller
from flexrobot.control.asmnn import ASMNN, fit_network, lyapunov, pretrain, pretraining_samples


def test_lyapunov_helper():
    s = np.array([1.0, -2.0, 0.5])
    w = np.ones((5, 3))
    assert lyapunov(s, w, 3.0) == pytest.approx(0.5 * 5.25 + 0.5 * 15 / 3.0)
    m = np.diag([2.0, 1.0, 4.0])
    assert lyapunov(s, np.zeros((5, 3)), 1.0, m) == pytest.approx(0.5 * (2.0 + 4.0 + 1.0))


@pytest.mark.parametrize("boundary_layer", [0.02, None])
def test_lyapunov_function_decreases(boundary_layer, standin):
    """Plant = nominal model + a matched disturbance d = -W*^T h(x) that the network can represent exactly.

    Then V = 1/2 s^T M s + ||W_hat - W*||^2 / (2 gamma) has V_dot = -s^T M0 (k1 sig(s) + k2 s) <= 0
    (docs/control.md); the discrete loop (1 kHz, zero-order hold) keeps V strictly decreasing.
    """
    ref = standin.AnalyticReference()
    model = standin.Model(viscous_Nm_s_rad=0.0, gravity_depends_on_angle=False)  # constant M: C = 0
    ctrl = ASMNN(ref, model, boundary_layer_rad_s=boundary_layer, gamma_Nm_rad=10.0)
    w_star = np.random.default_rng(1).normal(0.0, 2.0, (5, 3))

    def disturbance(t, theta, theta_dot):
        theta_d, theta_dot_d, _ = ref.joint(t)
        h = ctrl.network.hidden(ctrl.network_input(t, theta - theta_d, theta_dot - theta_dot_d))
        return -np.sum(w_star.T * h, axis=1)

    v = []
    standin.run(
        ctrl, standin.Plant(model, disturbance), 0.6, ref.joint(0.0)[0] + np.array([0.02, -0.015, 0.01]),
        on_step=lambda k, t, th, thd, c: v.append(lyapunov(c.last_s, c.weights - w_star, c.gamma, model.M)),
    )
    v = np.array(v)
    assert np.all(np.diff(v) < 0.0)
    assert v[-1] < 0.85 * v[0]  # observed 0.46


def test_adaptation_removes_a_constant_disturbance(standin):
    """A constant matched disturbance (gravity the nominal model lacks) is learned: the error shrinks."""
    ref = standin.AnalyticReference()
    model = standin.Model()
    plant = standin.Plant(model, disturbance=lambda t, th, thd: np.array([3.0, -2.0, 2.5]))
    theta0 = ref.joint(0.0)[0]
    final = {}
    for name in ("asmnn-no-network", "asmnn-no-pretrain"):
        ctrl = make_controller(name, reference=ref, model=model, gamma_Nm_rad=50.0)
        out = standin.run(ctrl, plant, 1.5, theta0)
        e = out["theta"] - np.array([ref.joint(t)[0] for t in out["t_s"]])
        final[name] = np.abs(e[-200:]).max()
    # observed: 6.4e-5 rad with the network, 8.0e-4 rad without (ratio 0.080)
    assert final["asmnn-no-pretrain"] < 0.16 * final["asmnn-no-network"]


def test_pretraining_reproduces_the_mismatch_and_is_reproducible(standin):
    """Pretraining (record a run, target = torque the nominal model misses) learns a constant mismatch."""
    ref = standin.AnalyticReference()
    nominal = standin.Model()
    d = np.array([3.0, -2.0, 2.5])
    plant = standin.Plant(nominal, disturbance=lambda t, th, thd: d)

    def simulate(controller):
        standin.run(controller, plant, 0.6, controller.reference.joint(0.0)[0])
        return 0.0

    ctrl = ASMNN(ref, nominal, record=True)
    simulate(ctrl)
    x, targets = pretraining_samples(ctrl.log, nominal)
    assert x.shape == (len(ctrl.log) - 1, 3, 5)
    # the plant is helped by d, so the torque the nominal model misses is -d
    np.testing.assert_allclose(targets, np.broadcast_to(-d, targets.shape), atol=1e-5)
    train = {"eta": 0.3, "alpha": 0.8, "max_steps": 400}
    a = fit_network(ctrl.network, x, targets, n_samples=300, seed=4, **train)
    b = fit_network(ctrl.network, x, targets, n_samples=300, seed=4, **train)
    np.testing.assert_array_equal(a.weights, b.weights)
    assert a.samples == 300
    predicted = np.sum(a.weights.T * ctrl.network.hidden(x[-1]), axis=1)
    np.testing.assert_allclose(predicted, -d, atol=0.05)

    training = standin.AnalyticReference(amplitude_rad=(0.03, 0.05, -0.02), omega_rad_s=3.0)
    built = make_controller("asmnn", reference=ref, model=nominal, weights=pretrain(simulate, training, nominal).weights)
    assert built.initial_weights.shape == (5, 3) and np.any(built.initial_weights != 0.0)
