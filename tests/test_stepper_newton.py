"""The compiled step loop on a small robot (one beam element per link, 33 coordinates): fast enough for the
mutation runs of stepper.py with the JIT off.

Checked against things the stepper does not compute itself: the generic Python integrator
(:class:`GeneralizedAlpha`: the same discrete equations, fresh factors every step, another predictor and
stopping test), numpy's dense solve of the KKT system for the structured factorisation, the method's own
closed-form predictor, and the contracts of the module docstring (factors reused while Newton contracts,
refactorised when it does not or when the axial forces move, the failures named by their time, the state
left at the last converged step, the log on the grid t_k = k h).
"""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.dynamics import ConstrainedSystem, PrescribedDriveRun, consistent_state
from flexrobot.errors import SimulationError
from flexrobot.integrators import GeneralizedAlpha, IntegratorState, _lu_solve, kkt_matrix
from flexrobot.kinematics import Kinematics
from flexrobot.runs import Scenario
from flexrobot import stepper as stepper_module
from flexrobot.stepper import (REFACTOR_AFTER, Stepper, _factor_blocks, _factor_dense, _solve_blocks,
                               constraint_errors)
from flexrobot.system import RobotModel
from flexrobot.trajectories import smooth_circle

H = 1e-3
P0 = np.array([0.1, 0.0, -0.7])


def _small(load=3.0, stiffening=True):
    return default_config().with_load(load).with_fem(elements=1, geometric_stiffening=stiffening)


@pytest.fixture(scope="module")
def prescribed():
    run = PrescribedDriveRun(_small(), smooth_circle(), 0.03)
    return run, run.initial_state()


def _pair(run, tol=1e-12):
    return (GeneralizedAlpha(run.system, H, tol=tol),
            Stepper(run.model, H, tol=tol, drive_angles=run.drive.table[:, 0, :]))


@pytest.mark.parametrize("stiffening", [True, False])
def test_prescribed_steps_equal_the_python_integrator(stiffening):
    """25 steps of the smooth circle: q to 1e-11 m/rad, the drive torques (the last multipliers) to 1e-9 of
    their size (bounds of the Newton tolerance 1e-12 the two stop at; measured 2e-14 and 2e-11), the time on
    the grid."""
    run = PrescribedDriveRun(_small(stiffening=stiffening), smooth_circle(), 0.03)
    integ, stepper = _pair(run)
    s_py = run.initial_state()
    s_c = stepper.state_arrays(s_py)
    worst_q = worst_tau = 0.0
    for _ in range(25):
        s_py = integ.step(s_py)
        stepper.advance(s_c, 1)
        worst_q = max(worst_q, np.abs(s_py.q - s_c.q).max())
        worst_tau = max(worst_tau, np.abs(s_py.lam[-3:] - s_c.lam[-3:]).max())
        # the rates and accelerations of the same q (v = gamma' dq, acc = beta' dq in a step)
        for name, scale in (("v", stepper._coef[6]), ("acc", stepper._coef[5]), ("a", stepper._coef[5])):
            np.testing.assert_allclose(getattr(s_c, name), getattr(s_py, name), rtol=0, atol=1e-11 * scale)
    assert s_c.t == pytest.approx(25 * H, abs=1e-15)
    assert worst_q < 1e-11
    assert worst_tau < 1e-9 * np.abs(s_py.lam[-3:]).max()
    moved = np.abs(s_c.q[run.model.drive_indices] - run.initial_state().q[run.model.drive_indices]).max()
    assert moved > 1e-6  # the drives really moved (rad; measured 2.3e-6: the smooth circle starts at rest)


def _free_start(load=1.0):
    cfg = Scenario().plant_config(_small(load))
    model = RobotModel.from_config(cfg)
    kin = Kinematics(cfg)
    theta = kin.inverse(P0)
    q0 = model.rigid_coordinates(theta, P0)
    system = ConstrainedSystem(model)
    v, acc, lam = consistent_state(system, q0, np.zeros(model.n_coordinates), 0.0)
    return model, system, IntegratorState(t=0.0, q=q0, v=v, acc=acc, a=acc.copy(), lam=lam)


