"""The assembled system: equations consistent with its energies (Lagrange), constraint Jacobian exact."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.kinematics import Kinematics
from flexrobot.system import RobotModel


def _state(model, cfg, seed, spread=1e-2):
    rng = np.random.default_rng(seed)
    p = np.array([0.05, 0.03, -0.7])
    q = model.rigid_coordinates(Kinematics(cfg).inverse(p), p) + spread * rng.normal(size=model.n_coordinates)
    return q, rng.normal(size=model.n_coordinates), rng.normal(size=model.n_coordinates)


@pytest.mark.parametrize("rigid,modes", [(True, 0), (False, 0), (False, 2)])
def test_equations_are_lagrange_equations_of_the_energies(rigid, modes):
    """M q_ddot - F equals d/dt(dT/dq_dot) - dT/dq + dV/dq by finite differences of T and V (paper Eq. 7)."""
    cfg = default_config().with_load(3).with_fem(elements=2, modes=modes)
    model = RobotModel.from_config(cfg, rigid=rigid)
    q, v, acc = _state(model, cfg, 0)
    n = len(q)
    eye = np.eye(n)

    def kinetic(qq, vv):
        return model.energy(qq, vv)["kinetic_J"]

    def potential(qq):
        e = model.energy(qq, np.zeros(n))
        return e["gravity_J"] + e["strain_J"]

    eps = 1e-6

    def dt_dv(qq, vv):
        return np.array([(kinetic(qq, vv + eps * e) - kinetic(qq, vv - eps * e)) / (2 * eps) for e in eye])

    h = 1e-5
    ddt = (dt_dv(q + h * v + 0.5 * h * h * acc, v + h * acc) - dt_dv(q - h * v + 0.5 * h * h * acc, v - h * acc)) / (2 * h)
    dt_dq = np.array([(kinetic(q + eps * e, v) - kinetic(q - eps * e, v)) / (2 * eps) for e in eye])
    dv_dq = np.array([(potential(q + eps * e) - potential(q - eps * e)) / (2 * eps) for e in eye])
    mass, force = model.mass_matrix_and_forces(q, v)
    for s in model.elastic_slices():  # Rayleigh damping is not in T or V
        force[s] += model.link.damping @ v[s]
    lagrange = ddt - dt_dq + dv_dq
    assert np.allclose(mass @ acc - force, lagrange, rtol=1e-6, atol=1e-5 * np.abs(lagrange).max())
    assert np.allclose(mass, mass.T, atol=1e-12 * np.abs(mass).max())
    assert np.linalg.eigvalsh(mass).min() > 0


@pytest.mark.parametrize("rigid", [True, False])
def test_constraint_jacobian_against_finite_differences(rigid):
    cfg = default_config()
    model = RobotModel.from_config(cfg, rigid=rigid)
    q, _, _ = _state(model, cfg, 1)
    eps = 1e-6
    fd = np.column_stack([(model.constraints(q + eps * e) - model.constraints(q - eps * e)) / (2 * eps)
                          for e in np.eye(len(q))])
    assert np.allclose(model.constraint_jacobian(q), fd, atol=1e-9)


def test_rigid_ik_configuration_satisfies_the_closure():
    cfg = default_config()
    model = RobotModel.from_config(cfg)
    p = np.array([-0.08, 0.02, -0.66])
    q = model.rigid_coordinates(Kinematics(cfg).inverse(p), p)
    assert np.abs(model.constraints(q)).max() < 1e-14
    # the closure blocks the platform's rotation: with drives locked the Jacobian has full rank
    jac = np.vstack([model.constraint_jacobian(q)[:, [i for i in range(model.n_coordinates)]]])
    rigid = RobotModel.from_config(cfg, rigid=True)
    qr = rigid.rigid_coordinates(Kinematics(cfg).inverse(p), p)
    jr = rigid.constraint_jacobian(qr)
    drives = np.zeros((3, rigid.n_coordinates))
    drives[np.arange(3), rigid.drive_indices] = 1.0
    assert np.linalg.matrix_rank(np.vstack((jr, drives))) == rigid.n_coordinates
    assert np.linalg.matrix_rank(jac) == model.n_closure


@pytest.mark.parametrize("rigid,modes", [(True, 0), (False, 0), (False, 2)])
def test_a_reused_workspace_gives_what_a_new_one_gives(rigid, modes):
    """The kernel writes every entry of M, F, Phi, Phi_q it owns on each call (the compiled step loop reuses one
    workspace for every iteration): evaluated at q1, v1 and then at q2, v2 into the same RobotData, it holds
    exactly what a new workspace holds at q2, v2 (bit for bit: the same operations)."""
    cfg = default_config().with_load(3).with_fem(elements=2, modes=modes)
    model = RobotModel.from_config(cfg, rigid=rigid)
    n = model.n_coordinates
    rng = np.random.default_rng(11)
    p = np.array([0.05, 0.03, -0.7])
    q0 = model.rigid_coordinates(Kinematics(cfg).inverse(p), p)
    (q1, v1), (q2, v2) = [(q0 + 1e-2 * rng.normal(size=n), rng.normal(size=n)) for _ in range(2)]
    reused = model.evaluate(q1, v1, tau=np.array([1.0, -2.0, 3.0]))
    model.evaluate(q2, v2, out=reused)
    fresh = model.evaluate(q2, v2)
    for name in ("mass", "force", "phi", "phi_q"):
        assert np.array_equal(getattr(reused, name), getattr(fresh, name)), name


@pytest.mark.parametrize("modes", [0, 2])
def test_a_reused_tangent_gives_what_a_new_one_gives(modes):
    """K_t(q) written twice into the same matrix (as the step loop refactorises into one workspace) equals K_t(q2)
    written into zeros: every entry of each elastic block is rewritten, the geometric stiffness K_g(eta) added
    to the link's K on a zeroed block (with Craig-Bampton modes the reduced K is block-diagonal, K_g dense)."""
    cfg = default_config().with_load(3).with_fem(elements=2, modes=modes)
    model = RobotModel.from_config(cfg)
    n = model.n_coordinates
    rng = np.random.default_rng(12)
    q1, q2 = 1e-2 * rng.normal(size=n), 1e-2 * rng.normal(size=n)
    reused = model.tangent_stiffness_into(q1, np.zeros((n, n)))
    model.tangent_stiffness_into(q2, reused)
    assert np.array_equal(reused, model.tangent_stiffness_into(q2, np.zeros((n, n))))


