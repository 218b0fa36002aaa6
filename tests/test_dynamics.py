"""Validation of the robot's dynamics: constraints, consistency of inverse and forward dynamics, energy,
modal reduction and mesh convergence (issue 2)."""

import dataclasses

import numpy as np
import pytest

from flexrobot.config import DampingConfig, default_config
from flexrobot.dynamics import PrescribedDriveRun, RobotPlant, RunOptions, linearized_modes
from flexrobot.errors import SimulationError, WorkspaceError
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.trajectories import CircleTrajectory, smooth_circle

CFG = default_config()


@pytest.fixture(scope="module")
def flexible_circle():
    """The default flexible robot (4 elements, full FE) on the 3.5 s smooth-start circle."""
    return PrescribedDriveRun(CFG, smooth_circle(), 3.5).run()


def test_constraint_error_is_earned_by_newton_not_by_its_stopping_rule(flexible_circle):
    """The stopping rule only demands max |Phi| <= 10 tol at the iterate before the last correction; the
    closure after it is what the Newton iteration earns. With a loose tol = 1e-6 (the rule accepts 1e-5 m)
    a correct iteration still closes the loop to 8.0e-10 m over 0.5 s on an Intel Xeon, 1.63e-9 m on an AMD EPYC
    (the factorisation's reuse follows the rounding; a half-step on the closure, say, would not); at the default
    tol = 1e-10 it is at round-off, 1.2e-13 m over 3.5 s. The bounds are ~2x these (the larger)."""
    assert flexible_circle.extra["constraint_error_m"].max() < 3e-13
    assert len(flexible_circle.t_s) == 3501
    loose = PrescribedDriveRun(CFG, smooth_circle(), 0.5, options=RunOptions(newton_tol=1e-6)).run()
    assert loose.extra["constraint_error_m"].max() < 3.3e-9


def test_torques_in_the_spec_range_and_elastic_deviation_small(flexible_circle):
    tau = flexible_circle.tau_Nm
    assert np.all(tau[0] > -14.5) and np.all(tau[0] < -10.0)  # SPEC: about -14 to -10 N m at rest
    assert np.all(tau < 0)
    # unloaded, the elastic deviation is some hundredths of a mm: observed 0.0184 / 0.0143 / 0.0142 mm (X/Y/Z).
    # It scales as 1/E: the window (0.7-1.4 x) refuses a doubled or a halved stiffness.
    dev = np.abs(flexible_circle.deviation_mm).max(axis=0)
    np.testing.assert_allclose(dev, [0.0184, 0.0143, 0.0142], rtol=0.3)


def test_rigid_multipliers_equal_virtual_work_torques():
    cfg = CFG.with_load(3)
    res = PrescribedDriveRun(cfg, smooth_circle(), 1.0, rigid=True).run()
    tau_vw = RigidModel(cfg).feedforward(smooth_circle(), res.t_s)
    rms = np.sqrt(np.mean(res.tau_Nm**2, axis=0))
    assert np.all(np.abs(res.tau_Nm - tau_vw).max(axis=0) < 1e-5 * rms)


def test_rigid_forward_dynamics_with_inverse_dynamics_torques_returns_the_trajectory():
    tr = smooth_circle()
    rigid = RigidModel(CFG)
    plant = RobotPlant(CFG, tr.position(0.0), rigid=True)
    times = np.arange(1, 3501) * 1e-3  # each step's end t_k, where a callable torque is evaluated
    tau = rigid.torques_task_batch(*tr.states(times))
    worst = 0.0
    for k, t in enumerate(times):
        plant.advance(t, tau[k])
        worst = max(worst, np.abs(plant.measure().platform_m - tr.position(plant.t)).max())
    assert worst < 1e-6


def test_falling_robot_conserves_energy():
    """Gravity, no damping, drives free: the robot falls; T + V_g + V_strain is conserved to O(h^2)."""
    cfg = dataclasses.replace(CFG, damping=DampingConfig(0.0, 0.0))
    drift = []
    for h in (1e-3, 5e-4):
        plant = RobotPlant(cfg, [0.1, 0.0, -0.7], options=RunOptions(step_s=h, rho_inf=1.0))
        e0 = plant.energy()["total_J"]
        errors, kinetic = [], 0.0
        for k in range(1, 21):
            plant.advance(k * 0.025, np.zeros(3))
            e = plant.energy()
            errors.append(abs(e["total_J"] - e0))
            kinetic = max(kinetic, e["kinetic_J"])
        drift.append(max(errors))
    assert kinetic > 10.0  # it really fell (J)
    assert drift[1] < 1e-3 * kinetic  # 0.05 % of the energy exchanged at h = 0.5 ms
    assert 3.5 < drift[0] / drift[1] < 4.5  # second order


def _max_deviation(cfg, t_end=0.6):
    return np.abs(PrescribedDriveRun(cfg, smooth_circle(), t_end).run().deviation_mm).max(axis=0)


def test_modal_reduction_reproduces_full_fe_deviation():
    cfg = CFG.with_load(3)
    full = _max_deviation(cfg)
    reduced = _max_deviation(cfg.with_fem(modes=4))
    assert np.all(np.abs(reduced - full) < 0.01 * full.max())


