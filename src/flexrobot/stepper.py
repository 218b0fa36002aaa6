"""The robot's time steps in compiled code: generalized-alpha with no Python per step.

The same method as :class:`flexrobot.integrators.GeneralizedAlpha` (Arnold & Bruels 2007, the Newton
system scaled as in Bottasso, Bauchau & Cardona 2007), for a :class:`~flexrobot.system.RobotModel` with
either prescribed drives (three rheonomic rows theta_i1 - theta_i1,d(t_k) = 0, the drive angles tabulated on
the step grid) or drive torques held over the call (zero-order hold; a table of one row per step also works).
One numba function (:func:`_advance`) runs every step of a call: predictor, Newton iterations (each one pass
of the model's kernel for M, F, Phi, Phi_q), factorisation, update.

* **Predictor**: constant acceleration, q_ddot_{n+1} = q_ddot_n (then a, q_dot, q from the method's own
  formulas); the Newton corrections keep the method's discrete equations, so the solution is the same.
* **Stopping test** (relative; Hairer & Wanner, "Solving ODEs II", section IV.8): with theta the
  contraction of the corrections, |dq_k| / |dq_k-1| (for a step's first iteration: the last step's, at
  least ``THETA_MIN``), the error left after a correction is estimated as theta / (1 - theta) |dq|. A step
  has converged when ``theta/(1-theta) max|dq| <= tol max(1, max|q|)`` (q in m and rad), the same for the
  multipliers lambda (drive torques, joint forces) with their own contraction and a relative tolerance of
  ``LAMBDA_TOL * tol``, and the constraints ``max|Phi| <= 10 tol`` (m, rad) at the last evaluation.
* **Factorisation** of the iteration matrix [H, Phi_q^T; Phi_q, 0], H = M + (gamma'/beta') C_t + K_t/beta'
  (C_t, K_t from :func:`~flexrobot.system.tangent_stiffness_damping_kernel`, the model's one definition, with
  the geometric stiffness K_g(q) of the stiffened links at the iterate where it is factorised): H
  is formed and Cholesky-factorised on the model's diagonal blocks only (:attr:`RobotModel.block_bounds`;
  within a block the factor of an unchanged trailing part, the elastic coordinates, is kept), the
  constraints through the Schur complement (as in ``integrators._factor_structured``); dense LU of the
  whole matrix if H is not symmetric positive definite. The factors are **reused** across iterations and
  steps while Newton converges fast: the matrix is refactorised at the current iterate when an iteration
  contracts the correction by less than ``RATE_MAX``, or when a step has needed ``REFACTOR_AFTER``
  iterations on old factors, or, with geometric stiffening, when a step's predictor has moved an element's
  axial force by more than ``RobotModel.tangent_refresh_tol_N`` since the last factorisation (the test of
  ``RobotModel.refresh_tangent_stiffness``). A reused matrix changes how fast Newton converges, never what it converges to.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .errors import SimulationError
from .integrators import (_FAST, _SYMMETRY_TOL, GeneralizedAlphaParameters, IntegratorState, _cholesky_block,
                          _lu_factor, _lu_solve, _rcholesky_block, _schur_solve, _uinv_block)
from .system import (CLOSURE_PER_CHAIN, _evaluate_kernel, axial_forces_kernel, axial_forces_moved,
                     tangent_stiffness_damping_kernel)

#: an iteration on reused factors that shrinks the correction by less than this triggers a refactorisation
RATE_MAX = 0.25
#: iterations on reused factors in one step after which the matrix is refactorised
REFACTOR_AFTER = 3
#: the multipliers' relative tolerance, in units of tol (index-3 multipliers are algebraic: an error in one
#: step's lambda does not propagate to the next step's)
LAMBDA_TOL = 10.0
#: floor of the contraction estimate carried to the next step's first iteration
THETA_MIN = 1e-2

_OK, _NONFINITE, _NO_CONVERGENCE, _SINGULAR = 0, 1, 2, 3


@njit(cache=True, fastmath=_FAST)
def _factor_blocks(mass, tk, tc, c_c, c_k, phi_q, bounds, hf, hw, hprev, have_prev, touch, wt, sf, u_ptr, u_col):
    """Factorise [H, Phi_q^T; Phi_q, 0] on H's diagonal blocks ``bounds`` (see ``_factor_structured``, of
    which this is the version with known blocks: nothing outside them is read; ``touch[k, b]``: row k of Phi_q
    may be non-zero in block b, :meth:`Stepper.__init__`). The column indices of each
    row's off-diagonal non-zeros of U go to ``u_col[u_ptr[i]:u_ptr[i + 1]]`` (U's elastic rows are banded:
    factorising from the last column back creates no fill-in there). False if H is not symmetric (to
    _SYMMETRY_TOL) or a factor is not positive definite."""
    m = phi_q.shape[0]
    nb = bounds[0]
    big = 0.0
    for b in range(nb):
        s, e = bounds[1 + b], bounds[2 + b]
        for i in range(s, e):
            for j in range(s, e):
                h = mass[i, j] + c_c * tc[i, j] + c_k * tk[i, j]
                hw[i, j] = h
                big = max(big, abs(h))
    for b in range(nb):
        s, e = bounds[1 + b], bounds[2 + b]
        for i in range(s, e):
            for j in range(s, i):
                if abs(hw[i, j] - hw[j, i]) > _SYMMETRY_TOL * big:
                    return False
                sym = 0.5 * (hw[i, j] + hw[j, i])
                hw[i, j] = sym
                hw[j, i] = sym
        t = e  # hw[t:e, t:e] equals the last factorised matrix's: its factor is still in hf
        if have_prev:
            while t > s:
                same = True
                for j in range(t - 1, e):
                    if hw[t - 1, j] != hprev[t - 1, j]:
                        same = False
                        break
                if not same:
                    break
                t -= 1
        if not _rcholesky_block(hf, hw, s, e, t):
            return False
        for i in range(s, e):
            for j in range(s, e):
                hprev[i, j] = hw[i, j]
    z = 0
    for b in range(nb):
        s, e = bounds[1 + b], bounds[2 + b]
        for i in range(s, e):
            u_ptr[i] = z
            for j in range(i + 1, e):
                if hf[i, j] != 0.0:
                    u_col[z] = j
                    z += 1
    u_ptr[bounds[1 + nb]] = z
    for k in range(m):
        for j in range(phi_q.shape[1]):
            wt[k, j] = phi_q[k, j]
        for b in range(nb):
            if touch[k, b]:
                _uinv_block(hf, bounds[1 + b], bounds[2 + b], wt[k])
    for k in range(m):
        for l in range(k + 1):
            acc = 0.0
            for b in range(nb):
                if touch[k, b] and touch[l, b]:
                    for j in range(bounds[1 + b], bounds[2 + b]):
                        acc += wt[k, j] * wt[l, j]
            sf[k, l] = acc
            sf[l, k] = acc
    return _cholesky_block(sf, 0, m)


@njit(cache=True, fastmath=_FAST)
def _solve_blocks(hf, u_ptr, u_col, bounds, touch, wt, sf, x):
    """``integrators._solve_structured`` with U's rows as stored non-zeros (``u_ptr``, ``u_col``)."""
    n = hf.shape[0]
    for i in range(n - 1, -1, -1):  # u = U^-1 x
        acc = x[i]
        for z in range(u_ptr[i], u_ptr[i + 1]):
            acc -= hf[i, u_col[z]] * x[u_col[z]]
        x[i] = acc / hf[i, i]
    _schur_solve(bounds, touch, wt, sf, x)
    for i in range(n):  # U^-T
        xi = x[i] / hf[i, i]
        x[i] = xi
        for z in range(u_ptr[i], u_ptr[i + 1]):
            x[u_col[z]] -= hf[i, u_col[z]] * xi