def test_interleaved_models_each_get_their_own_matrices():
    """Two models (platform disks of 8 and 16 cm: other platform inertia) evaluated in turn: each call gives what
    that model gave alone (the kernel carries nothing from one call to the next in its scratch arrays)."""
    from dataclasses import replace

    cfg = default_config()
    p = np.array([0.05, 0.03, -0.7])
    wide = replace(cfg, platform=replace(cfg.platform, disk_radius_m=0.16))
    models = [RobotModel.from_config(c, rigid=True) for c in (wide, cfg)]
    q = models[0].rigid_coordinates(Kinematics(cfg).inverse(p), p)
    v = np.random.default_rng(4).normal(size=q.shape[0])
    first = [m.mass_matrix_and_forces(q, v) for m in models]
    assert not np.allclose(first[0][0], first[1][0])  # the platform blocks differ
    again = [m.mass_matrix_and_forces(q, v) for m in models[::-1]][::-1]
    for (m1, f1), (m2, f2) in zip(first, again):
        assert np.array_equal(m1, m2) and np.array_equal(f1, f2)


def test_the_intermediate_link_is_a_uniform_rod_about_its_joint():
    """M's theta_2 diagonal of a chain is the intermediate link's moment of inertia about its joint C, m2 l2^2 / 3
    (a uniform rod), plus the driven link's share, a quadratic in its mass m3 (its body linear, its sections'
    rotary inertia ~m3 r^2 with r^2 ~ m3): extrapolated to a massless driven link from 1, 2 and 3 g."""
    from dataclasses import replace

    cfg = default_config()
    p = np.array([0.05, 0.03, -0.7])
    diagonal = []
    for m3 in (1e-3, 2e-3, 3e-3):
        c = replace(cfg, driven_link=replace(cfg.driven_link, mass_kg=m3))
        model = RobotModel.from_config(c, rigid=True)
        q = model.rigid_coordinates(Kinematics(c).inverse(p), p)
        diagonal.append(model.mass_matrix_and_forces(q, np.zeros_like(q))[0][1, 1])
    link = cfg.intermediate_link
    massless = 3.0 * diagonal[0] - 3.0 * diagonal[1] + diagonal[2]
    assert massless == pytest.approx(link.mass_kg * link.length_m ** 2 / 3.0, rel=1e-9)


def test_the_constraints_that_come_with_the_dynamics_are_the_constraints():
    """mass_matrix_and_forces also keeps Phi, Phi_q at q (one kernel pass): asked next at that q, they are what a
    model that computed only them gives."""
    cfg = default_config()
    rng = np.random.default_rng(8)
    model, other = RobotModel.from_config(cfg), RobotModel.from_config(cfg)
    p = np.array([0.05, 0.03, -0.7])
    q = model.rigid_coordinates(Kinematics(cfg).inverse(p), p) + 1e-3 * rng.normal(size=model.n_coordinates)
    model.mass_matrix_and_forces(q, np.zeros_like(q))
    assert np.abs(other.constraints(q)).max() > 1e-5  # off the closure: Phi is not zero
    assert np.array_equal(model.constraints(q), other.constraints(q))
    assert np.array_equal(model.constraint_jacobian(q), other.constraint_jacobian(q))
