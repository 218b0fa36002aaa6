"""The quasi-static deflection compensation on a small robot (one beam element per link): the held equilibrium
satisfies the flexible robot's equations with the rigid motion's d'Alembert loads (checked with the model's own
M, F, Phi, Phi_q, not the solver's), the grid holds those equilibria at both masses, the offsets interpolate
them in time (splines: their rates are the angles' derivatives) and linearly in the mass, the reference carries
them at the payload read at each call."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control import Reference
from flexrobot.control.deflection import CompensatedReference, DeflectionCompensation, platform_held_equilibrium
from flexrobot.errors import FlexrobotError, SimulationError
from flexrobot.kinematics import Kinematics
from flexrobot.system import RobotModel
from flexrobot.trajectories import paper_circle

REF_KG = 20.0


@pytest.fixture(scope="module")
def small():
    cfg = default_config().with_fem(elements=1)
    return cfg, Kinematics(cfg), paper_circle()


@pytest.fixture(scope="module")
def compensation(small):
    cfg, _, traj = small
    return DeflectionCompensation(cfg, traj, 0.05, reference_mass_kg=REF_KG, grid_s=0.025)


def _rigid_motion(model, kin, traj, t):
    p, p_dot, p_ddot = (np.asarray(x, float) for x in traj.state(t))
    theta, theta_dot, theta_ddot = kin.joint_trajectory(p, p_dot, p_ddot)
    return (p, theta, model.rigid_coordinates(theta, p), model.rigid_coordinates(theta_dot, p_dot),
            model.rigid_coordinates(theta_ddot, p_ddot))


def test_held_equilibrium_satisfies_the_equations_of_motion_with_the_rigid_motions_inertia(small):
    """F(q, v_r) - M(q) a_r + B tau - Phi_q^T lambda = 0, Phi(q) = 0, q_P = P_d, at a moving point of the
    paper circle (its start: velocity 0.3 m/s, centripetal acceleration), with a payload."""
    cfg, kin, traj = small
    model = RobotModel.from_config(cfg.with_load(REF_KG / cfg.total_link_mass_kg))
    p, theta, rigid, v, a = _rigid_motion(model, kin, traj, 0.025)
    assert np.abs(a).max() > 0.1  # the motion's accelerations load the links
    q, tau, lam = platform_held_equilibrium(model, p, rigid, v, a)
    mass, force = model.mass_matrix_and_forces(q, v)
    r = model.constraint_jacobian(q).T @ lam - force + mass @ a
    r[model.drive_indices] -= tau
    assert np.abs(r).max() < 1e-8 * np.abs(force).max()
    assert np.abs(model.constraints(q)).max() < 1e-12
    np.testing.assert_allclose(q[model.platform_slice], p, rtol=0, atol=1e-14)
    assert np.abs(q - rigid).max() > 1e-6  # the links bent
    # without the rigid motion: the static equilibrium (gravity and payload only), other torques
    q0, tau0, _ = platform_held_equilibrium(model, p, rigid)
    mass, force = model.mass_matrix_and_forces(q0, np.zeros(model.n_coordinates))
    assert np.abs(tau - tau0).max() > 0.1  # N m: the inertia forces matter at this speed
    with pytest.raises(SimulationError, match="did not converge"):
        platform_held_equilibrium(model, p, rigid, v, a, max_iter=1)


def test_grid_holds_the_equilibria_at_both_masses_with_and_without_inertia(small, compensation):
    """Each node's offset is the cold-started equilibrium's drive angles minus the rigid IK's (the warm start
    changes the iterations, not the solution); without inertia the static ones."""
    cfg, kin, traj = small
    static = DeflectionCompensation(cfg, traj, 0.05, reference_mass_kg=REF_KG, grid_s=0.025, inertia=False)
    np.testing.assert_allclose(compensation.times_s, [0.0, 0.025, 0.05, 0.075], rtol=0, atol=1e-15)
    for j, m in enumerate((0.0, REF_KG)):
        model = RobotModel.from_config(cfg.with_load(m / cfg.total_link_mass_kg))
        for k in (0, 3):
            t = compensation.times_s[k]
            p, theta, rigid, v, a = _rigid_motion(model, kin, traj, t)
            q, _, _ = platform_held_equilibrium(model, p, rigid, v, a)
            np.testing.assert_allclose(compensation.offsets_rad[j, k], q[model.drive_indices] - theta[:, 0],
                                       rtol=0, atol=1e-10)
            q, _, _ = platform_held_equilibrium(model, p, rigid)
            np.testing.assert_allclose(static.offsets_rad[j, k], q[model.drive_indices] - theta[:, 0],
                                       rtol=0, atol=1e-10)
    assert np.abs(compensation.offsets_rad - static.offsets_rad).max() > 1e-6
    assert np.abs(compensation.offsets_rad[1] - compensation.offsets_rad[0]).max() > 1e-4  # 20 kg sag more


def test_offsets_interpolate_the_grid_in_time_and_linearly_in_the_mass(compensation):
    c = compensation
    for k, t in enumerate(c.times_s):
        for j, m in enumerate((0.0, REF_KG)):
            np.testing.assert_allclose(c.offset(t, m)[0], c.offsets_rad[j, k], rtol=0, atol=1e-15)
    t = 0.037
    o0, o1 = c.offset(t, 0.0), c.offset(t, REF_KG)
    for w in (0.25, 1.5):  # inside and beyond the two masses
        for d in range(3):
            np.testing.assert_allclose(c.offset(t, w * REF_KG)[d], (1 - w) * o0[d] + w * o1[d], rtol=1e-12,
                                       atol=1e-18)
    h = 1e-6  # the rates are the angles' derivatives (the splines')
    for m in (0.0, 7.0):
        up, down = c.offset(t + h, m), c.offset(t - h, m)
        np.testing.assert_allclose(c.offset(t, m)[1], (up[0] - down[0]) / (2 * h), rtol=1e-5, atol=1e-12)
        np.testing.assert_allclose(c.offset(t, m)[2], (up[1] - down[1]) / (2 * h), rtol=1e-4, atol=1e-10)
    assert np.abs(c.offset(t, 7.0)[1]).max() > 1e-6
    # outside [0, t_end]: the end values held, no rate or acceleration
    for t_out, k in ((0.2, -1), (-0.1, 0)):
        angle, rate, acc = c.offset(t_out, REF_KG)
        np.testing.assert_allclose(angle, c.offsets_rad[1, k], rtol=0, atol=1e-15)
        np.testing.assert_array_equal(rate, 0.0)
        np.testing.assert_array_equal(acc, 0.0)
    assert c.t_end_s == pytest.approx(0.075)
    assert np.abs(c.offset(c.t_end_s, 0.0)[1]).max() > 0.0  # at t_end itself still the spline's rate
    start = c.offset(0.0, 7.0)  # and at t = 0 (the start is inside the grid)
    np.testing.assert_allclose(start[1], (c.offset(h, 7.0)[0] - start[0]) / h, rtol=1e-4, atol=1e-12)
    assert np.abs(start[1]).max() > 1e-6


def test_grid_has_at_least_four_nodes_and_covers_the_end(small):
    cfg, _, traj = small
    short = DeflectionCompensation(cfg, traj, 0.001, reference_mass_kg=REF_KG, grid_s=0.01, inertia=False)
    np.testing.assert_allclose(short.times_s, [0.0, 0.01, 0.02, 0.03], atol=1e-15)
    longer = DeflectionCompensation(cfg, traj, 0.041, reference_mass_kg=REF_KG, grid_s=0.01, inertia=False)
    assert len(longer.times_s) == 6 and longer.times_s[-1] >= 0.041


def test_bad_compensation_parameters_are_refused(small):
    cfg, _, traj = small
    for mass in (0.0, -1.0, np.nan, np.inf):
        with pytest.raises(FlexrobotError, match="reference mass"):
            DeflectionCompensation(cfg, traj, 0.05, reference_mass_kg=mass)
    for grid in (0.0, -0.01, np.nan, np.inf):
        with pytest.raises(FlexrobotError, match="grid step"):
            DeflectionCompensation(cfg, traj, 0.05, grid_s=grid)


def test_compensated_reference_adds_the_offsets_at_the_payload_read_now(small, compensation):
    cfg, kin, traj = small
    base = Reference(kin, traj)
    payload = {"kg": 5.0}
    ref = CompensatedReference(base, compensation, lambda: payload["kg"])
    for t in (0.0, 0.03, 0.3):
        for got, b, o in zip(ref.joint(t), base.joint(t), compensation.offset(t, 5.0)):
            np.testing.assert_allclose(got, b + o, rtol=1e-14, atol=1e-15)
    payload["kg"] = 15.0
    np.testing.assert_allclose(ref.joint(0.03)[0], base.joint(0.03)[0] + compensation.offset(0.03, 15.0)[0],
                               rtol=1e-14)
    for got, b, o in zip(ref.joint(-0.01), base.joint(-0.01), compensation.offset(-0.01, 15.0)):  # before t = 0
        np.testing.assert_allclose(got, b + o, rtol=1e-14, atol=1e-15)
    assert ref.kinematics is base.kinematics and ref.trajectory is base.trajectory
    np.testing.assert_array_equal(ref.task(0.02)[0], base.task(0.02)[0])
    np.testing.assert_array_equal(ref.drive_jacobian(0.02), base.drive_jacobian(0.02))
    # with a ramp: w(u) = 3u^2 - 2u^3 times the offsets (and the product rule for the rates)
    ramped = CompensatedReference(base, compensation, lambda: payload["kg"], ramp_s=0.04)
    t, u = 0.01, 0.25
    w, w1, w2 = 3 * u**2 - 2 * u**3, (6 * u - 6 * u**2) / 0.04, (6 - 12 * u) / 0.04**2
    o, o1, o2 = compensation.offset(t, 15.0)
    want = (w * o, w1 * o + w * o1, w2 * o + 2 * w1 * o1 + w * o2)
    for got, b, x in zip(ramped.joint(t), base.joint(t), want):
        np.testing.assert_allclose(got - b, x, rtol=1e-12, atol=1e-16)
    np.testing.assert_allclose(ramped.joint(0.0)[0], base.joint(0.0)[0], atol=1e-15)  # no offset at t = 0
    np.testing.assert_allclose(ramped.joint(0.04)[0], ref.joint(0.04)[0], rtol=1e-14)  # full at the ramp's end
    for bad in (-0.1, np.inf, np.nan):
        with pytest.raises(FlexrobotError, match="ramp"):
            CompensatedReference(base, compensation, lambda: 1.0, ramp_s=bad)