@njit(cache=True, fastmath=_FAST)
def _factor_dense(mass, tk, tc, c_c, c_k, phi_q, bounds, lu, piv):
    """LU of the whole iteration matrix (H on its blocks), the fallback. False if singular.

    The assembly is :func:`flexrobot.integrators.kkt_matrix`'s, written out here because a numba kernel
    cannot call that numpy function (and H is filled on its diagonal blocks only)."""
    n, m = mass.shape[0], phi_q.shape[0]
    lu[:, :] = 0.0
    for b in range(bounds[0]):
        s, e = bounds[1 + b], bounds[2 + b]
        for i in range(s, e):
            for j in range(s, e):
                lu[i, j] = mass[i, j] + c_c * tc[i, j] + c_k * tk[i, j]
    for k in range(m):
        for j in range(n):
            lu[n + k, j] = phi_q[k, j]
            lu[j, n + k] = phi_q[k, j]
    return _lu_factor(lu, piv)


@njit(cache=True, fastmath=_FAST)
def _correct(mass, force, phi, phi_q, bounds, heads, ee_ptr, ee_col, dense, hf, u_ptr, u_col, touch, wt, sf, lu, piv,
             beta_p, gamma_p, q, v, acc, lam, sol, out):
    """One Newton correction in place (see ``integrators._newton_correction``): the residual
    M acc + Phi_q^T lam - F on M's blocks, each block's first ``heads[b]`` rows and columns dense, the rest
    (a chain's elastic-elastic block: the link's constant mass matrix) on its non-zeros ``ee_ptr``,
    ``ee_col``; Phi_q^T lam on the blocks ``touch`` each row of Phi_q may be non-zero in. out = [max |dq|, max |d lambda|, max |Phi| before it]; returns False if not finite."""
    n, m = mass.shape[0], phi.shape[0]
    for b in range(bounds[0]):
        s, e = bounds[1 + b], bounds[2 + b]
        t = s + heads[b]
        for i in range(s, t):
            r = 0.0
            for j in range(s, e):
                r += mass[i, j] * acc[j]
            sol[i] = r - force[i]
        for i in range(t, e):
            r = 0.0
            for j in range(s, t):
                r += mass[i, j] * acc[j]
            for z in range(ee_ptr[i - t], ee_ptr[i - t + 1]):
                j = t + ee_col[z]
                r += mass[i, j] * acc[j]
            sol[i] = r - force[i]
    for k in range(m):
        lk = lam[k]
        for b in range(bounds[0]):
            if touch[k, b]:
                for j in range(bounds[1 + b], bounds[2 + b]):
                    sol[j] += phi_q[k, j] * lk
    for i in range(n):
        sol[i] = -sol[i] / beta_p
    phi_err = 0.0
    for k in range(m):
        sol[n + k] = -phi[k]
        phi_err = max(phi_err, abs(phi[k]))
    if dense:
        _lu_solve(lu, piv, sol)
    else:
        _solve_blocks(hf, u_ptr, u_col, bounds, touch, wt, sf, sol)
    finite = True
    for i in range(n + m):
        if not np.isfinite(sol[i]):
            finite = False
    dq_max, dl_max = 0.0, 0.0
    for i in range(n):
        d = sol[i]
        q[i] += d
        v[i] += gamma_p * d
        acc[i] += beta_p * d
        dq_max = max(dq_max, abs(d))
    for k in range(m):
        d = beta_p * sol[n + k]
        lam[k] += d
        dl_max = max(dl_max, abs(d))
    out[0], out[1], out[2] = dq_max, dl_max, phi_err
    return finite