def test_mesh_convergence_of_the_platform_deviation():
    cfg = CFG.with_load(3)
    dev = [_max_deviation(cfg.with_fem(elements=n)) for n in (2, 4, 8)]
    d24, d48 = np.abs(dev[1] - dev[0]).max(), np.abs(dev[2] - dev[1]).max()
    assert d48 < d24 or d48 < 1e-4 * dev[2].max()
    assert d48 < 0.01 * dev[2].max()


def test_static_sag_and_robot_frequencies_against_the_spec():
    """SPEC section 2-4 sanity figures: sag a few tenths of mm and ~12 Hz at 5x payload, ~43 Hz unloaded."""
    for load, f_ref in ((0, 43.0), (5, 12.0)):
        run = PrescribedDriveRun(CFG.with_load(load), smooth_circle(), 0.01)
        s = run.initial_state()
        sag = np.linalg.norm(s.q[run.model.platform_slice] - smooth_circle().position(0.0)) * 1e3
        f = linearized_modes(run.system, s.q, s.lam)
        assert f[0] == pytest.approx(f_ref, rel=0.05)
        if load == 5:
            assert 0.1 < sag < 0.9


def test_static_equilibrium_of_soft_links_by_full_newton():
    """Links of 30000 kg/m^3 at their 1.5 kg (a thinner, softer section): the constant-matrix iteration diverges
    (the load stiffness it leaves out), the full-Newton fallback finds the equilibrium: the static residual
    F - Phi_q^T lambda and Phi vanish there (observed 6.8e-13 N and 1.6e-16 m: Newton's quadratic end)."""
    from flexrobot.dynamics import _static_newton, static_equilibrium

    heavy = dataclasses.replace(CFG, driven_link=dataclasses.replace(CFG.driven_link, density_kg_m3=30000.0))
    run = PrescribedDriveRun(heavy, smooth_circle(), 0.003)
    q0 = run.model.rigid_coordinates(run.kin.inverse(smooth_circle().position(0.0)), smooth_circle().position(0.0))
    assert _static_newton(run.system, q0, 0.0, 1e-12, 100, full_tangent=False)[2].startswith("diverging")
    q, lam = static_equilibrium(run.system, q0)
    _, force = run.system.residual_parts(q, np.zeros_like(q), 0.0)
    assert np.abs(run.system.constraint_jacobian(q, 0.0).T @ lam - force).max() < 1e-9
    assert np.abs(run.system.constraints(q, 0.0)).max() < 1e-14


def test_unreachable_trajectory_is_refused_before_simulating():
    with pytest.raises(WorkspaceError, match=r"trajectory at t = .* s: chain"):
        PrescribedDriveRun(CFG, CircleTrajectory(radius_m=0.6), 1.0)


def test_divergence_keeps_the_results_so_far():
    plant = RobotPlant(CFG, [0.1, 0.0, -0.7], rigid=True)
    with pytest.raises(SimulationError, match=r"t = [0-9.]+ s"):
        plant.advance(1.0, np.array([5e4, -5e4, 5e4]))  # absurd torques fling the robot into a singularity
    run = PrescribedDriveRun(CFG, smooth_circle(), 0.2, options=RunOptions(newton_max_iter=1))
    with pytest.raises(SimulationError, match="Newton did not converge") as info:
        run.run()
    assert info.value.partial is not None and len(info.value.partial.t_s) >= 1


def test_tip_deflection_components_are_the_drawn_tip_minus_the_rigid_tip():
    """elastic_outputs' global X/Y/Z tip deflection = the deformed tip of the drawing (shape functions at the
    tip, rotated by the link frame) minus the undeformed tip B; the platform angles are q's Cardan angles."""
    from flexrobot.animation import robot_geometry
    from flexrobot.chain import chains_from_config
    from flexrobot.config import default_config
    from flexrobot.dynamics import RobotPlant, elastic_outputs

    cfg = default_config().with_load(3.0)
    plant = RobotPlant(cfg, np.array([0.1, 0.0, -0.7]))
    plant.advance(0.02, plant.holding_torques + np.array([5.0, -3.0, 2.0]))
    q = plant.snapshot()
    chains = chains_from_config(cfg)
    out = elastic_outputs(plant.model, chains, q)
    geo = robot_geometry(plant.model, q)
    nc = plant.model.n_chain
    for i, chain in enumerate(chains):
        rigid_tip = chain.joint_points(q[i * nc:i * nc + 3])[3]
        drawn = geo["chains"][i]["driven"][-1] - rigid_tip
        got = np.array([out[f"tip_deflection{i + 1}_{a}_m"] for a in "xyz"])
        assert np.linalg.norm(drawn) > 1e-5
        np.testing.assert_allclose(got, drawn, atol=1e-12 + 1e-9 * np.linalg.norm(drawn))
    np.testing.assert_array_equal([out[f"platform_alpha{j}_rad"] for j in (1, 2, 3)], q[plant.model.rotation_slice])
