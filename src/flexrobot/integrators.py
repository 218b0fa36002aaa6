"""Generalized-alpha integration of the constrained, stiff equations of motion (index 3).

Solves  M(q) q_ddot + Phi_q^T lambda = F(q, q_dot, t),  Phi(q, t) = 0  with the generalized-alpha method
for constrained mechanical systems of Arnold & Bruels ("Convergence of the generalized-alpha scheme for
constrained mechanical systems", Multibody Syst. Dyn. 18, 2007): second order, unconditionally stable,
with numerical damping of the high frequencies set by rho_inf (1 = none, 0 = asymptotic annihilation).
The elastic modes of the driven links (axial ~1.6 kHz, torsion ~1 kHz) are far above what a 1 ms step
resolves: they are damped numerically instead of forcing tiny steps. The position constraints are met
at every step to the Newton tolerance (no drift); the Newton system is scaled as in Bottasso, Bauchau &
Cardona (SIAM J. Sci. Comput. 29, 2007) so that its condition does not grow as 1/h^2.

The Newton iteration matrix is  [M + (gamma'/beta') C_t + K_t / beta', Phi_q^T; Phi_q, 0]  with K_t, C_t the
constant elastic stiffness and damping (``RobotModel.tangent_stiffness_damping``); it is formed at the
predictor and factorised once per step, and reused across the step's iterations (modified Newton).

Cost (docs/performance.md). The factorisation exploits the matrix's structure instead of a dense LU:
H = M + (gamma'/beta') C_t + K_t / beta' splits into diagonal blocks, found from its non-zeros (for the robot
one block per chain and the platform's coordinates), each block is Cholesky-factorised (from its last
column back, so that the factor of a trailing part unchanged since the last step, for the robot the elastic
coordinates' constant block, is kept: the same numbers as recomputing it), and the constraints enter
through the Schur complement S = Phi_q H^-1 Phi_q^T (m x m), also Cholesky-factorised;
if H is not symmetric positive definite on its own the whole matrix is LU-factorised instead. The
residual, the solve and the update of an iteration run in one compiled kernel (numba). If the system
offers ``evaluate(q, v, t, inputs) -> (M, F, Phi, Phi_q)``, one call per iteration gives all four (one pass
over the kinematics); otherwise ``residual_parts``, ``constraints`` and ``constraint_jacobian`` are called.

The factors are not reused across steps here: with this stopping test on q alone the multipliers (the
drive torques) would converge more slowly than it sees (1e-8 to 1e-6 relative instead of 1e-10).

This class integrates any system with the protocol above, in Python per step; it is the reference for the
robot's compiled step loop (:mod:`flexrobot.stepper`, the same method with a constant-acceleration
predictor, a stopping test on q and the multipliers, and factors reused across steps), which the robot's
runs use.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit

from .errors import SimulationError


#: reassociation lets LLVM vectorise the kernels' dot products (only the rounding changes; NaN/inf are kept)
_FAST = {"reassoc", "contract"}

#: relative asymmetry of H up to which its symmetric part is factorised (Cholesky); beyond: dense LU
_SYMMETRY_TOL = 1e-12


def kkt_matrix(upper, phi_q, out=None) -> np.ndarray:
    """The saddle-point (KKT) matrix [[A, Phi_q^T], [Phi_q, 0]] of a constrained system: the one assembly.

    Every dense solve with the constraint Jacobian bordering a square block goes through it: the Newton
    matrix of the generalized-alpha step (A = M + (gamma'/beta') C_t + K_t / beta', the dense fallback of
    :class:`GeneralizedAlpha`), the consistent initial state (A = M, :func:`flexrobot.dynamics.consistent_state`)
    and the static equilibrium (A = K_t, :func:`flexrobot.dynamics.static_equilibrium`). The robot's compiled
    step loop keeps its own copy inside the numba kernel (``stepper._factor_dense``), which cannot call this.

    Parameters
    ----------
    upper : ndarray (n, n)
        The upper-left block A (mass, stiffness or iteration matrix).
    phi_q : ndarray (m, n)
        The constraint Jacobian Phi_q.
    out : ndarray (n + m, n + m), optional
        Where to write it (a preallocated workspace); default a new array.

    Returns
    -------
    ndarray (n + m, n + m)
        ``out`` (or the new array) holding [[A, Phi_q^T], [Phi_q, 0]].

    Examples
    --------
    >>> kkt_matrix(2.0 * np.eye(2), np.array([[1.0, 1.0]]))
    array([[2., 0., 1.],
           [0., 2., 1.],
           [1., 1., 0.]])
    """
    n, m = phi_q.shape[1], phi_q.shape[0]
    if out is None:
        out = np.empty((n + m, n + m))
    out[:n, :n] = upper
    out[:n, n:] = phi_q.T
    out[n:, :n] = phi_q
    out[n:, n:] = 0.0
    return out


@njit(cache=True, fastmath=_FAST)
def _cholesky_block(a, s, e):
    """Cholesky factor L (lower triangle, in place) of the symmetric part of a[s:e, s:e]. False if not
    positive definite."""
    for j in range(s, e):
        for i in range(j + 1, e):
            a[i, j] = 0.5 * (a[i, j] + a[j, i])
    for j in range(s, e):
        d = a[j, j]
        for k in range(s, j):
            d -= a[j, k] * a[j, k]
        if not d > 0.0:
            return False
        ljj = np.sqrt(d)
        a[j, j] = ljj
        for i in range(j + 1, e):
            acc = a[i, j]
            for k in range(s, j):
                acc -= a[i, k] * a[j, k]
            a[i, j] = acc / ljj
    return True


@njit(cache=True, fastmath=_FAST)
def _forward_block(a, s, e, x):
    """x[s:e] <- L^-1 x[s:e] (L: the lower triangle of a[s:e, s:e])."""
    for i in range(s, e):
        acc = x[i]
        for k in range(s, i):
            acc -= a[i, k] * x[k]
        x[i] = acc / a[i, i]


@njit(cache=True, fastmath=_FAST)
def _backward_block(a, s, e, x):
    """x[s:e] <- L^-T x[s:e]."""
    for i in range(e - 1, s - 1, -1):
        xi = x[i] / a[i, i]
        x[i] = xi
        for k in range(s, i):
            x[k] -= a[i, k] * xi


@njit(cache=True, fastmath=_FAST)
def _rcholesky_block(u, h, s, e, t):
    """U U^T = h[s:e, s:e] (symmetric) with U upper triangular, in the upper triangle of u[s:e, s:e], computed
    from the last column back. U's trailing part u[t:e, t:e] depends on h[t:e, t:e] only: it is taken as
    already in ``u`` (the factor of an unchanged trailing block; t = e: nothing reused). False if h is not
    positive definite."""
    for j in range(e - 1, s - 1, -1):
        if j >= t:
            ujj = u[j, j]
        else:
            d = h[j, j]
            for k in range(j + 1, e):
                d -= u[j, k] * u[j, k]
            if not d > 0.0:
                return False
            ujj = np.sqrt(d)
            u[j, j] = ujj
        for i in range(s, min(j, t)):
            acc = h[i, j]
            for k in range(j + 1, e):
                acc -= u[i, k] * u[j, k]
            u[i, j] = acc / ujj
    return True


@njit(cache=True, fastmath=_FAST)
def _uinv_block(u, s, e, x):
    """x[s:e] <- U^-1 x[s:e] (U: the upper triangle of u[s:e, s:e])."""
    for i in range(e - 1, s - 1, -1):
        acc = x[i]
        for k in range(i + 1, e):
            acc -= u[i, k] * x[k]
        x[i] = acc / u[i, i]


@njit(cache=True, fastmath=_FAST)
def _utinv_block(u, s, e, x):
    """x[s:e] <- U^-T x[s:e]."""
    for i in range(s, e):
        xi = x[i] / u[i, i]
        x[i] = xi
        for k in range(i + 1, e):
            x[k] -= u[i, k] * xi


@njit(cache=True, fastmath=_FAST)
def _lu_factor(a, piv):
    """LU with partial pivoting of a (in place, unit lower L below the diagonal); piv[k]: the row exchanged
    with row k at step k. False if singular."""
    n = a.shape[0]
    row = np.empty(n)
    for k in range(n):
        p, pmax = k, abs(a[k, k])
        for i in range(k + 1, n):
            if abs(a[i, k]) > pmax:
                p, pmax = i, abs(a[i, k])
        piv[k] = p
        if not (pmax > 0.0 and np.isfinite(pmax)):
            return False
        if p != k:
            for j in range(n):
                a[k, j], a[p, j] = a[p, j], a[k, j]
        inv = 1.0 / a[k, k]
        for j in range(k + 1, n):
            row[j] = a[k, j]
        for i in range(k + 1, n):
            f = a[i, k] * inv
            a[i, k] = f
            if f != 0.0:
                for j in range(k + 1, n):
                    a[i, j] -= f * row[j]
    return True


@njit(cache=True, fastmath=_FAST)
def _lu_solve(a, piv, x):
    """Solve with the factors of :func:`_lu_factor`, in place."""
    n = a.shape[0]
    for k in range(n):
        p = piv[k]
        if p != k:
            x[k], x[p] = x[p], x[k]
    for i in range(1, n):
        acc = x[i]
        for j in range(i):
            acc -= a[i, j] * x[j]
        x[i] = acc
    for i in range(n - 1, -1, -1):
        acc = x[i]
        for j in range(i + 1, n):
            acc -= a[i, j] * x[j]
        x[i] = acc / a[i, i]


@njit(cache=True, fastmath=_FAST)
def _factor_structured(mass, tc, tk, c_c, c_k, phi_q, hf, bounds, touch, wt, sf, hw, hprev, prev_bounds):
    """Factorise [H, Phi_q^T; Phi_q, 0], H = M + c_c C_t + c_k K_t, by its structure.

    H splits into diagonal blocks, found from its non-zeros (for the robot: each chain, the platform's
    coordinates); each block's symmetric part is Cholesky-factorised from its last column back,
    H_b = U_b U_b^T (``hf``). The factor of a block's trailing part that is unchanged since the last call
    (for the robot the elastic coordinates' constant M_ee + c_c C + c_k K) is reused: it is the same
    computation on the same numbers. With W = U^-1 Phi_q^T (``wt`` = W^T, zero outside the blocks a
    constraint touches, ``touch``), the Schur complement S = Phi_q H^-1 Phi_q^T = W^T W is Cholesky-factorised
    too (``sf``, lower). ``bounds`` = [number of blocks, block starts..., n]; ``hw``: work array;
    ``hprev``, ``prev_bounds``: H and its blocks at the last call (prev_bounds[0] = -1: none). Returns
    False if H is not symmetric (to ``_SYMMETRY_TOL``) or a factor is not positive definite.
    """
    n, m = mass.shape[0], phi_q.shape[0]
    big = 0.0
    far = np.empty(n, dtype=np.int64)  # far[i]: the farthest index coupled to i (by H[i, j] or H[j, i], j > i)
    for i in range(n):
        far[i] = i
    for i in range(n):
        for j in range(n):
            h = mass[i, j] + c_c * tc[i, j] + c_k * tk[i, j]
            hw[i, j] = h
            if h != 0.0:
                big = max(big, abs(h))
                if j > i:
                    far[i] = max(far[i], j)
                elif i > far[j]:
                    far[j] = i
    prev_nb = prev_bounds[0]
    prev_bounds[0] = -1  # invalid until this factorisation succeeds
    if not big > 0.0:
        return False
    nb, reach, start = 0, -1, 0
    for i in range(n):
        reach = max(reach, far[i])
        if reach == i:
            bounds[1 + nb] = start
            nb += 1
            start = i + 1
    bounds[0] = nb
    bounds[1 + nb] = n
    reuse = prev_nb == nb
    for b in range(1, nb + 2):
        reuse = reuse and bounds[b] == prev_bounds[b]
    for b in range(nb):  # H is zero outside its blocks: its symmetry is that of the blocks
        s, e = bounds[1 + b], bounds[2 + b]
        for i in range(s, e):
            for j in range(s, i):
                if abs(hw[i, j] - hw[j, i]) > _SYMMETRY_TOL * big:
                    return False
                sym = 0.5 * (hw[i, j] + hw[j, i])
                hw[i, j] = sym
                hw[j, i] = sym
        t = e  # the trailing part hw[t:e, t:e] equals the last call's: its factor is still in hf
        if reuse:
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
    for i in range(n):
        for j in range(n):
            hprev[i, j] = hw[i, j]
    for k in range(m):
        for j in range(n):
            wt[k, j] = phi_q[k, j]
        for b in range(nb):
            touch[k, b] = False
            for j in range(bounds[1 + b], bounds[2 + b]):
                if phi_q[k, j] != 0.0:
                    touch[k, b] = True
                    break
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
    if m > 0 and not _cholesky_block(sf, 0, m):
        return False
    for b in range(nb + 2):
        prev_bounds[b] = bounds[b]
    return True


@njit(cache=True, fastmath=_FAST)
def _schur_solve(bounds, touch, wt, sf, x):
    """The constraints' part of the structured solve, in place on x = [u (n); r2 (m)], u = U^-1 r1 done: y from
    (W^T W) y = W^T u - r2 (``sf``: the Cholesky factor of W^T W) on the blocks each row of W touches
    (``touch[k, b]``), then u -= W y, x2 = y. Nothing to do without constraints (m = 0)."""
    m = sf.shape[0]
    n, nb = x.shape[0] - m, bounds[0]
    for k in range(m):
        acc = -x[n + k]
        for b in range(nb):
            if touch[k, b]:
                for j in range(bounds[1 + b], bounds[2 + b]):
                    acc += wt[k, j] * x[j]
        x[n + k] = acc
    _forward_block(sf, 0, m, x[n:])
    _backward_block(sf, 0, m, x[n:])
    for k in range(m):
        yk = x[n + k]
        for b in range(nb):
            if touch[k, b]:
                for j in range(bounds[1 + b], bounds[2 + b]):
                    x[j] -= wt[k, j] * yk


@njit(cache=True, fastmath=_FAST)
def _solve_structured(hf, bounds, touch, wt, sf, x):
    """Solve with the factors of :func:`_factor_structured`, in place on x = [r1 (n); r2 (m)]:
    u = U^-1 r1, (W^T W) y = W^T u - r2, x1 = U^-T (u - W y), x2 = y."""
    n, m = hf.shape[0], sf.shape[0]
    nb = bounds[0]
    for b in range(nb):
        _uinv_block(hf, bounds[1 + b], bounds[2 + b], x)
    _schur_solve(bounds, touch, wt, sf, x)
    for b in range(nb):
        _utinv_block(hf, bounds[1 + b], bounds[2 + b], x)


@njit(cache=True, fastmath=_FAST)
def _newton_correction(mass, force, phi, phi_q, dense, hf, bounds, touch, wt, sf, lu, piv,
                       beta_p, gamma_p, q, v, acc, lam, sol):
    """One modified-Newton correction, in place: residual res = M acc + Phi_q^T lam - F, solve
    [iteration matrix] sol = [-res / beta', -Phi] with the stored factors (``dense``: the LU ones), then
    q += dq, v += gamma' dq, acc += beta' dq, lam += beta' sol[n:]. Returns (max |dq|, max |Phi|, dq finite)."""
    n, m = mass.shape[0], phi.shape[0]
    for i in range(n):  # (explicit loops: no BLAS call, whose thread pool costs more than it gains here)
        r = 0.0
        for j in range(n):
            r += mass[i, j] * acc[j]
        sol[i] = r - force[i]
    for k in range(m):
        lk = lam[k]
        for j in range(n):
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
        _solve_structured(hf, bounds, touch, wt, sf, sol)
    dq_max = 0.0
    finite = True
    for i in range(n):
        d = sol[i]
        q[i] += d
        v[i] += gamma_p * d
        acc[i] += beta_p * d
        if not np.isfinite(d):
            finite = False
        dq_max = max(dq_max, abs(d))
    for k in range(m):
        lam[k] += beta_p * sol[n + k]
    return dq_max, phi_err, finite


@njit(cache=True)
def _predict(q, v, acc, a, h, alpha_m, alpha_f, gamma, beta):
    """Generalized-alpha predictor (zero q_ddot correction): returns q1, v1 and the pseudo-acceleration a1."""
    n = q.shape[0]
    q1, v1, a1 = np.empty(n), np.empty(n), np.empty(n)
    for i in range(n):
        ai = (alpha_f * acc[i] - alpha_m * a[i]) / (1.0 - alpha_m)
        a1[i] = ai
        v1[i] = v[i] + h * (1.0 - gamma) * a[i] + h * gamma * ai
        q1[i] = q[i] + h * v[i] + h * h * (0.5 - beta) * a[i] + h * h * beta * ai
    return q1, v1, a1


class _Factors:
    """Preallocated storage of the iteration matrix's factors (structured, or dense LU as the fallback)."""

    def __init__(self, n: int, m: int):
        self.n, self.m = n, m
        self.dense = False
        self.hf = np.zeros((n, n))
        self.bounds = np.zeros(n + 2, dtype=np.int64)
        self.touch = np.zeros((m, n), dtype=np.bool_)
        self.wt = np.zeros((m, n))
        self.sf = np.zeros((m, m))
        self.hw = np.zeros((n, n))
        self.hprev = np.zeros((n, n))
        self.prev_bounds = np.full(n + 2, -1, dtype=np.int64)
        self.lu = np.zeros((0, 0))
        self.piv = np.zeros(0, dtype=np.int64)

    def arrays(self):
        return self.dense, self.hf, self.bounds, self.touch, self.wt, self.sf, self.lu, self.piv


def _f64(x) -> np.ndarray:
    return np.ascontiguousarray(x, dtype=np.float64)


class _NewtonFailure(Exception):
    """A step's Newton iteration failed (the message is the SimulationError's)."""


@dataclass(frozen=True)
class GeneralizedAlphaParameters:
    """alpha_m, alpha_f, gamma, beta from the spectral radius at infinity rho_inf (Chung & Hulbert 1993).

    Attributes
    ----------
    rho_inf : float
        Spectral radius at infinite frequency, in [0, 1] (1: no numerical damping).

    Examples
    --------
    >>> p = GeneralizedAlphaParameters(1.0)   # no numerical damping: the trapezoidal rule
    >>> p.gamma, p.beta
    (0.5, 0.25)
    """

    rho_inf: float = 0.8

    @property
    def alpha_m(self) -> float:
        """alpha_m = (2 rho_inf - 1) / (rho_inf + 1) (Chung & Hulbert's Eq. 25).

        Examples
        --------
        >>> round(GeneralizedAlphaParameters(0.8).alpha_m, 4)
        0.3333
        """
        return (2.0 * self.rho_inf - 1.0) / (self.rho_inf + 1.0)

    @property
    def alpha_f(self) -> float:
        """alpha_f = rho_inf / (rho_inf + 1) (Chung & Hulbert's Eq. 25).

        Examples
        --------
        >>> round(GeneralizedAlphaParameters(0.8).alpha_f, 4)
        0.4444
        """
        return self.rho_inf / (self.rho_inf + 1.0)

    @property
    def gamma(self) -> float:
        """gamma = 1/2 + alpha_f - alpha_m: second-order accuracy.

        Examples
        --------
        >>> round(GeneralizedAlphaParameters(0.8).gamma, 4)
        0.6111
        """
        return 0.5 + self.alpha_f - self.alpha_m

    @property
    def beta(self) -> float:
        """beta = (gamma + 1/2)^2 / 4: unconditional stability with the most high-frequency damping.

        Examples
        --------
        >>> round(GeneralizedAlphaParameters(0.8).beta, 4)
        0.3086
        """
        return 0.25 * (self.gamma + 0.5) ** 2


@dataclass
class IntegratorState:
    """q, q_dot, q_ddot, the pseudo-acceleration a and the multipliers at time t.

    Attributes
    ----------
    t : float
        Time (s).
    q, v, acc : ndarray (n,)
        Coordinates, their rates and accelerations.
    a : ndarray (n,)
        The generalized-alpha pseudo-acceleration (equal to ``acc`` at a consistent start).
    lam : ndarray (m,)
        Lagrange multipliers of the constraints.

    Examples
    --------
    >>> s = IntegratorState(t=0.0, q=np.zeros(2), v=np.zeros(2), acc=np.zeros(2), a=np.zeros(2), lam=np.zeros(1))
    >>> s.q.shape, s.lam.shape
    ((2,), (1,))
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    acc: np.ndarray
    a: np.ndarray
    lam: np.ndarray


class GeneralizedAlpha:
    """Fixed-step generalized-alpha integrator for ``system``.

    Parameters
    ----------
    system : object
        Provides ``n`` (coordinates), ``residual_parts(q, v, t) -> (M, F)``, ``constraints(q, t)`` and
        ``constraint_jacobian(q, t)``, and constant ``tangent_k``, ``tangent_c`` (n x n); optionally
        ``evaluate(q, v, t, inputs) -> (M, F, Phi, Phi_q)`` (used instead of the three, if present; the
        arrays it returns may be buffers that the next call overwrites) and ``tangent_stiffness(q)`` (n x n,
        used instead of ``tangent_k`` at each step's predictor: the geometric stiffening).
    step_s : float
        Time step h (s).
    rho_inf : float
        Spectral radius at infinite frequency, in [0, 1].
    tol : float
        Newton tolerance on the scaled correction and the constraint residual.
    max_iter : int
        Newton iterations before the step is declared diverged.

    Examples
    --------
    >>> class Pendulum:   # a unit point mass on a 1 m rod: Phi = (|q|^2 - 1) / 2, q = (x, y) in m
    ...     n = 2
    ...     tangent_k = tangent_c = np.zeros((2, 2))
    ...     def residual_parts(self, q, v, t, inputs=None):
    ...         return np.eye(2), np.array([0.0, -9.81])   # M, F: gravity
    ...     def constraints(self, q, t):
    ...         return np.array([0.5 * (q @ q - 1.0)])
    ...     def constraint_jacobian(self, q, t):
    ...         return q.reshape(1, 2)
    >>> g = np.array([0.0, -9.81])
    >>> state = IntegratorState(t=0.0, q=np.array([1.0, 0.0]), v=np.zeros(2), acc=g, a=g, lam=np.zeros(1))
    >>> integrator = GeneralizedAlpha(Pendulum(), 1e-3)
    >>> for _ in range(100):   # 0.1 s of the pendulum released horizontally
    ...     state = integrator.step(state)
    >>> round(state.t, 3), round(float(np.hypot(*state.q)), 12)   # s; the rod's length is kept (m)
    (0.1, 1.0)
    >>> energy = 0.5 * state.v @ state.v + 9.81 * state.q[1]   # J, 0 at the start
    >>> bool(abs(energy) < 1e-6)
    True
    """

    def __init__(self, system, step_s: float, rho_inf: float = 0.8, tol: float = 1e-10, max_iter: int = 30):
        if not step_s > 0:
            raise ValueError("step_s must be > 0")
        if not 0.0 <= rho_inf <= 1.0:
            raise ValueError("rho_inf must be in [0, 1]")
        self.system = system
        self.h = float(step_s)
        self.p = GeneralizedAlphaParameters(rho_inf)
        self.tol = tol
        self.max_iter = max_iter
        p = self.p
        self.beta_p = (1.0 - p.alpha_m) / (p.beta * self.h**2 * (1.0 - p.alpha_f))
        self.gamma_p = p.gamma / (p.beta * self.h)
        self._coefficients = (p.alpha_m, p.alpha_f, p.gamma, p.beta)
        self.iterations = 0
        #: number of factorisations of the iteration matrix so far
        self.factorizations = 0
        self._fac = None
        self._fac_args = ()
        self._evaluate = getattr(system, "evaluate", None)
        self._tangent_stiffness = getattr(system, "tangent_stiffness", None)

    def step(self, state: IntegratorState, inputs=None) -> IntegratorState:
        """Advance one step h from ``state`` (Newton on M acc + Phi_q^T lambda = F, Phi = 0 at t + h).

        Parameters
        ----------
        state : IntegratorState
            The state at t (not modified).
        inputs : object, optional
            Passed to the system's force function (e.g. drive torques, N m).

        Returns
        -------
        IntegratorState
            The state at t + h.

        Raises
        ------
        SimulationError
            Naming the time, if the state becomes non-finite or Newton fails.

        Examples
        --------
        >>> class Pendulum:   # a unit point mass on a 1 m rod: Phi = (|q|^2 - 1) / 2, q = (x, y) in m
        ...     n = 2
        ...     tangent_k = tangent_c = np.zeros((2, 2))
        ...     def residual_parts(self, q, v, t, inputs=None):
        ...         return np.eye(2), np.array([0.0, -9.81])   # M, F: gravity
        ...     def constraints(self, q, t):
        ...         return np.array([0.5 * (q @ q - 1.0)])
        ...     def constraint_jacobian(self, q, t):
        ...         return q.reshape(1, 2)
        >>> g = np.array([0.0, -9.81])
        >>> state = IntegratorState(t=0.0, q=np.array([1.0, 0.0]), v=np.zeros(2), acc=g, a=g, lam=np.zeros(1))
        >>> integrator = GeneralizedAlpha(Pendulum(), 1e-3)
        >>> new = integrator.step(state)
        >>> new.t, integrator.factorizations, round(float(new.q[1]) * 1e6, 2)   # s; y in um: g h^2 / 2 fallen
        (0.001, 1, -4.9)
        """
        with np.errstate(over="ignore", invalid="ignore"):  # divergence is detected and reported below
            try:
                return self._step(state, inputs)
            except _NewtonFailure as err:
                raise SimulationError(str(err)) from None

    def _parts(self, q1, v1, t1, inputs):
        sys_ = self.system
        if self._evaluate is not None:
            mass, force, phi, phi_q = self._evaluate(q1, v1, t1, inputs)
        else:
            mass, force = sys_.residual_parts(q1, v1, t1, inputs)
            phi, phi_q = sys_.constraints(q1, t1), sys_.constraint_jacobian(q1, t1)
        return _f64(mass), _f64(force), _f64(phi), _f64(phi_q)

    def _factorize(self, mass, phi_q, t1, q1):
        """Factorise [M + (gamma'/beta') C_t + K_t / beta', Phi_q^T; Phi_q, 0] (structured; dense LU fallback)."""
        sys_ = self.system
        n, m = mass.shape[0], phi_q.shape[0]
        fac = self._fac
        if fac is None or (fac.n, fac.m) != (n, m):
            fac = self._fac = _Factors(n, m)
        tc = _f64(sys_.tangent_c)
        tk = _f64(sys_.tangent_k if self._tangent_stiffness is None else self._tangent_stiffness(q1))
        c_c, c_k = self.gamma_p / self.beta_p, 1.0 / self.beta_p
        self.factorizations += 1
        fac.dense = not _factor_structured(mass, tc, tk, c_c, c_k, phi_q, fac.hf, fac.bounds, fac.touch,
                                           fac.wt, fac.sf, fac.hw, fac.hprev, fac.prev_bounds)
        if fac.dense:  # H not symmetric positive definite on its own: LU of the whole matrix
            size = n + m
            if fac.lu.shape[0] != size:
                fac.lu, fac.piv = np.zeros((size, size)), np.zeros(size, dtype=np.int64)
            kkt_matrix(mass + c_c * tc + c_k * tk, phi_q, out=fac.lu)
            if not _lu_factor(fac.lu, fac.piv):
                raise _NewtonFailure(f"t = {t1:.6g} s: the Newton iteration matrix is singular")
        self._fac_args = fac.arrays()

    def _step(self, state, inputs):
        h, (alpha_m, alpha_f, gamma, beta) = self.h, self._coefficients
        t1 = state.t + h
        q1, v1, a1 = _predict(_f64(state.q), _f64(state.v), _f64(state.acc), _f64(state.a), h,
                              alpha_m, alpha_f, gamma, beta)
        acc1 = np.zeros(len(q1))
        lam = np.array(state.lam, dtype=np.float64)
        n = len(q1)
        sol = np.empty(n + len(lam))
        dq_max = phi_err = np.inf
        for it in range(self.max_iter):
            mass, force, phi, phi_q = self._parts(q1, v1, t1, inputs)
            if it == 0:
                self._factorize(mass, phi_q, t1, q1)
            dq_max, phi_err, finite = _newton_correction(mass, force, phi, phi_q, *self._fac_args,
                                                         self.beta_p, self.gamma_p, q1, v1, acc1, lam, sol)
            self.iterations += 1
            if not finite:
                raise _NewtonFailure(f"t = {t1:.6g} s: the state became NaN/inf in the Newton iteration")
            if dq_max < self.tol and phi_err < 10 * self.tol:
                break
        else:
            raise _NewtonFailure(
                f"t = {t1:.6g} s: Newton did not converge in {self.max_iter} iterations "
                f"(last correction {dq_max:.3g}, constraint error {phi_err:.3g})"
            )
        a1 += (1.0 - alpha_f) / (1.0 - alpha_m) * acc1
        return IntegratorState(t=t1, q=q1, v=v1, acc=acc1, a=a1, lam=lam)
