"""The linear algebra of the generalized-alpha Newton matrix, kernel by kernel, against numpy; and the
integrator's degenerate cases: redundant constraints, no constraints, several multipliers.

The kernels' contracts (integrators.py): ``_cholesky_block`` factors the *symmetric part* and refuses a matrix
that is not positive definite; ``_rcholesky_block`` keeps the given factor of the trailing part; ``_lu_factor``
pivots (partial pivoting) and refuses an exactly singular matrix; ``_factor_structured`` finds H's diagonal
blocks ("bounds = [number of blocks, block starts..., n]"), factorises H's symmetric part up to a relative
asymmetry of _SYMMETRY_TOL (inclusive), reuses the factor of a block's trailing part that is unchanged since
the last call (and only then), and solves with the Schur complement of the constraints."""

import numpy as np
import pytest

from flexrobot.errors import SimulationError
from flexrobot.integrators import (_SYMMETRY_TOL, GeneralizedAlpha, IntegratorState, _cholesky_block,
                                   _factor_structured, _lu_factor, _lu_solve, _rcholesky_block, _solve_structured,
                                   kkt_matrix)


def _spd(rng, n, shift=1.0):
    a = rng.standard_normal((n, n))
    return a @ a.T + shift * n * np.eye(n)


class Structured:
    """Workspace and calls of the structured factorisation for n coordinates and m constraints."""

    def __init__(self, n, m):
        self.n, self.m = n, m
        self.hf, self.hw, self.hprev = np.zeros((n, n)), np.zeros((n, n)), np.zeros((n, n))
        self.bounds = np.zeros(n + 2, dtype=np.int64)
        self.prev_bounds = np.full(n + 2, -1, dtype=np.int64)
        self.touch = np.zeros((m, n), dtype=np.bool_)
        self.wt, self.sf = np.zeros((m, n)), np.zeros((m, m))

    def factor(self, h, phi_q):
        z = np.zeros_like(h)
        return _factor_structured(h, z, z, 1.0, 1.0, phi_q, self.hf, self.bounds, self.touch, self.wt, self.sf,
                                  self.hw, self.hprev, self.prev_bounds)

    def solve(self, rhs):
        x = np.array(rhs, dtype=float)
        _solve_structured(self.hf, self.bounds, self.touch, self.wt, self.sf, x)
        return x

    def blocks(self):
        nb = self.bounds[0]
        return [(int(self.bounds[1 + b]), int(self.bounds[2 + b])) for b in range(nb)]


def _block_matrix(rng, blocks, n):
    h = np.zeros((n, n))
    for s, e in blocks:
        h[s:e, s:e] = _spd(rng, e - s)
    return h


def _check_solve(work, h, phi_q, rng, rtol=1e-12):
    rhs = rng.standard_normal(work.n + work.m)
    want = np.linalg.solve(kkt_matrix(h, phi_q), rhs)
    np.testing.assert_allclose(work.solve(rhs), want, rtol=0, atol=rtol * np.abs(want).max())


def test_blocks_are_found_and_the_kkt_system_solved():
    """Three blocks of sizes 2, 4, 3 (in a permuted order of their couplings: one coupling only in the upper
    triangle's far corner), constraints dense over some blocks and absent from others."""
    rng = np.random.default_rng(1)
    n, m = 9, 3
    blocks = [(0, 2), (2, 6), (6, 9)]
    h = _block_matrix(rng, blocks, n)
    h[2, 5] = h[5, 2] = 0.5  # the far corner couples the whole middle block
    h[3, 4] = h[4, 3] = 0.0
    phi_q = np.zeros((m, n))
    phi_q[0, 2:6] = rng.standard_normal(4) + 3.0  # every entry of a block non-zero
    phi_q[1, [0, 7]] = 1.0, -2.0
    phi_q[2, :] = rng.standard_normal(n)
    work = Structured(n, m)
    assert work.factor(h, phi_q)
    assert work.blocks() == blocks
    np.testing.assert_array_equal(work.touch[:, :3], [[False, True, False], [True, False, True], [True, True, True]])
    _check_solve(work, h, phi_q, rng)


