"""The Newton iteration of generalized-alpha on linear constrained systems, where its matrix is exact.

For M q_ddot + C q_dot + K q + G^T lambda = f(t), G q = g(t) (M may change with t, not with q) the iteration
matrix [M + (gamma'/beta') C + K/beta', G^T; G, 0] is the exact Jacobian of the step's equations, so one
correction solves the step and the second only confirms it: exactly 2 iterations per step. A factorisation
or solve that is off (the structured Cholesky blocks and Schur complement, the reuse of a block's unchanged
trailing factor, the dense LU fallback for a non-symmetric matrix) still converges in modified Newton, but
needs more iterations: this is what these tests see. With constant M and g = 0 the motion is also compared
with the exact solution (null space of G, matrix exponential).
"""

import numpy as np
import pytest
from scipy.linalg import expm, null_space

from flexrobot.integrators import GeneralizedAlpha, IntegratorState

BLOCKS = 3  # like the robot: blocks of coupled coordinates (the chains), coupled only through constraints
SIZE = 3


def _block_diagonal(rng, scale, shift):
    out = np.zeros((BLOCKS * SIZE, BLOCKS * SIZE))
    for b in range(BLOCKS):
        a = rng.normal(size=(SIZE, SIZE))
        out[b * SIZE:(b + 1) * SIZE, b * SIZE:(b + 1) * SIZE] = scale * (a @ a.T + shift * np.eye(SIZE))
    return out


class LinearSystem:
    """Three coupled 3-coordinate blocks joined by four linear constraints (each touches two or three blocks). ``mass_rate``: the first coordinate's mass of each block varies as
    1 + mass_rate sin(t) (the rest of each block is constant, as the robot's elastic coordinates); ``skew``:
    a gyroscopic (skew) part of the damping, which makes the iteration matrix non-symmetric;
    ``constraint_scale``: the constraint rows multiplied by it (the same motion)."""

    def __init__(self, mass_rate=0.0, skew=0.0, forcing=0.0, seed=3, constraint_scale=1.0):
        rng = np.random.default_rng(seed)
        self.n = BLOCKS * SIZE
        self.m0 = _block_diagonal(rng, 1.0, 1.0)
        self.k = _block_diagonal(rng, 400.0, 0.5)
        c = _block_diagonal(rng, 0.5, 0.2)
        g = np.zeros_like(c)
        for b in range(BLOCKS):
            g[b * SIZE:(b + 1) * SIZE, b * SIZE:(b + 1) * SIZE] = skew * rng.normal(size=(SIZE, SIZE))
        self.c = c + (g - g.T)
        self.tangent_k, self.tangent_c = self.k, self.c
        self.g = np.zeros((4, self.n))
        self.g[0, [0, 4]] = 1.0, -0.5
        self.g[1, [3, 8]] = 0.7, 1.0
        self.g[2, [1, 7]] = 0.4, 0.9
        self.g[3, [2, 5, 6]] = 1.0, 0.3, -0.8
        self.g *= constraint_scale  # the same constraints; scaled up, the dense LU must exchange rows
        self.mass_rate, self.forcing = mass_rate, forcing

    def mass(self, t):
        m = self.m0.copy()
        for b in range(BLOCKS):
            m[b * SIZE, b * SIZE] += self.mass_rate * np.sin(t)
        return m

    def residual_parts(self, q, v, t, inputs=None):
        f = self.forcing * np.sin(3.0 * t) * np.arange(1, self.n + 1)
        return self.mass(t), f - self.k @ q - self.c @ v

    def constraints(self, q, t):
        return self.g @ q

    def constraint_jacobian(self, q, t):
        return self.g


def _initial(system):
    """A state on the constraints, at rest displaced along their null space, with its consistent acceleration."""
    basis = null_space(system.g)
    q0 = basis @ np.linspace(0.5, -0.3, basis.shape[1])
    n, m = system.n, system.g.shape[0]
    kkt = np.block([[system.mass(0.0), system.g.T], [system.g, np.zeros((m, m))]])
    sol = np.linalg.solve(kkt, np.concatenate((system.residual_parts(q0, np.zeros(n), 0.0)[1], np.zeros(m))))
    return IntegratorState(0.0, q0, np.zeros(n), sol[:n], sol[:n].copy(), sol[n:]), basis


