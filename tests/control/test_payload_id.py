"""Payload identification: the composite law finds the true payload of a nominal (rigid-model) plant."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control.payload_id import LoadedModel, PayloadEstimator, PayloadRegressor, StatePrediction
from flexrobot.errors import FlexrobotError
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.kinematics import Kinematics


def test_regressor_is_the_payload_weight_on_the_drives():
    """At rest Y = J_d^-T (-g): the drive torques of 1 kg hung at the platform centre (virtual work)."""
    cfg = default_config()
    kin = Kinematics(cfg)
    p = np.array([0.03, -0.02, -0.7])
    theta1 = kin.inverse(p)[:, 0]
    y = PayloadRegressor(cfg).torques(theta1, np.zeros(3), np.zeros(3))
    jac = kin.drive_jacobian(p)  # d theta_1 / dP
    np.testing.assert_allclose(y, np.linalg.solve(jac.T, -cfg.gravity), rtol=1e-9, atol=1e-9)


def test_regressor_in_batch_is_the_regressor_sample_by_sample():
    """The batch (a Tau0Table's precomputation) against torques() and mass_matrix() at moving states."""
    cfg = default_config()
    regressor, kin = PayloadRegressor(cfg), Kinematics(cfg)
    rng = np.random.default_rng(4)
    theta1 = np.array([kin.inverse(np.array([0.03, -0.02, -0.7]) + rng.normal(0, 0.02, 3))[:, 0] for _ in range(5)])
    theta1_dot, theta1_ddot = rng.normal(0, 1.0, (5, 3)), rng.normal(0, 5.0, (5, 3))
    d_inertia, d_h = regressor.drive_dynamics_batch(theta1, theta1_dot)
    for k in range(5):
        np.testing.assert_allclose(d_inertia[k] @ theta1_ddot[k] + d_h[k],
                                   regressor.torques(theta1[k], theta1_dot[k], theta1_ddot[k]), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(d_inertia[k], regressor.mass_matrix(theta1[k]), rtol=1e-12, atol=1e-14)
    assert np.abs(d_h[:, :] - regressor.drive_dynamics_batch(theta1, 0 * theta1_dot)[1]).max() > 1e-3  # rates count


@pytest.mark.slow
def test_identified_mass_converges_on_the_rigid_plant():
    """The plant is the rigid model with a 32.4 kg payload (k = 3) the estimator's model does not know, moved by
    a PD about a sinusoid; the estimate reaches the true mass within 0.15 s (the prediction law: no tracking term
    without a controller that applies m_hat)."""
    cfg = default_config()
    m_true = 3.0 * cfg.total_link_mass_kg
    plant = RigidModel(cfg.with_load(3.0))
    nominal = RigidModel(cfg.with_load(0.0))
    regressor = PayloadRegressor(cfg)
    theta0 = Kinematics(cfg).inverse(np.array([0.0, 0.0, -0.7]))[:, 0]
    est = PayloadEstimator(StatePrediction(nominal, regressor), filter_hz=5.0)
    dt, theta, theta_dot, tau = 1e-3, theta0.copy(), np.zeros(3), None
    history = []
    for k in range(200):
        t = k * dt
        est.update(t, theta, theta_dot, tau)
        history.append(est.mass_kg)
        theta_d = theta0 + 0.02 * np.sin(2 * np.pi * 1.5 * t + np.arange(3))
        tau = nominal.torques(theta, theta_dot, np.zeros(3)) \
            - 3000.0 * (theta - theta_d) - 150.0 * theta_dot
        m_d, h_d = plant.drive_dynamics(theta, theta_dot)
        theta_dot = theta_dot + dt * np.linalg.solve(m_d, tau - h_d)  # semi-implicit Euler, torque held
        theta = theta + dt * theta_dot
    history = np.array(history)
    assert abs(history[150:].mean() - m_true) < 0.01 * m_true
    assert np.all(history >= 0.0) and np.all(history <= est.mass_range_kg[1])


def test_projection_and_loaded_model():
    cfg = default_config()
    nominal = RigidModel(cfg.with_load(0.0))
    est = PayloadEstimator(StatePrediction(nominal, PayloadRegressor(cfg)), mass_range_kg=(0.0, 5.0), initial_mass_kg=50.0)
    assert est.mass_kg == 5.0
    theta1 = Kinematics(cfg).inverse(np.array([0.0, 0.0, -0.7]))[:, 0]
    loaded = LoadedModel(nominal, PayloadRegressor(cfg), est)
    heavy = RigidModel(cfg.with_load(5.0 / cfg.total_link_mass_kg))
    np.testing.assert_allclose(loaded.torques(theta1, np.zeros(3), np.ones(3)),
                               heavy.torques(theta1, np.zeros(3), np.ones(3)), rtol=1e-9)
    np.testing.assert_allclose(loaded.mass_matrix(theta1), heavy.mass_matrix(theta1), rtol=1e-9)
    with pytest.raises(FlexrobotError, match="mass range"):
        PayloadEstimator(StatePrediction(nominal, PayloadRegressor(cfg)), mass_range_kg=(3.0, 1.0))


@pytest.mark.slow
def test_identified_mass_settles_and_stays_with_noisy_encoders():
    """As above with the defaults of asmnn-plus (2 Hz filter) and the encoders' noise (5 urad, rate by backward
    difference through the 200 Hz filter, as flexrobot.sensors): the estimate settles on the true mass and its
    jitter stays small, so m_hat Y adds no high-frequency torque (measured in the closed loop: 0.003 kg RMS). The
    filter is what removes the bias of the noisy acceleration in the regressor (errors in variables)."""
    cfg = default_config()
    m_true = 3.0 * cfg.total_link_mass_kg
    plant = RigidModel(cfg.with_load(3.0))
    nominal = RigidModel(cfg.with_load(0.0))
    regressor = PayloadRegressor(cfg)
    theta0 = Kinematics(cfg).inverse(np.array([0.0, 0.0, -0.7]))[:, 0]
    est = PayloadEstimator(StatePrediction(nominal, regressor))
    rng = np.random.default_rng(1)
    dt, theta, theta_dot, tau = 1e-3, theta0.copy(), np.zeros(3), None
    a = dt / (dt + 1.0 / (2 * np.pi * 200.0))
    last, rate, history = None, np.zeros(3), []
    for k in range(600):
        t = k * dt
        measured = theta + 5e-6 * rng.standard_normal(3)
        rate = theta_dot.copy() if last is None else (1 - a) * rate + a * (measured - last) / dt
        last = measured
        est.update(t, measured, rate, tau)
        history.append(est.mass_kg)
        theta_d = theta0 + 0.02 * np.sin(2 * np.pi * 1.5 * t + np.arange(3))
        tau = nominal.torques(measured, rate, np.zeros(3)) - 3000.0 * (measured - theta_d) - 150.0 * rate
        m_d, h_d = plant.drive_dynamics(theta, theta_dot)
        theta_dot = theta_dot + dt * np.linalg.solve(m_d, tau - h_d)
        theta = theta + dt * theta_dot
    tail = np.array(history[400:])
    assert abs(tail.mean() - m_true) < 0.01 * m_true  # measured 0.14 %; unfiltered (500 Hz): 6.9 kg off
    assert np.std(np.diff(tail)) < 0.005  # kg per control period (measured 0.0018)