def test_a_coupling_given_only_below_the_diagonal_within_the_tolerance_joins_the_blocks():
    """H symmetric to within the tolerance, its tiny coupling written only below the diagonal: the blocks are
    joined and the symmetric part is what is solved (to 1e-15, below the coupling's effect of ~1e-13)."""
    rng = np.random.default_rng(2)
    n = 6
    h = _block_matrix(rng, [(0, 3), (3, 6)], n)
    big = np.abs(h).max()
    h[4, 1] = 0.9 * _SYMMETRY_TOL * big  # only in the lower triangle
    phi_q = np.zeros((1, n))
    phi_q[0, [0, 5]] = 1.0, 1.0
    work = Structured(n, 1)
    assert work.factor(h, phi_q)
    assert work.blocks() == [(0, 6)]
    sym = 0.5 * (h + h.T)
    rhs = np.ones(n + 1)
    want = np.linalg.solve(kkt_matrix(sym, phi_q), rhs)
    np.testing.assert_allclose(work.solve(rhs), want, rtol=0, atol=1e-15 * np.abs(want).max())


def test_the_symmetry_tolerance_is_relative_and_inclusive():
    """Accepted: an asymmetry of exactly _SYMMETRY_TOL times the largest entry, at any scale of H (a relative
    test); refused: just above it."""
    for scale in (1.0, 1e6, 1e-6):
        h = np.array([[1.0, 0.0], [_SYMMETRY_TOL, 1.0]]) * scale  # |h10 - h01| = tol * max|h| (exact)
        assert abs(h[1, 0] - h[0, 1]) == _SYMMETRY_TOL * np.abs(h).max()
        work = Structured(2, 0)
        assert work.factor(h, np.zeros((0, 2)))
        h[1, 0] *= 1.5
        assert not Structured(2, 0).factor(h, np.zeros((0, 2)))
    rng = np.random.default_rng(3)  # a matrix of large entries symmetric to rounding: accepted
    h = 1e8 * _spd(rng, 4)
    h[1, 2] *= 1 + 1e-15
    assert Structured(4, 0).factor(h, np.zeros((0, 4)))
    assert not Structured(4, 0).factor(np.zeros((4, 4)), np.zeros((0, 4)))  # the zero matrix: nothing to factor


def _two_calls(h1, h2, phi_q, rng):
    work = Structured(h1.shape[0], phi_q.shape[0])
    assert work.factor(h1, phi_q)
    _check_solve(work, h1, phi_q, rng)
    assert work.factor(h2, phi_q)
    _check_solve(work, h2, phi_q, rng)
    return work


def test_a_changed_trailing_part_is_refactorised():
    """Second call: the trailing rows of a block changed (all entries scaled; one entry; a new block structure
    with the same number of blocks): the stored factors must not be reused for them."""
    rng = np.random.default_rng(4)
    n, m = 7, 2
    h1 = _block_matrix(rng, [(0, 3), (3, 7)], n)
    phi_q = rng.standard_normal((m, n))
    scaled = h1.copy()
    scaled[3:, 3:] *= 1.7  # every entry of the trailing block differs
    _two_calls(h1, scaled, phi_q, rng)
    one = h1.copy()
    one[5, 6] = one[6, 5] = one[5, 6] + 0.3  # one coupling of the last rows
    _two_calls(h1, one, phi_q, rng)
    last = h1.copy()
    last[6, 6] += 2.0  # only the last diagonal entry
    _two_calls(h1, last, phi_q, rng)
    # the blocks move: [0, 3), [3, 7) -> [0, 2), [2, 7) (row 2 decoupled from 0-1, coupled to the rest)
    moved = h1.copy()
    moved[:2, 2] = moved[2, :2] = 0.0
    moved[2, 3] = moved[3, 2] = 0.4
    work = _two_calls(h1, moved, phi_q, rng)
    assert work.blocks() == [(0, 2), (2, 7)]
    # and from three blocks to two (the count changes)
    three = _block_matrix(rng, [(0, 2), (2, 4), (4, 7)], n)
    two = three.copy()
    two[3, 4] = two[4, 3] = 0.2
    work = _two_calls(three, two, phi_q, rng)
    assert work.blocks() == [(0, 2), (2, 7)]


