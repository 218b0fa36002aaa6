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
constant elastic stiffness and damping (``RobotModel.tangent_stiffness_damping``); it is refactored once
per step and reused across the iterations (modified Newton).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .errors import SimulationError


@dataclass(frozen=True)
class GeneralizedAlphaParameters:
    """alpha_m, alpha_f, gamma, beta from the spectral radius at infinity rho_inf (Chung & Hulbert 1993)."""

    rho_inf: float = 0.8

    @property
    def alpha_m(self) -> float:
        return (2.0 * self.rho_inf - 1.0) / (self.rho_inf + 1.0)

    @property
    def alpha_f(self) -> float:
        return self.rho_inf / (self.rho_inf + 1.0)

    @property
    def gamma(self) -> float:
        return 0.5 + self.alpha_f - self.alpha_m

    @property
    def beta(self) -> float:
        return 0.25 * (self.gamma + 0.5) ** 2


@dataclass
class IntegratorState:
    """q, q_dot, q_ddot, the pseudo-acceleration a and the multipliers at time t."""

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
        ``constraint_jacobian(q, t)``, and constant ``tangent_k``, ``tangent_c`` (n x n).
    step_s : float
        Time step h (s).
    rho_inf : float
        Spectral radius at infinite frequency, in [0, 1].
    tol : float
        Newton tolerance on the scaled correction and the constraint residual.
    max_iter : int
        Newton iterations before the step is declared diverged.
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
        self.iterations = 0

    def step(self, state: IntegratorState, inputs=None) -> IntegratorState:
        """Advance one step from ``state``; ``inputs`` is passed to the system's force function.

        Raises SimulationError (naming the time) if the state becomes non-finite or Newton fails.
        """
        with np.errstate(over="ignore", invalid="ignore"):  # divergence is detected and reported below
            return self._step(state, inputs)

    def _step(self, state, inputs):
        sys_, h, p = self.system, self.h, self.p
        t1 = state.t + h
        a1 = (p.alpha_f * state.acc - p.alpha_m * state.a) / (1.0 - p.alpha_m)
        v1 = state.v + h * (1.0 - p.gamma) * state.a + h * p.gamma * a1
        q1 = state.q + h * state.v + h * h * (0.5 - p.beta) * state.a + h * h * p.beta * a1
        acc1 = np.zeros_like(state.acc)
        lam = state.lam.copy()
        n = len(q1)
        lu = None
        for it in range(self.max_iter):
            mass, force = sys_.residual_parts(q1, v1, t1, inputs)
            phi = sys_.constraints(q1, t1)
            phi_q = sys_.constraint_jacobian(q1, t1)
            res = mass @ acc1 + phi_q.T @ lam - force
            if lu is None:
                m = len(phi)
                s = np.zeros((n + m, n + m))
                s[:n, :n] = mass + (self.gamma_p / self.beta_p) * sys_.tangent_c + sys_.tangent_k / self.beta_p
                s[:n, n:] = phi_q.T
                s[n:, :n] = phi_q
                lu = sla.lu_factor(s, check_finite=False)
            rhs = np.concatenate((-res / self.beta_p, -phi))
            sol = sla.lu_solve(lu, rhs, check_finite=False)
            dq = sol[:n]
            q1 += dq
            v1 += self.gamma_p * dq
            acc1 += self.beta_p * dq
            lam += self.beta_p * sol[n:]
            self.iterations += 1
            if not np.all(np.isfinite(dq)):
                raise SimulationError(f"t = {t1:.6g} s: the state became NaN/inf in the Newton iteration")
            phi_err = np.max(np.abs(phi), initial=0.0)
            if np.max(np.abs(dq)) < self.tol and phi_err < 10 * self.tol:
                break
        else:
            raise SimulationError(
                f"t = {t1:.6g} s: Newton did not converge in {self.max_iter} iterations "
                f"(last correction {np.max(np.abs(dq)):.3g}, constraint error {phi_err:.3g})"
            )
        a1 = a1 + (1.0 - p.alpha_f) / (1.0 - p.alpha_m) * acc1
        return IntegratorState(t=t1, q=q1, v=v1, acc=acc1, a=a1, lam=lam)