@njit(cache=True)
def _max_abs(x):
    r = 0.0
    for i in range(x.shape[0]):
        r = max(r, abs(x[i]))
    return r


@njit(cache=True)
def _advance(kd, drive, drive_index, k_first, tau_tab, n_steps, coef, tol, max_iter,
             q, v, acc, a, lam, mass, force, phi, phi_q, scalars, tk, tc,
             bounds, heads, ee_ptr, ee_col, hf, hw, hprev, touch, wt, sf, u_ptr, u_col, lu, piv, flags,
             q1, v1, acc1, lam1, sol, last, every, log_q, log_lam, counters, axial, axial_now, refresh_tol):
    """Advance (q, v, acc, a, lam) by ``n_steps`` steps of h = coef[0]; returns a status (_OK, ...).

    kd: the model's kernel data; drive (rows, 3): theta_i1,d on the grid (0 rows: free drives), step k of
    this call uses row k_first + k + 1; tau_tab (1 or n_steps, 3): drive torques (N m), held or per step;
    coef = [h, alpha_m, alpha_f, gamma, beta, beta', gamma']; flags = [factors valid, dense LU, previous
    block matrix in hprev]; last = [max |dq|, max |d lambda|, max |Phi|] of the last iteration, then the last step's contractions
    of q and lambda (carried to the next call); every > 0:
    log q and lam after every ``every``-th step into log_q, log_lam at row counters[3]; counters =
    [iterations, factorisations, steps done, log rows]. ``axial`` (3 x elements) holds the elements' axial
    forces (N) where the matrix was last factorised; a step whose predictor has moved one by more than
    ``refresh_tol`` (N) refactorises (``axial_now``: scratch). Without geometric stiffening the links have no
    such elements (3 x 0): nothing to compute or compare. The state is updated after each converged step only.
    """
    geo, rods, pair_ptr, pair_col, pair_val, gs_nz, m_ee, kc_ptr, kc_col, kc_val, evecs, par = kd
    h, alpha_m, alpha_f, gamma, beta, beta_p, gamma_p = coef[0], coef[1], coef[2], coef[3], coef[4], coef[5], coef[6]
    c_c, c_k = gamma_p / beta_p, 1.0 / beta_p
    n, m = q.shape[0], lam.shape[0]
    n_chain = kc_ptr.shape[0] + 2
    a1 = np.empty(n)
    theta_last, theta_l_last = last[3], last[4]
    for k in range(n_steps):
        tau = tau_tab[k if tau_tab.shape[0] > 1 else 0]
        # constant-acceleration predictor
        for i in range(n):
            acc1[i] = acc[i]
            a1[i] = (acc[i] - alpha_m * a[i]) / (1.0 - alpha_m)
            v1[i] = v[i] + h * (1.0 - gamma) * a[i] + h * gamma * a1[i]
            q1[i] = q[i] + h * v[i] + h * h * (0.5 - beta) * a[i] + h * h * beta * a1[i]
        for i in range(m):
            lam1[i] = lam[i]
        if flags[0] == 1:  # the geometric stiffness of the factors still close to K_g(q1)?
            axial_forces_kernel(evecs, gs_nz, par, q1, n_chain, axial_now)
            if axial_forces_moved(axial_now, axial, refresh_tol):
                flags[0] = 0
        converged = False
        fresh = False  # factors computed in this step
        stale_its = 0
        dq_prev = dl_prev = np.inf
        theta, theta_l = theta_last, theta_l_last  # the last step's contractions: first estimates of this one's
        for it in range(max_iter):
            _evaluate_kernel(geo, rods, pair_ptr, pair_col, pair_val, gs_nz, m_ee, kc_ptr, kc_col, kc_val, evecs, par,
                             q1, v1, tau, True, True, mass, force, phi, phi_q, scalars)
            if drive.shape[0] > 0:  # the prescribed drives' rows, after the closure's
                for i in range(drive_index.shape[0]):
                    phi[m - drive_index.shape[0] + i] = q1[drive_index[i]] - drive[k_first + k + 1, i]
            if flags[0] == 0:
                tangent_stiffness_damping_kernel(kc_ptr, kc_col, kc_val, evecs, gs_nz, par, q1, v1, tk, tc)
                axial_forces_kernel(evecs, gs_nz, par, q1, n_chain, axial)
                counters[1] += 1
                ok = _factor_blocks(mass, tk, tc, c_c, c_k, phi_q, bounds, hf, hw, hprev, flags[2] == 1,
                                    touch, wt, sf, u_ptr, u_col)
                flags[2] = 1 if ok else 0
                flags[1] = 0 if ok else 1
                if not ok and not _factor_dense(mass, tk, tc, c_c, c_k, phi_q, bounds, lu, piv):
                    counters[2] = k
                    return _SINGULAR
                flags[0] = 1
                fresh = True
            finite = _correct(mass, force, phi, phi_q, bounds, heads, ee_ptr, ee_col, flags[1] == 1, hf, u_ptr,
                              u_col, touch, wt, sf, lu, piv, beta_p, gamma_p, q1, v1, acc1, lam1, sol, last)
            counters[0] += 1
            if not finite:
                counters[2] = k
                return _NONFINITE
            dq, dl = last[0], last[1]
            if it > 0:
                theta = dq / dq_prev if dq_prev > 0.0 else 0.0
                theta_l = dl / dl_prev if dl_prev > 0.0 else 0.0
            if max(theta, theta_l) < 1.0:  # errors left after this correction (Hairer & Wanner)
                if (theta / (1.0 - theta) * dq <= tol * max(1.0, _max_abs(q1))
                        and theta_l / (1.0 - theta_l) * dl <= LAMBDA_TOL * tol * max(1.0, _max_abs(lam1))
                        and last[2] <= 10.0 * tol):
                    converged = True
                    break
            if not fresh:
                stale_its += 1
                if stale_its >= REFACTOR_AFTER or (it > 0 and theta > RATE_MAX):
                    flags[0] = 0  # refactorise at the next iterate
            dq_prev, dl_prev = dq, dl
        if not converged:
            counters[2] = k
            return _NO_CONVERGENCE
        theta_last, theta_l_last = max(theta, THETA_MIN), max(theta_l, THETA_MIN)
        last[3], last[4] = theta_last, theta_l_last
        for i in range(n):
            a[i] = (alpha_f * acc[i] - alpha_m * a[i] + (1.0 - alpha_f) * acc1[i]) / (1.0 - alpha_m)
            q[i] = q1[i]
            v[i] = v1[i]
            acc[i] = acc1[i]
        for i in range(m):
            lam[i] = lam1[i]
        if every > 0 and (k_first + k + 1) % every == 0:
            row = counters[3]
            for i in range(n):
                log_q[row, i] = q[i]
            for i in range(m):
                log_lam[row, i] = lam[i]
            counters[3] = row + 1
    counters[2] = n_steps
    return _OK


