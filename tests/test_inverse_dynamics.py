"""Batch forms of the nominal (rigid) model and of the reference: the same numbers as one sample at a time."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control.base import Reference
from flexrobot.errors import WorkspaceError
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.kinematics import Kinematics
from flexrobot.trajectories import CircleTrajectory, smooth_circle

CFG = default_config().with_load(3)


@pytest.fixture(scope="module")
def samples():
    """Drive states along the circle with perturbed rates and accelerations (not a consistent motion)."""
    kin, tr = Kinematics(CFG), smooth_circle()
    t = np.linspace(0.0, 3.5, 60)
    st = [tr.state(x) for x in t]
    p, pd, pdd = (np.array([s[j] for s in st]) for j in range(3))
    th, thd, thdd = kin.joint_states(p, pd, pdd)
    rng = np.random.default_rng(1)
    return (th[:, :, 0], thd[:, :, 0] + rng.normal(0.0, 0.3, (60, 3)), thdd[:, :, 0] + rng.normal(0.0, 3.0, (60, 3)),
            (p, pd, pdd))


def test_batch_torques_and_inertia_equal_the_per_sample_model(samples):
    th, thd, thdd, _ = samples
    model = RigidModel(CFG)
    tau = np.array([model.torques(a, b, c) for a, b, c in zip(th, thd, thdd)])
    inertia = np.array([RigidModel(CFG).mass_matrix(a) for a in th])
    tau_b, inertia_b = model.torques_batch(th, thd, thdd), model.mass_matrix_batch(th)
    assert np.abs(tau_b - tau).max() < 1e-12 * np.abs(tau).max()
    assert np.abs(inertia_b - inertia).max() < 1e-12 * np.abs(inertia).max()
    assert np.abs(tau).max() > 1.0  # N m: not trivially zero


def test_batch_feedforward_equals_the_per_sample_task_torques(samples):
    model = RigidModel(CFG)
    p, pd, pdd = samples[3]
    tau = np.array([model.torques_task(a, b, c) for a, b, c in zip(p, pd, pdd)])
    assert np.abs(model.torques_task_batch(p, pd, pdd) - tau).max() < 1e-12 * np.abs(tau).max()
    times = [0.0, 1.2, 3.1]
    per_sample = [model.torques_task(*smooth_circle().state(t)) for t in times]
    np.testing.assert_allclose(model.feedforward(smooth_circle(), times), per_sample, rtol=0,
                               atol=1e-12 * np.abs(tau).max())


def test_batch_forward_kinematics_inverts_the_inverse_kinematics(samples):
    th, _, _, (p, _, _) = samples
    np.testing.assert_allclose(RigidModel(CFG).platform_positions(th), p, rtol=0, atol=1e-12)


def test_reference_tabulation_gives_the_per_instant_values():
    kin, tr = Kinematics(CFG), smooth_circle()
    times = np.arange(0, 400) * 1e-3
    live, table = Reference(kin, tr), Reference(kin, tr)
    table.tabulate(times)
    for t in times[::37]:
        for a, b in zip(live.joint(t) + live.task(t), table.joint(t) + table.task(t)):
            np.testing.assert_allclose(b, a, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(table.drive_jacobian(t), live.drive_jacobian(t), rtol=1e-13)
    assert table._state.cache_info().currsize == 0  # all served from the table
    with pytest.raises(WorkspaceError, match=r"chain \d at P="):
        Reference(kin, CircleTrajectory(radius_m=0.6)).tabulate(np.arange(0, 1001) * 1e-3)


def test_batch_feedforward_table_and_pretraining_targets_equal_the_per_sample_ones():
    from types import SimpleNamespace

    from flexrobot.control.asmnn import pretraining_samples
    from flexrobot.control.feedforward import Tau0Table

    kin, tr = Kinematics(CFG), smooth_circle()
    model = RigidModel(CFG)
    per_sample = SimpleNamespace(torques=model.torques, mass_matrix=model.mass_matrix)  # no batch methods
    batch_table, node_table = Tau0Table(Reference(kin, tr), model), Tau0Table(Reference(kin, tr), per_sample)
    batch_table.precompute(0.05)
    node_table.precompute(0.05)
    for t in np.arange(0, 51) * 1e-3:
        np.testing.assert_allclose(batch_table(t), node_table(t), rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(batch_table.inertia(t), node_table.inertia(t), rtol=1e-12, atol=1e-14)
    rng = np.random.default_rng(2)
    ref = Reference(kin, tr)
    log = [{"t_s": t, "x": np.zeros((3, 5)), "tau_Nm": rng.normal(0.0, 5.0, 3),
            "theta1_rad": ref.joint(t)[0] + rng.normal(0.0, 1e-3, 3), "theta1_dot_rad_s": ref.joint(t)[1]}
           for t in np.arange(0, 40) * 1e-3]
    _, y_batch = pretraining_samples(log, model)
    _, y_single = pretraining_samples(log, per_sample)
    assert np.abs(y_batch - y_single).max() < 1e-12 * np.abs(y_single).max()


def _numpy_drive_dynamics(kin, model, theta1, theta1_dot):
    """The nominal model as it was computed before the compiled kernel (per sample, numpy and the Python
    kinematics): the reference of the test below, nowhere else."""
    p = kin.platform_position(theta1)
    theta = kin.inverse(p, check=False)
    a_inv = kin.chain_jacobians(theta)
    j_inv = np.linalg.inv(a_inv[:, 0, :])
    p_dot = j_inv @ theta1_dot
    theta_dot = np.einsum("ijk,k->ij", a_inv, p_dot)
    mass, force = model.mass_matrix_and_forces(model.rigid_coordinates(theta, p), model.rigid_coordinates(theta_dot, p_dot))
    m_x, h_x, b = model.platform.mass_kg * np.eye(3), -model.platform.mass_kg * model.gravity, np.zeros(3)
    for i, chain in enumerate(kin.chains):
        s = slice(i * model.n_chain, i * model.n_chain + 3)
        vp = chain.tip_velocity_product(theta[i], theta_dot[i])
        m_x = m_x + a_inv[i].T @ mass[s, s] @ a_inv[i]
        h_x = h_x + a_inv[i].T @ (-mass[s, s] @ (a_inv[i] @ vp) - force[s])
        b[i] = a_inv[i, 0] @ vp
    return j_inv.T @ m_x @ j_inv, j_inv.T @ (m_x @ (j_inv @ b) + h_x)


def test_compiled_nominal_model_equals_the_numpy_per_sample_computation(samples):
    th, thd, thdd, _ = samples
    model = RigidModel(CFG)
    for a, b, c in zip(th[::6], thd[::6], thdd[::6]):
        m_ref, h_ref = _numpy_drive_dynamics(model.kin, model.model, a, b)
        m_d, h_d = model.drive_dynamics(a, b)
        np.testing.assert_allclose(m_d, m_ref, rtol=0, atol=1e-12 * np.abs(m_ref).max())
        np.testing.assert_allclose(h_d, h_ref, rtol=0, atol=1e-12 * np.abs(h_ref).max())
        np.testing.assert_allclose(model.torques(a, b, c), m_ref @ c + h_ref, rtol=0, atol=1e-12 * np.abs(h_ref).max())


def test_compiled_nominal_model_names_an_unreachable_drive_state():
    model = RigidModel(CFG)
    with pytest.raises(WorkspaceError):
        model.torques(np.array([1.4, 1.4, 1.4]), np.zeros(3), np.zeros(3))
    with pytest.raises(WorkspaceError):
        model.torques_batch(np.array([[0.2, 0.3, 0.3], [1.4, 1.4, 1.4]]), np.zeros((2, 3)), np.zeros((2, 3)))
    theta = model.kin.inverse([0.1, 0.0, -0.7])[:, 0]  # and it recovers after a refused state
    np.testing.assert_allclose(model.platform_positions(theta[None])[0], [0.1, 0.0, -0.7], atol=1e-12)
    assert np.isfinite(model.torques(theta, np.zeros(3), np.zeros(3))).all()