def test_an_unchanged_trailing_part_keeps_its_stored_factor():
    """The reuse is real (the docstring's cost contract): after a first call, a second with H changed only in
    its leading rows takes the trailing factor from storage. Seen by marking the stored trailing factor (x 2):
    the second solve then reflects the mark; the same matrix without the mark solves exactly."""
    rng = np.random.default_rng(5)
    n = 6
    h1 = _block_matrix(rng, [(0, 6)], n)
    phi_q = rng.standard_normal((1, n))
    h2 = h1.copy()
    h2[0, 0] += 1.0
    h2[0, 1] = h2[1, 0] = h2[0, 1] + 0.2
    h2[1, 1] += 0.5  # rows 0-1 change from their diagonal on, rows 2-5 do not: the trailing part is [2, 6)
    work = Structured(n, 1)
    assert work.factor(h1, phi_q)
    assert work.factor(h2, phi_q)
    _check_solve(work, h2, phi_q, rng)
    clean = work.hf.copy()
    work.factor(h1, phi_q)
    work.hf[2:, 2:] *= 2.0  # mark the trailing factor
    assert work.factor(h2, phi_q)
    np.testing.assert_array_equal(np.triu(work.hf[2:, 2:]), 2.0 * np.triu(clean[2:, 2:]))
    assert not np.allclose(work.hf[:2, :2], clean[:2, :2])  # rows 0-1 computed from the marked trailing factor
    # a call with nothing stored (a fresh workspace) ignores whatever is in its factor array
    fresh = Structured(n, 1)
    fresh.hf[:] = 7.0
    assert fresh.factor(h2, phi_q)
    _check_solve(fresh, h2, phi_q, rng)


def test_cholesky_factors_the_symmetric_part_and_refuses_what_is_not_positive_definite():
    rng = np.random.default_rng(6)
    a = _spd(rng, 5)
    skew = rng.standard_normal((5, 5))
    b = a + (skew - skew.T)  # symmetric part a
    work = b.copy()
    assert _cholesky_block(work, 0, 5)
    np.testing.assert_allclose(np.tril(work), np.linalg.cholesky(a), rtol=1e-12, atol=1e-12)
    work = np.zeros((7, 7))
    work[1:6, 1:6] = a  # a block inside a larger array
    assert _cholesky_block(work, 1, 6)
    np.testing.assert_allclose(np.tril(work[1:6, 1:6]), np.linalg.cholesky(a), rtol=1e-12, atol=1e-12)
    for bad in (np.array([[1.0, 1.0], [1.0, 1.0]]), np.array([[1.0, 2.0], [2.0, 1.0]]), -np.eye(2)):
        assert not _cholesky_block(bad.copy(), 0, 2)
        assert not _rcholesky_block(np.zeros((2, 2)), bad.copy(), 0, 2, 2)


def test_reverse_cholesky_is_upper_from_the_last_column_and_keeps_a_given_trailing_factor():
    rng = np.random.default_rng(7)
    a = _spd(rng, 5)
    u = np.zeros((5, 5))
    assert _rcholesky_block(u, a, 0, 5, 5)
    up = np.triu(u)
    np.testing.assert_allclose(up @ up.T, a, rtol=1e-12, atol=1e-12)
    # trailing part given (t = 3): only columns 0-2 are computed, with the stored u[3:, 3:]
    given = np.zeros((5, 5))
    given[3:, 3:] = u[3:, 3:]
    assert _rcholesky_block(given, a, 0, 5, 3)
    np.testing.assert_allclose(np.triu(given), up, rtol=1e-12, atol=1e-12)