@njit(cache=True)
def advance_held(args, k_first, tau_tab, n_steps):
    """:func:`_advance` of ``n_steps`` steps from grid step ``k_first`` with the torques ``tau_tab`` (1, 3) held,
    no log; ``args``: :meth:`Stepper.kernel_arguments` (the compiled closed loop's plant step)."""
    (kd, drive, drive_index, coef, tol, max_iter, q, v, acc, a, lam, mass, force, phi, phi_q, scalars, tk, tc,
     bounds, heads, ee_ptr, ee_col, hf, hw, hprev, touch, wt, sf, u_ptr, u_col, lu, piv, flags, q1, v1, acc1, lam1,
     sol, last, log_q, log_lam, counters, axial, axial_now, refresh_tol) = args
    counters[2] = 0
    return _advance(kd, drive, drive_index, k_first, tau_tab, n_steps, coef, tol, max_iter, q, v, acc, a, lam, mass,
                    force, phi, phi_q, scalars, tk, tc, bounds, heads, ee_ptr, ee_col, hf, hw, hprev, touch, wt, sf,
                    u_ptr, u_col, lu, piv, flags, q1, v1, acc1, lam1, sol, last, 0, log_q, log_lam, counters, axial,
                    axial_now, refresh_tol)


@njit(cache=True)
def constraint_errors(kd, qs, out):
    """out[k] = max |Phi(qs[k])| (m, rad) of the closure, for each row of ``qs`` (the kernel's constraint
    pass only)."""
    geo, rods, pair_ptr, pair_col, pair_val, gs_nz, m_ee, kc_ptr, kc_col, kc_val, evecs, par = kd
    n = qs.shape[1]
    phi, phi_q = np.zeros(12), np.zeros((12, n))
    dummy_m, dummy_f, scalars, tau = np.zeros((0, 0)), np.zeros(0), np.zeros(1), np.zeros(3)
    for k in range(qs.shape[0]):
        _evaluate_kernel(geo, rods, pair_ptr, pair_col, pair_val, gs_nz, m_ee, kc_ptr, kc_col, kc_val, evecs, par,
                         qs[k], qs[k], tau, False, True, dummy_m, dummy_f, phi, phi_q, scalars)
        out[k] = _max_abs(phi)