def _integrate(system, h, steps, rho_inf):
    integ = GeneralizedAlpha(system, h, rho_inf=rho_inf, tol=1e-12, max_iter=8)
    state, basis = _initial(system)
    states = [state]
    for _ in range(steps):
        state = integ.step(state)
        states.append(state)
    return integ, states, basis


@pytest.mark.parametrize("mass_rate,skew,scale", [(0.0, 0.0, 1.0), (0.4, 0.0, 1.0), (0.0, 0.3, 1.0), (0.4, 0.3, 1.0),
                                                  (0.4, 0.3, 100.0)])
@pytest.mark.parametrize("rho_inf", [1.0, 0.6])
def test_one_correction_solves_a_linear_step(mass_rate, skew, scale, rho_inf):
    system = LinearSystem(mass_rate=mass_rate, skew=skew, forcing=2.0, constraint_scale=scale)
    integ, states, _ = _integrate(system, 2e-3, 100, rho_inf)
    assert integ.iterations == 2 * 100
    assert integ.factorizations == 100
    assert max(np.abs(system.g @ s.q).max() for s in states) < 1e-12


def test_linear_motion_matches_the_exact_solution():
    """Constant M, no forcing, g = 0: q = N z with N^T M N z'' + N^T C N z' + N^T K N z = 0, solved by expm."""
    system = LinearSystem(skew=0.3)
    h, steps = 1e-3, 400
    _, states, basis = _integrate(system, h, steps, 1.0)
    mr, cr, kr = (basis.T @ a @ basis for a in (system.m0, system.c, system.k))
    r = basis.shape[1]
    a = np.block([[np.zeros((r, r)), np.eye(r)], [-np.linalg.solve(mr, kr), -np.linalg.solve(mr, cr)]])
    x0 = np.concatenate((basis.T @ states[0].q, np.zeros(r)))
    exact = np.array([basis @ (expm(a * k * h) @ x0)[:r] for k in range(steps + 1)])
    q = np.array([s.q for s in states])
    # the trapezoidal rule's phase error (omega h)^2 / 12 per radian, omega <= 28 rad/s over 0.4 s: <= 7e-4 of
    # the amplitude (observed 5.0e-4)
    err = np.abs(q - exact).max() / np.abs(exact).max()
    assert err < 1e-3, err
    q2 = np.array([s.q for s in _integrate(system, h / 2, 2 * steps, 1.0)[1][::2]])
    assert np.abs(q2 - exact).max() / np.abs(exact).max() == pytest.approx(err / 4, rel=0.1)  # second order


@pytest.mark.parametrize("skew,dense", [(0.0, False), (0.3, True)])
def test_the_dense_fallback_is_taken_only_for_a_non_symmetric_matrix(skew, dense):
    """The cost contract of the module's docstring: a symmetric positive definite H is factorised by its blocks
    (Cholesky, Schur complement), only a non-symmetric one by the dense LU. A broken structured factor that
    returns 'not positive definite' would still give the right motion through the fallback, only slower."""
    integ, _, _ = _integrate(LinearSystem(mass_rate=0.4, skew=skew, forcing=2.0), 2e-3, 5, 0.6)
    assert integ._fac.dense is dense


def test_a_state_that_becomes_nan_stops_the_step_naming_the_time():
    """Forces that turn NaN (a diverging model) stop the step at once with a clear error, not after max_iter."""
    from flexrobot.errors import SimulationError

    class Broken(LinearSystem):
        def residual_parts(self, q, v, t, inputs=None):
            mass, force = super().residual_parts(q, v, t, inputs)
            return mass, force * (np.nan if t > 5e-3 else 1.0)

    system = Broken()
    integ = GeneralizedAlpha(system, 2e-3, rho_inf=0.8, tol=1e-12, max_iter=8)
    state, _ = _initial(system)
    state = integ.step(integ.step(state))
    with pytest.raises(SimulationError, match=r"t = 0\.006 s: the state became NaN/inf"):
        integ.step(state)