def test_lu_pivots_and_refuses_an_exactly_singular_matrix():
    rng = np.random.default_rng(8)
    for a in (rng.standard_normal((6, 6)), kkt_matrix(_spd(rng, 4), rng.standard_normal((2, 4))),
              np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 3.0], [4.0, 5.0, 0.0]])):
        lu, piv = a.copy(), np.zeros(a.shape[0], dtype=np.int64)
        assert _lu_factor(lu, piv)
        rhs = rng.standard_normal(a.shape[0])
        x = rhs.copy()
        _lu_solve(lu, piv, x)
        np.testing.assert_allclose(a @ x, rhs, rtol=0, atol=1e-12 * np.abs(rhs).max() * np.linalg.cond(a))
        # partial pivoting: every multiplier of L at most 1 in size
        assert np.abs(np.tril(lu, -1)).max() <= 1.0
    a = np.array([[0.0, 1.0], [1.0, 0.0]])  # a zero first pivot: needs the row exchange
    lu, piv = a.copy(), np.zeros(2, dtype=np.int64)
    assert _lu_factor(lu, piv) and piv[0] == 1
    singular = np.array([[1.0, 2.0, 3.0], [2.0, 4.0, 6.0], [0.0, 1.0, 1.0]])
    assert not _lu_factor(singular.copy(), np.zeros(3, dtype=np.int64))
    assert not _lu_factor(np.zeros((2, 2)), np.zeros(2, dtype=np.int64))


class PointMass:
    """A 1 kg point in 3D under gravity g with linear constraints G q = 0 (rows given); no stiffness."""

    n = 3
    tangent_k = tangent_c = np.zeros((3, 3))

    def __init__(self, rows, g=(1.0, 2.0, -9.81)):
        self.rows = np.array(rows, dtype=float).reshape(-1, 3)
        self.g = np.array(g)

    def residual_parts(self, q, v, t, inputs=None):
        return np.eye(3), self.g.copy()

    def constraints(self, q, t):
        return self.rows @ q

    def constraint_jacobian(self, q, t):
        return self.rows.copy()


def _start(system):
    """At rest at the origin with the consistent acceleration (the free fall's projection; lstsq: the redundant
    system's too)."""
    m = system.rows.shape[0]
    sol = np.linalg.lstsq(kkt_matrix(np.eye(3), system.rows), np.concatenate([system.g, np.zeros(m)]), rcond=None)[0]
    return IntegratorState(t=0.0, q=np.zeros(3), v=np.zeros(3), acc=sol[:3], a=sol[:3].copy(), lam=np.zeros(m))


def test_two_multipliers_are_the_reactions_of_the_constraints():
    """x = 0 and y = 0: the point falls along z at g_z; the multipliers are the reactions lambda = (g_x, g_y)
    (M q_ddot + Phi_q^T lambda = F)."""
    system = PointMass([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    integ = GeneralizedAlpha(system, 1e-2)
    state = _start(system)
    for _ in range(20):
        state = integ.step(state)
    np.testing.assert_allclose(state.lam, [1.0, 2.0], rtol=1e-9)
    np.testing.assert_allclose(state.q[:2], 0.0, atol=1e-12)
    np.testing.assert_allclose(state.q[2], -9.81 * 0.2 ** 2 / 2, rtol=1e-9)  # exact for a constant acceleration
    assert integ.factorizations == 20  # one per step (not reused across steps here)
    assert integ._fac is not None and integ._fac.n == 3 and integ._fac.m == 2
    kept = integ._fac
    integ.step(state)
    assert integ._fac is kept  # the storage is allocated once


def test_redundant_constraints_are_refused_as_singular():
    """x = 0 twice: the multipliers are not unique. The Schur complement is exactly singular, the structured
    factorisation refuses it, and the dense LU fallback of the KKT matrix finds it singular too: the step stops
    naming the time (no NaN, no arbitrary multipliers)."""
    system = PointMass([[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]])
    with pytest.raises(SimulationError, match=r"t = 0\.01 s: the Newton iteration matrix is singular"):
        GeneralizedAlpha(system, 1e-2).step(_start(system))
    # the same constraint once: fine
    once = PointMass([[1.0, 0.0, 0.0]])
    assert np.isclose(GeneralizedAlpha(once, 1e-2).step(_start(once)).lam[0], 1.0)


def test_a_system_without_constraints_falls_freely():
    system = PointMass(np.zeros((0, 3)))
    integ = GeneralizedAlpha(system, 1e-2)
    state = _start(system)
    for _ in range(10):
        state = integ.step(state)
    np.testing.assert_allclose(state.q, system.g * 0.1 ** 2 / 2, rtol=1e-9)
    assert state.lam.shape == (0,)