def failure_message(status: int, t_fail_s: float, max_iter: int, last) -> str:
    """What went wrong in a step that :func:`_advance` reported as failed (``status`` other than _OK).

    Parameters
    ----------
    status : int
        _NONFINITE, _NO_CONVERGENCE or _SINGULAR.
    t_fail_s : float
        The failed step's end time (s).
    max_iter : int
        The Newton iterations allowed per step.
    last : array_like (3,)
        The last iteration's [max |dq|, max |d lambda|, max |Phi|] (:func:`_advance`'s ``last``).

    Examples
    --------
    >>> failure_message(_SINGULAR, 0.25, 30, [0.0, 0.0, 0.0])
    't = 0.25 s: the Newton iteration matrix is singular'
    """
    if status == _NONFINITE:
        return f"t = {t_fail_s:.6g} s: the state became NaN/inf in the Newton iteration"
    if status == _SINGULAR:
        return f"t = {t_fail_s:.6g} s: the Newton iteration matrix is singular"
    return (f"t = {t_fail_s:.6g} s: Newton did not converge in {max_iter} iterations "
            f"(last correction {last[0]:.3g}, constraint error {last[2]:.3g})")


class Stepper:
    """Compiled generalized-alpha steps of a :class:`~flexrobot.system.RobotModel` (see the module).

    Parameters
    ----------
    model : RobotModel
    step_s : float
        h (s).
    rho_inf : float
        Spectral radius at infinite frequency.
    tol : float
        Relative Newton tolerance (module docstring).
    max_iter : int
        Newton iterations per step before the step is declared failed.
    drive_angles : array (rows, 3) or None
        theta_i1,d (rad) at t_k = k h, k = 0..rows-1, for prescribed drives; None: free drives (torques).

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> from flexrobot.system import RobotModel
    >>> stepper = Stepper(RobotModel.from_config(default_config()), 1e-3)
    >>> stepper.n, stepper.m   # coordinates, constraints (the closure; +3 with prescribed drives)
    (87, 12)
    """

    def __init__(self, model, step_s: float, rho_inf: float = 0.8, tol: float = 1e-10, max_iter: int = 30,
                 drive_angles=None):
        if not step_s > 0:
            raise ValueError("step_s must be > 0")
        if not 0.0 <= rho_inf <= 1.0:
            raise ValueError("rho_inf must be in [0, 1]")
        self.model = model
        self.h = float(step_s)
        self.p = GeneralizedAlphaParameters(rho_inf)
        self.tol, self.max_iter = float(tol), int(max_iter)
        p, h = self.p, self.h
        beta_p = (1.0 - p.alpha_m) / (p.beta * h**2 * (1.0 - p.alpha_f))
        self._coef = np.array([h, p.alpha_m, p.alpha_f, p.gamma, p.beta, beta_p, p.gamma / (p.beta * h)])
        n = model.n_coordinates
        prescribed = drive_angles is not None
        m = model.n_closure + (3 if prescribed else 0)
        self.n, self.m = n, m
        self._kd = tuple(model.kernel_data[:12])
        self._drive = (np.ascontiguousarray(drive_angles, dtype=np.float64) if prescribed
                       else np.zeros((0, 3)))
        self._drive_index = model.drive_indices.astype(np.int64)
        self._bounds = model.block_bounds
        nb = int(self._bounds[0])
        self._mass, self._force = np.zeros((n, n)), np.zeros(n)
        self._phi, self._phi_q = np.zeros(m), np.zeros((m, n))
        if prescribed:
            self._phi_q[model.n_closure + np.arange(3), self._drive_index] = 1.0
        self._scalars = np.zeros(1)
        self._tk, self._tc = np.zeros((n, n)), np.zeros((n, n))
        self._hf, self._hw, self._hprev = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
        self._touch, self._wt, self._sf = np.zeros((m, nb), dtype=np.bool_), np.zeros((m, n)), np.zeros((m, m))
        # the blocks each row of Phi_q can be non-zero in (the kernel writes no others, system._evaluate_kernel):
        # a chain's closure rows its chain and the platform, a drive row its chain
        nk = model.n_closure
        self._touch[np.arange(nk), np.arange(nk) // CLOSURE_PER_CHAIN] = True
        self._touch[:nk, nb - 1] = True
        self._touch[nk + np.arange(m - nk), np.arange(m - nk)] = True
        self._lu, self._piv = np.zeros((n + m, n + m)), np.zeros(n + m, dtype=np.int64)
        self._u_ptr, self._u_col = np.zeros(n + 1, dtype=np.int64), np.zeros(n * n, dtype=np.int64)
        # M's blocks: a chain's rigid coordinates dense, its elastic-elastic block the link's constant mass
        # matrix (its non-zeros); the platform's block dense
        ne = model.n_elastic
        self._heads = np.array([3, 3, 3, 6], dtype=np.int64)
        m_ee = np.asarray(model.kernel_data[6]).reshape(ne, ne)
        rows, cols = np.nonzero(m_ee)
        self._ee_ptr = np.searchsorted(rows, np.arange(ne + 1)).astype(np.int64)
        self._ee_col = cols.astype(np.int64)
        self._flags = np.zeros(3, dtype=np.int64)
        self._work = [np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(m), np.zeros(n + m)]
        self._last = np.array([0.0, 0.0, 0.0, 1.0, 1.0])
        self._counters = np.zeros(4, dtype=np.int64)
        self._no_log = (np.zeros((0, n)), np.zeros((0, m)))
        self._held = np.zeros((1, 3))
        self._axial, self._axial_now = np.zeros((3, model.axial_force_elements)), np.zeros((3, model.axial_force_elements))
        self._refresh_tol = model.tangent_refresh_tol_N

    @property
    def iterations(self) -> int:
        """Newton iterations so far.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))   # at rest, static equilibrium
        >>> stepper, state = plant.stepper, plant.state
        >>> _ = stepper.advance(state, 3, plant.holding_torques)
        >>> 3 <= stepper.iterations <= 3 * stepper.max_iter
        True
        """
        return int(self._counters[0])

    @property
    def factorizations(self) -> int:
        """Factorisations of the iteration matrix so far (reused across iterations and steps).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))   # at rest, static equilibrium
        >>> stepper, state = plant.stepper, plant.state
        >>> _ = stepper.advance(state, 3, plant.holding_torques)
        >>> 1 <= stepper.factorizations <= 3
        True
        """
        return int(self._counters[1])

    def advance(self, state: IntegratorState, n_steps: int, tau=None, every: int = 0, log=None):
        """``n_steps`` steps from ``state`` (updated in place: its arrays are the stepper's state).

        Parameters
        ----------
        state : IntegratorState
            The state, from :meth:`state_arrays`; advanced in place and returned.
        n_steps : int
            Steps of h to take.
        tau : array_like (3,) or (n_steps, 3), optional
            Drive torques (N m): held over the steps, or one row per step; None: 0.
        every : int
            Record q and lambda after every ``every``-th step of the grid t_k = k h (0: no record).
        log : tuple of ndarray, optional
            ``(q rows, lambda rows)`` to record into, from row :attr:`logged` on.

        Raises
        ------
        SimulationError
            Naming the time, if a step fails; ``state`` then holds the last converged step.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))   # at rest, static equilibrium
        >>> stepper, state = plant.stepper, plant.state
        >>> p0 = state.q[plant.model.platform_slice].copy()
        >>> log = (np.zeros((5, stepper.n)), np.zeros((5, stepper.m)))
        >>> state = stepper.advance(state, 5, plant.holding_torques, every=1, log=log)
        >>> round(state.t, 3), stepper.logged   # s; rows recorded
        (0.005, 5)
        >>> bool(np.abs(state.q[plant.model.platform_slice] - p0).max() < 1e-6)   # held at rest (m)
        True
        """
        if tau is None:
            tau_tab = self._held
            tau_tab[0] = 0.0
        else:
            tau_tab = np.asarray(tau, dtype=np.float64)
            if tau_tab.ndim == 1:
                self._held[0] = tau_tab
                tau_tab = self._held
        k_first = int(round(state.t / self.h))
        log_q, log_lam = self._no_log if log is None else log
        q1, v1, acc1, lam1, sol = self._work
        c = self._counters
        c[2] = 0
        status = _advance(self._kd, self._drive, self._drive_index, k_first, tau_tab, int(n_steps),
                          self._coef, self.tol, self.max_iter, state.q, state.v, state.acc, state.a, state.lam,
                          self._mass, self._force, self._phi, self._phi_q, self._scalars, self._tk, self._tc,
                          self._bounds, self._heads, self._ee_ptr, self._ee_col, self._hf, self._hw,
                          self._hprev, self._touch, self._wt, self._sf, self._u_ptr, self._u_col,
                          self._lu, self._piv, self._flags, q1, v1, acc1, lam1, sol, self._last,
                          int(every), log_q, log_lam, c, self._axial, self._axial_now, self._refresh_tol)
        return self.conclude(state, k_first, status)

    def kernel_arguments(self, state: IntegratorState) -> tuple:
        """The arguments of :func:`advance_held` for ``state`` (its arrays, the stepper's workspace), torques
        held, no log; after the compiled calls, :meth:`conclude`.

        Parameters
        ----------
        state : IntegratorState
            The state, from :meth:`state_arrays` (advanced in place).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> len(plant.stepper.kernel_arguments(plant.state))
        45
        """
        q1, v1, acc1, lam1, sol = self._work
        log_q, log_lam = self._no_log
        return (self._kd, self._drive, self._drive_index, self._coef, self.tol, self.max_iter, state.q, state.v,
                state.acc, state.a, state.lam, self._mass, self._force, self._phi, self._phi_q, self._scalars,
                self._tk, self._tc, self._bounds, self._heads, self._ee_ptr, self._ee_col, self._hf, self._hw,
                self._hprev, self._touch, self._wt, self._sf, self._u_ptr, self._u_col, self._lu, self._piv,
                self._flags, q1, v1, acc1, lam1, sol, self._last, log_q, log_lam, self._counters, self._axial,
                self._axial_now, self._refresh_tol)

    #: Positions in :meth:`kernel_arguments` of what is the plant's own (its state and the step's workspace:
    #: the arrays :func:`_advance` writes); the others (the model's kernel data, the method's coefficients, the
    #: tolerances, M's block structure, the empty log) are the same for every plant of one model and one set of
    #: numerical options (what :class:`~flexrobot.batch.PlantBatch` shares).
    OWN_ARGUMENTS = (*range(6, 18), *range(22, 39), 41, 42, 43)

    def conclude(self, state: IntegratorState, k_first: int, status: int) -> IntegratorState:
        """After a compiled call from grid step ``k_first`` that returned ``status`` (its steps done in the
        counters): ``state.t`` at the last converged step; SimulationError naming the time if a step failed.

        Parameters
        ----------
        state : IntegratorState
            The state advanced.
        k_first : int
            The call's first grid step.
        status : int
            What the call returned.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> plant.stepper.conclude(plant.state, 0, 0).t   # nothing done
        0.0
        """
        done = int(self._counters[2])
        t_fail = state.t + (done + 1) * self.h
        state.t = (k_first + done) * self.h
        if status == _OK:
            return state
        self._flags[:] = 0
        self._last[3:] = 1.0
        raise SimulationError(failure_message(status, t_fail, self.max_iter, self._last))

    @property
    def logged(self) -> int:
        """Rows written into the log so far.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))   # at rest, static equilibrium
        >>> stepper, state = plant.stepper, plant.state
        >>> stepper.logged   # nothing recorded yet
        0
        """
        return int(self._counters[3])

    def state_arrays(self, state: IntegratorState) -> IntegratorState:
        """A copy of ``state`` with contiguous float64 arrays of the right sizes (the stepper works on them).

        Parameters
        ----------
        state : IntegratorState
            Any state of the model (e.g. :func:`flexrobot.dynamics.consistent_state`'s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))   # at rest, static equilibrium
        >>> stepper, state = plant.stepper, plant.state
        >>> copy = stepper.state_arrays(state)
        >>> copy.q is state.q, copy.q.dtype
        (False, dtype('float64'))
        """
        f = lambda x: np.array(x, dtype=np.float64)  # noqa: E731
        return IntegratorState(t=float(state.t), q=f(state.q), v=f(state.v), acc=f(state.acc), a=f(state.a),
                               lam=f(state.lam))