def _torques(k):
    """Drive torques (N m) of step k: a few N m about a constant, changing every step."""
    return np.array([-14.0, -11.0, -11.0]) + np.array([2.0, -1.5, 1.0]) * np.sin(0.7 * k) + 0.5 * (k % 3)


def test_free_drives_under_a_torque_table_equal_the_python_integrator():
    """Torque-driven (friction, payload): one torque row per step, 20 steps in one call, against the Python
    integrator with the same torque in each step's forces (q to 1e-11, the multipliers to 1e-8 of their size;
    measured 5e-13 and 1e-9)."""
    model, system, state = _free_start()
    table = np.array([_torques(k) for k in range(20)])
    integ = GeneralizedAlpha(system, H, tol=1e-12)
    stepper = Stepper(model, H, tol=1e-12)
    s_py, s_c = state, stepper.state_arrays(state)
    stepper.advance(s_c, 20, table)
    for k in range(20):
        s_py = integ.step(s_py, table[k])
    assert s_c.t == pytest.approx(0.02, abs=1e-15)
    np.testing.assert_allclose(s_c.q, s_py.q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(s_c.lam, s_py.lam, rtol=0, atol=1e-8 * np.abs(s_py.lam).max())
    assert np.abs(s_c.q - state.q).max() > 1e-6  # the torques moved the robot


def test_held_torque_is_every_row_of_the_table_and_none_is_zero():
    model, _, state = _free_start()
    tau = _torques(1)
    held, table = Stepper(model, H), Stepper(model, H)
    a, b = held.state_arrays(state), table.state_arrays(state)
    held.advance(a, 6, tau)
    table.advance(b, 6, np.tile(tau, (6, 1)))
    np.testing.assert_allclose(a.q, b.q, rtol=0, atol=1e-14)
    zero, zeros = Stepper(model, H), Stepper(model, H)
    c, d = zero.state_arrays(state), zeros.state_arrays(state)
    zero.advance(c, 6)
    zeros.advance(d, 6, np.zeros(3))
    np.testing.assert_allclose(c.q, d.q, rtol=0, atol=1e-14)
    assert np.abs(a.q - c.q).max() > 1e-6


def test_first_factorisation_is_at_the_constant_acceleration_predictor(prescribed):
    """The first Newton iterate is the predictor q_ddot_1 = q_ddot_0 of the method's formulas: the matrix
    factorised there carries C_t(q1, v1), K_t(q1) of the model."""
    run, s0 = prescribed
    stepper = Stepper(run.model, H, drive_angles=run.drive.table[:, 0, :])
    p = stepper.p
    a1 = (s0.acc - p.alpha_m * s0.a) / (1 - p.alpha_m)
    v1 = s0.v + H * (1 - p.gamma) * s0.a + H * p.gamma * a1
    q1 = s0.q + H * s0.v + H * H * (0.5 - p.beta) * s0.a + H * H * p.beta * a1
    stepper.advance(stepper.state_arrays(s0), 1)
    assert stepper.factorizations == 1
    k_t, c_t = run.model.tangent_stiffness_damping(q1, v1)
    np.testing.assert_allclose(stepper._tk, k_t, rtol=0, atol=1e-12 * np.abs(k_t).max())
    np.testing.assert_allclose(stepper._tc, c_t, rtol=0, atol=1e-12 * np.abs(c_t).max() + 1e-15)
    # the axial forces recorded for the refresh test are the model's at that iterate (its own refresh record)
    record = np.full_like(stepper._axial, np.nan)
    assert run.model.refresh_tangent_stiffness(q1, np.zeros_like(k_t), record)
    np.testing.assert_allclose(stepper._axial, record, rtol=1e-9, atol=1e-9 * np.abs(record).max())
    assert np.abs(record).max() > 1.0  # N: the payload's weight loads the links


def test_factors_are_reused_across_steps_and_refreshed_by_the_axial_forces(prescribed):
    """While Newton contracts fast the factors are kept (docs/performance.md: 0.07 factorisations per step
    on the paper runs; here at most 2 in 25 steps); a zero refresh tolerance refactorises at every step's
    predictor; iterations per step between 1 and the stale-iteration limit plus a fresh Newton's few."""
    run, s0 = prescribed
    counts = []
    for refresh in (np.inf, 0.0):
        stepper = Stepper(run.model, H, drive_angles=run.drive.table[:, 0, :])
        stepper._refresh_tol = refresh
        stepper.advance(stepper.state_arrays(s0), 25)
        counts.append((stepper.factorizations, stepper.iterations))
    (f_reuse, it_reuse), (f_fresh, it_fresh) = counts
    assert 1 <= f_reuse <= 2
    assert f_fresh == 25
    assert 25 <= it_reuse <= 25 * 4 and 25 <= it_fresh <= 25 * 4


def _jump(tol):
    """A stepper used for 3 steps at one point of the workspace (5 kg payload) and a state at another point: the
    stepper's factors are stale there. Returns (model, the stepper, the other state, the drive torques N m)."""
    model, _, state = _free_start(load=5.0)
    cfg = Scenario().plant_config(_small(5.0))
    kin = Kinematics(cfg)
    p1 = np.array([-0.15, 0.12, -0.82])
    q1 = model.rigid_coordinates(kin.inverse(p1), p1)
    v, acc, lam = consistent_state(ConstrainedSystem(model), q1, np.zeros(model.n_coordinates), 0.0)
    other = IntegratorState(t=0.0, q=q1, v=v, acc=acc, a=acc.copy(), lam=lam)
    tau = np.array([-10.0, -14.0, -9.0])
    used = Stepper(model, H, tol=tol)
    used.advance(used.state_arrays(state), 3, tau)
    used._refresh_tol = np.inf  # only the Newton iteration's own rules can trigger a refactorisation
    return model, used, other, tau


def test_stale_factors_from_elsewhere_are_refactorised_and_give_the_same_step():
    """Factors left from another configuration (the stepper's state jumped from one point of the workspace to
    another with a different payload sag) contract Newton slowly: the stepper refactorises within the step and
    converges to what a fresh stepper gives."""
    model, used, other, tau = _jump(1e-11)
    before = used.factorizations
    jumped = used.advance(used.state_arrays(other), 2, tau)
    fresh = Stepper(model, H, tol=1e-11)
    ref = fresh.advance(fresh.state_arrays(other), 2, tau)
    assert used.factorizations > before
    np.testing.assert_allclose(jumped.q, ref.q, rtol=0, atol=1e-11)
    # and both are the converged step (the Python integrator, fresh factors, its own stopping test): the
    # contraction estimate's stopping test did not stop early on the slowly contracting stale factors
    integ = GeneralizedAlpha(ConstrainedSystem(model), H, tol=1e-13)
    s_py = other
    for _ in range(2):
        s_py = integ.step(s_py, tau)
    np.testing.assert_allclose(jumped.q, s_py.q, rtol=0, atol=1e-11)
    np.testing.assert_allclose(jumped.lam, s_py.lam, rtol=0, atol=1e-8 * np.abs(s_py.lam).max())


def test_slowly_contracting_steps_stop_with_q_and_the_multipliers_converged():
    """After the jump Newton contracts slowly (stale factors, then fresh ones far from the solution): the stop
    still waits for both the coordinates and the multipliers (their own contraction and relative tolerance),
    against the Python integrator at 1e-13 after 3 steps at tol 1e-9. Measured: q 4.9e-14 m/rad, lambda 2.1e-10
    of max |lambda| (23 N); the promises are tol = 1e-9 and LAMBDA_TOL tol = 1e-8. Without the multipliers'
    test the same steps leave q 4e-10 and lambda 2e-6 off."""
    model, used, other, tau = _jump(1e-9)
    state = used.advance(used.state_arrays(other), 3, tau)
    integ = GeneralizedAlpha(ConstrainedSystem(model), H, tol=1e-13)
    s_py = other
    for _ in range(3):
        s_py = integ.step(s_py, tau)
    assert np.abs(state.q - s_py.q).max() < 1e-13
    assert np.abs(state.lam - s_py.lam).max() < 5e-10 * np.abs(s_py.lam).max()


def test_fresh_factors_serve_the_rest_of_the_step_old_ones_at_most_refactor_after_iterations():
    """The module's refactorisation rules, seen in the counters step by step after the jump: factors computed
    in a step are not old (neither rule refactorises them again in that step: at most one factorisation per
    step), and a step on old factors refactorises once it has needed REFACTOR_AFTER iterations on them (a step
    without a factorisation takes at most that many). Measured at tol 1e-9: (iterations, factorisations) =
    (6, 1), (4, 1), (5, 1); no step converges on the old factors alone here."""
    _, used, other, tau = _jump(1e-9)
    state = used.state_arrays(other)
    rows = []
    for _ in range(3):
        its, facts = used.iterations, used.factorizations
        used.advance(state, 1, tau)
        rows.append((used.iterations - its, used.factorizations - facts))
    assert rows[0][1] == 1  # the stale factors were replaced in the step after the jump
    assert all(f <= 1 for _, f in rows), rows
    assert all(its <= REFACTOR_AFTER for its, f in rows if f == 0), rows
    assert sum(its for its, _ in rows) > 3 * REFACTOR_AFTER  # the rules were exercised: steps of > 3 iterations


def test_first_step_takes_no_error_estimate_from_a_contraction_of_one(prescribed):
    """A fresh stepper has no contraction estimate yet (the carried estimates start at 1): its first iteration
    cannot take the theta / (1 - theta) test, which would divide by zero (a ZeroDivisionError in the compiled
    kernel; with the JIT off, a floating-point error under ``np.errstate``)."""
    run, s0 = prescribed
    stepper = Stepper(run.model, H, drive_angles=run.drive.table[:, 0, :])
    np.testing.assert_array_equal(stepper._last[3:], 1.0)
    with np.errstate(all="raise"):
        stepper.advance(stepper.state_arrays(s0), 2)
    assert stepper.iterations >= 2


def _interpreted_loop(monkeypatch, refuse_dense=False):
    """Run the step loop as Python (``py_func`` of the compiled ``_advance``; the function itself with the JIT
    off) with the structured factorisation refused, as for a non-symmetric iteration matrix, and the dense LU
    too if ``refuse_dense``."""
    monkeypatch.setattr(stepper_module, "_advance", getattr(stepper_module._advance, "py_func",
                                                            stepper_module._advance))
    monkeypatch.setattr(stepper_module, "_factor_blocks", lambda *args: False)
    if refuse_dense:
        monkeypatch.setattr(stepper_module, "_factor_dense", lambda *args: False)


def test_refused_structured_factors_make_the_step_loop_use_the_dense_lu(prescribed, monkeypatch):
    """With the structured factorisation refused, every step is solved by the dense LU of the whole KKT matrix:
    the same steps (q to 1e-11 m/rad; measured 3e-16), the same factorisation count."""
    run, s0 = prescribed
    steppers = [Stepper(run.model, H, tol=1e-12, drive_angles=run.drive.table[:, 0, :]) for _ in range(2)]
    states = [st.state_arrays(s0) for st in steppers]
    steppers[0].advance(states[0], 4)
    _interpreted_loop(monkeypatch)
    steppers[1].advance(states[1], 4)
    assert steppers[1]._flags[1] == 1  # the dense LU was used
    np.testing.assert_allclose(states[1].q, states[0].q, rtol=0, atol=1e-11)
    assert steppers[1].factorizations == steppers[0].factorizations
    # both refused: the matrix is singular, named with the step's time; the state stays at the last step
    _interpreted_loop(monkeypatch, refuse_dense=True)
    q4 = states[1].q.copy()
    steppers[1]._flags[0] = 0  # refactorise at the next step
    with pytest.raises(SimulationError, match=r"t = 0\.005 s: the Newton iteration matrix is singular"):
        steppers[1].advance(states[1], 2)
    assert states[1].t == pytest.approx(4 * H)
    np.testing.assert_array_equal(states[1].q, q4)


def test_log_rows_are_the_grid_points_every_kth_step(prescribed):
    run, s0 = prescribed
    stepper = Stepper(run.model, H, drive_angles=run.drive.table[:, 0, :])
    log = (np.zeros((4, stepper.n)), np.zeros((4, stepper.m)))
    state = stepper.state_arrays(s0)
    seen, after = [], [s0.q]
    for k in range(1, 9):  # one step per call: the state after step k, t = k h
        stepper.advance(state, 1, every=2, log=log)
        after.append(state.q.copy())
        if k % 2 == 0:
            seen.append((state.q.copy(), state.lam.copy()))
    assert stepper.logged == 4
    for row, (q, lam) in enumerate(seen):
        np.testing.assert_array_equal(log[0][row], q)
        np.testing.assert_array_equal(log[1][row], lam)
    # started off the grid's origin: a call from t = 3 h logs t = 4 h, 6 h (k_first counts from t = 0)
    again = Stepper(run.model, H, drive_angles=run.drive.table[:, 0, :])
    log2 = (np.zeros((2, stepper.n)), np.zeros((2, stepper.m)))
    s3 = again.state_arrays(s0)
    again.advance(s3, 3)
    again.advance(s3, 3, every=2, log=log2)
    assert again.logged == 2 and s3.t == pytest.approx(6 * H)
    np.testing.assert_allclose(log2[0], [seen[1][0], seen[2][0]], rtol=0, atol=1e-12)
    # the steps of one call counted on the grid too: 8 steps, every third, log t = 3 h and 6 h
    third = Stepper(run.model, H, drive_angles=run.drive.table[:, 0, :])
    log3 = (np.zeros((2, stepper.n)), np.zeros((2, stepper.m)))
    third.advance(third.state_arrays(s0), 8, every=3, log=log3)
    assert third.logged == 2
    np.testing.assert_allclose(log3[0], [after[3], after[6]], rtol=0, atol=1e-12)


def test_constraint_errors_are_the_closure_residuals(prescribed):
    run, s0 = prescribed
    model = run.model
    qs = np.array([s0.q, s0.q + 1e-4 * np.sin(np.arange(model.n_coordinates))])
    out = np.zeros(2)
    constraint_errors(tuple(model.kernel_data[:12]), qs, out)
    for k in range(2):
        assert out[k] == pytest.approx(np.abs(model.constraints(qs[k])).max(), rel=1e-12, abs=1e-15)
    assert out[0] < 1e-10 < out[1]


def test_nan_state_fails_naming_the_step_and_keeps_the_last_converged_state(prescribed):
    run, s0 = prescribed
    stepper = Stepper(run.model, H, drive_angles=run.drive.table[:, 0, :])
    state = stepper.state_arrays(s0)
    stepper.advance(state, 2)
    q2 = state.q.copy()
    bad = stepper.state_arrays(state)
    bad.v[0] = np.nan
    with pytest.raises(SimulationError, match=r"t = 0\.003 s: the state became NaN"):
        stepper.advance(bad, 3)
    assert bad.t == pytest.approx(2 * H)  # no step done
    # a stepper that is not allowed enough iterations names the step that failed; the state is the last converged
    strict = Stepper(run.model, H, max_iter=1, drive_angles=run.drive.table[:, 0, :])
    s = strict.state_arrays(s0)
    with pytest.raises(SimulationError, match=r"t = 0\.001 s: Newton did not converge in 1 iterations"):
        strict.advance(s, 2)
    assert s.t == 0.0
    np.testing.assert_array_equal(s.q, s0.q)
    # and the failure left nothing behind: the same stepper, given its iterations back, continues as a fresh one
    strict.max_iter = 30
    strict.advance(s, 2)
    np.testing.assert_allclose(s.q, q2, rtol=0, atol=1e-10)


def test_constructor_refuses_bad_steps():
    model = RobotModel.from_config(_small())
    with pytest.raises(ValueError, match="step_s"):
        Stepper(model, 0.0)
    with pytest.raises(ValueError, match="rho_inf"):
        Stepper(model, H, rho_inf=1.5)
    with pytest.raises(ValueError, match="rho_inf"):
        Stepper(model, H, rho_inf=-0.1)
    assert Stepper(model, H, rho_inf=0.0).p.rho_inf == 0.0 and Stepper(model, H, rho_inf=1.0).p.rho_inf == 1.0
    s = Stepper(model, H, drive_angles=np.zeros((5, 3)))
    assert (s.n, s.m) == (model.n_coordinates, model.n_closure + 3)
    np.testing.assert_array_equal(s._phi_q[model.n_closure:, model.drive_indices], np.eye(3))


# -- the factorisation kernels against numpy's dense solve ----------------------------------------------


def _iteration_parts(model, stepper, q, v):
    mass, force = model.mass_matrix_and_forces(q, v)
    phi_q = np.vstack([model.constraint_jacobian(q), stepper._phi_q[model.n_closure:]])
    tk, tc = model.tangent_stiffness_damping(q, v)
    return np.ascontiguousarray(mass), np.ascontiguousarray(tk), np.ascontiguousarray(tc), np.ascontiguousarray(phi_q)


def _blocks_solve(stepper, mass, tk, tc, phi_q, rhs, have_prev):
    c_c, c_k = stepper._coef[6] / stepper._coef[5], 1.0 / stepper._coef[5]
    ok = _factor_blocks(mass, tk, tc, c_c, c_k, phi_q, stepper._bounds, stepper._hf, stepper._hw, stepper._hprev,
                        have_prev, stepper._touch, stepper._wt, stepper._sf, stepper._u_ptr, stepper._u_col)
    x = rhs.copy()
    if ok:
        _solve_blocks(stepper._hf, stepper._u_ptr, stepper._u_col, stepper._bounds, stepper._touch, stepper._wt,
                      stepper._sf, x)
    return ok, x


def _dense(stepper, mass, tk, tc, phi_q):
    c_c, c_k = stepper._coef[6] / stepper._coef[5], 1.0 / stepper._coef[5]
    h = np.zeros_like(mass)
    b = stepper._bounds
    for i in range(b[0]):  # H on the model's diagonal blocks (outside them M, K_t, C_t are zero)
        s, e = b[1 + i], b[2 + i]
        h[s:e, s:e] = (mass + c_c * tc + c_k * tk)[s:e, s:e]
    return kkt_matrix(h, phi_q)


def test_structured_factors_solve_the_kkt_system_and_keep_only_unchanged_trailing_factors(prescribed):
    """[H, Phi_q^T; Phi_q, 0] x = r by the block Cholesky and the Schur complement = numpy's dense solve, at
    two configurations in a row (the second reuses the unchanged elastic factors), and after a change inside an
    elastic block (which must not be reused)."""
    run, s0 = prescribed
    model = run.model
    stepper = Stepper(model, H, drive_angles=run.drive.table[:, 0, :])
    rng = np.random.default_rng(3)
    n, m = stepper.n, stepper.m
    assert np.abs(model.tangent_stiffness_damping(s0.q, s0.v)[0] - model.tangent_stiffness_damping(s0.q, s0.v)[0].T).max() == 0
    states = [(s0.q, s0.v), (s0.q + 1e-3 * rng.standard_normal(n), 0.1 * rng.standard_normal(n))]
    for k, (q, v) in enumerate(states):
        mass, tk, tc, phi_q = _iteration_parts(model, stepper, q, v)
        rhs = rng.standard_normal(n + m)
        ok, x = _blocks_solve(stepper, mass, tk, tc, phi_q, rhs, k > 0)
        assert ok
        # the Schur complement's work is done for the blocks a constraint row touches (non-zeros in the block)
        b = stepper._bounds
        touched = [[np.any(phi_q[r, b[1 + j]:b[2 + j]] != 0.0) for j in range(b[0])] for r in range(m)]
        np.testing.assert_array_equal(stepper._touch, touched)
        assert not stepper._touch.all()  # the drive rows touch their chain's block only
        want = np.linalg.solve(_dense(stepper, mass, tk, tc, phi_q), rhs)
        np.testing.assert_allclose(x, want, rtol=0, atol=1e-9 * np.abs(want).max())
    # an elastic entry changed (a stiffer link): the trailing factors must be recomputed
    s, e = model.elastic_slices()[2].start, model.elastic_slices()[2].stop
    tk2 = tk.copy()
    tk2[e - 1, e - 1] *= 1.5
    tk2[s + 1, e - 2] = tk2[e - 2, s + 1] = tk2[s + 1, e - 2] + 0.1 * abs(tk2[e - 2, e - 2])
    rhs = rng.standard_normal(n + m)
    ok, x = _blocks_solve(stepper, mass, tk2, tc, phi_q, rhs, True)
    want = np.linalg.solve(_dense(stepper, mass, tk2, tc, phi_q), rhs)
    assert ok
    np.testing.assert_allclose(x, want, rtol=0, atol=1e-9 * np.abs(want).max())


def test_unchanged_elastic_factors_are_taken_from_storage(prescribed):
    """The reuse is real (the module docstring's cost contract): a second factorisation at another
    configuration keeps the stored factor of the elastic rows (their H block is constant without geometric
    stiffening). Seen by marking the stored factor (x 2) between the calls: the mark stays in the factor."""
    run, s0 = prescribed
    model = RobotModel.from_config(_small(stiffening=False))
    stepper = Stepper(model, H)
    rng = np.random.default_rng(5)
    q, v = s0.q, s0.v
    mass, tk, tc, phi_q = _iteration_parts(model, stepper, q, v)
    rhs = rng.standard_normal(stepper.n + stepper.m)
    assert _blocks_solve(stepper, mass, tk, tc, phi_q, rhs, False)[0]
    e = model.elastic_slices()[0]
    block = (slice(e.start, e.stop), slice(e.start, e.stop))
    marked = 2.0 * np.triu(stepper._hf[block])
    stepper._hf[block] = marked + np.tril(stepper._hf[block], -1)
    mass2, tk2, tc2, phi_q2 = _iteration_parts(model, stepper, q + 1e-3 * np.sin(np.arange(stepper.n)), v)
    assert _blocks_solve(stepper, mass2, tk2, tc2, phi_q2, rhs, True)[0]
    np.testing.assert_array_equal(np.triu(stepper._hf[block]), marked)
    # without a previous matrix (have_prev False) nothing is taken from storage
    ok, x = _blocks_solve(stepper, mass2, tk2, tc2, phi_q2, rhs, False)
    want = np.linalg.solve(_dense(stepper, mass2, tk2, tc2, phi_q2), rhs)
    np.testing.assert_allclose(x, want, rtol=0, atol=1e-9 * np.abs(want).max())


def test_the_step_loop_keeps_the_stored_elastic_factors():
    """In the step loop too, a factorisation takes the elastic rows' factor from storage when their H block has
    not changed (always, without geometric stiffening): a mark put on the stored factor (a relative 2^-40,
    harmless to Newton) between two calls is still there after the second call's factorisation."""
    run = PrescribedDriveRun(_small(stiffening=False), smooth_circle(), 0.03)
    stepper = Stepper(run.model, H, drive_angles=run.drive.table[:, 0, :])
    state = stepper.state_arrays(run.initial_state())
    stepper.advance(state, 1)
    e = run.model.elastic_slices()[1]
    block = (slice(e.start, e.stop), slice(e.start, e.stop))
    marked = (1.0 + 2.0 ** -40) * np.triu(stepper._hf[block])
    assert np.any(marked != np.triu(stepper._hf[block]))
    stepper._hf[block] = marked + np.tril(stepper._hf[block], -1)
    stepper._flags[0] = 0  # refactorise at the next step
    before = stepper.factorizations
    stepper.advance(state, 1)
    assert stepper.factorizations == before + 1
    np.testing.assert_array_equal(np.triu(stepper._hf[block]), marked)


def test_non_symmetric_matrix_falls_back_to_the_dense_lu(prescribed):
    """A skew damping (a gyroscopic-like C_t) makes H non-symmetric: the structured factorisation refuses it
    and the dense LU (with row exchanges) solves the KKT system; a zero matrix and a constraint row on no
    coordinate are singular."""
    run, s0 = prescribed
    model = run.model
    stepper = Stepper(model, H, drive_angles=run.drive.table[:, 0, :])
    mass, tk, tc, phi_q = _iteration_parts(model, stepper, s0.q, s0.v)
    i, j = model.drive_indices[0], model.drive_indices[0] + 1
    skew = tc.copy()
    skew[i, j] += 5.0
    skew[j, i] -= 5.0
    rhs = np.random.default_rng(4).standard_normal(stepper.n + stepper.m)
    ok, _ = _blocks_solve(stepper, mass, tk, skew, phi_q, rhs, False)
    assert not ok
    assert _factor_dense(mass, tk, skew, stepper._coef[6] / stepper._coef[5], 1.0 / stepper._coef[5], phi_q,
                         stepper._bounds, stepper._lu, stepper._piv)
    x = rhs.copy()
    _lu_solve(stepper._lu, stepper._piv, x)
    want = np.linalg.solve(_dense(stepper, mass, tk, skew, phi_q), rhs)
    np.testing.assert_allclose(x, want, rtol=0, atol=1e-9 * np.abs(want).max())
    assert np.any(stepper._piv != np.arange(stepper.n + stepper.m))  # the KKT zero block needs row exchanges
    # the symmetric matrix is accepted (the refusal above is the skew part's)
    ok, _ = _blocks_solve(stepper, mass, tk, tc, phi_q, rhs, False)
    assert ok
    zero = np.zeros_like(mass)
    ok, _ = _blocks_solve(stepper, zero, zero, zero, phi_q, rhs, False)
    assert not ok
    assert not _factor_dense(zero, zero, zero, 1.0, 1.0, phi_q, stepper._bounds, stepper._lu, stepper._piv)
    # a constraint row that constrains nothing: S = Phi_q H^-1 Phi_q^T has a zero row and column, its last
    # Cholesky pivot is exactly 0 in any arithmetic. (Two equal rows give S two equal rows, whose last pivot
    # is a rounding residue of either sign: +4e-16 against diagonal entries of 1.4-41 with the JIT off,
    # measured, <= 0 compiled; the structured factor's exact test d > 0 cannot refuse it reliably.)
    empty = phi_q.copy()
    empty[-1] = 0.0
    ok, _ = _blocks_solve(stepper, mass, tk, tc, empty, rhs, False)
    assert not ok
    # two drive rows on the same coordinate: the LU's elimination turns the second into an exact zero row
    twice = phi_q.copy()
    twice[-1] = twice[-2]
    assert not _factor_dense(mass, tk, tc, 1.0, 1.0, twice, stepper._bounds, stepper._lu, stepper._piv)
