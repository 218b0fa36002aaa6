"""Generalized-alpha: order of accuracy, energy behaviour and constraint satisfaction on analytic cases."""

import numpy as np
import pytest

from flexrobot.integrators import GeneralizedAlpha, GeneralizedAlphaParameters, IntegratorState


class Oscillator:
    """m x'' + k x = 0, unconstrained."""

    n = 1
    tangent_k = np.array([[4.0]])
    tangent_c = np.zeros((1, 1))

    def residual_parts(self, q, v, t, inputs=None):
        return np.eye(1), -4.0 * q

    def constraints(self, q, t):
        return np.zeros(0)

    def constraint_jacobian(self, q, t):
        return np.zeros((0, 1))


class Pendulum:
    """A point mass on a massless rod of length 1 in Cartesian coordinates: an index-3 DAE."""

    n = 2
    tangent_k = np.zeros((2, 2))
    tangent_c = np.zeros((2, 2))

    def residual_parts(self, q, v, t, inputs=None):
        return np.eye(2), np.array([0.0, -9.81])

    def constraints(self, q, t):
        return np.array([0.5 * (q @ q - 1.0)])

    def constraint_jacobian(self, q, t):
        return q[None, :]


def _run(system, q0, v0, acc0, lam0, h, t_end, rho):
    integ = GeneralizedAlpha(system, h, rho_inf=rho, tol=1e-13)
    s = IntegratorState(0.0, np.array(q0, float), np.array(v0, float), np.array(acc0, float), np.array(acc0, float),
                        np.array(lam0, float))
    states = [s]
    for _ in range(int(round(t_end / h))):
        s = integ.step(s)
        states.append(s)
    return states


def test_parameters_match_chung_hulbert():
    p = GeneralizedAlphaParameters(1.0)
    assert (p.alpha_m, p.alpha_f, p.gamma, p.beta) == pytest.approx((0.5, 0.5, 0.5, 0.25))


@pytest.mark.parametrize("rho", [1.0, 0.8, 0.5])
def test_second_order_convergence_on_an_oscillator(rho):
    errors = []
    hs = [0.02, 0.01, 0.005]
    for h in hs:
        s = _run(Oscillator(), [1.0], [0.0], [-4.0], [], h, 2.0, rho)[-1]
        errors.append(abs(s.q[0] - np.cos(2.0 * s.t)))
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(rates > 1.9), rates


def test_prescribed_motion_recovers_the_acceleration():
    """x = t^3 imposed by a constraint: q exact, q_dot and q_ddot to O(h^2) once the start-up decays."""

    class Cubic(Oscillator):
        def residual_parts(self, q, v, t, inputs=None):
            return np.eye(1), np.array([-9.81])

        def constraints(self, q, t):
            return q - t**3

        def constraint_jacobian(self, q, t):
            return np.eye(1)

    s = _run(Cubic(), [0.0], [0.0], [0.0], [-9.81], 1e-3, 0.2, 0.8)[-1]
    assert s.q[0] == pytest.approx(s.t**3, abs=1e-15)
    assert s.v[0] == pytest.approx(3 * s.t**2, abs=1e-6)
    assert s.acc[0] == pytest.approx(6 * s.t, abs=1e-3)
    assert -s.lam[0] == pytest.approx(6 * s.t + 9.81, abs=1e-3)  # constraint force -lambda = m (x_ddot + g)


def test_pendulum_keeps_its_length_and_energy():
    q0, v0 = [1.0, 0.0], [0.0, 0.0]
    states = _run(Pendulum(), q0, v0, [0.0, -9.81], [0.0], 1e-3, 2.0, 1.0)
    length_err = max(abs(np.linalg.norm(s.q) - 1.0) for s in states)
    energy = np.array([0.5 * s.v @ s.v + 9.81 * s.q[1] for s in states])
    assert length_err < 1e-12
    assert np.abs(energy - energy[0]).max() < 1e-3 * 9.81


def test_indefinite_iteration_matrix_falls_back_to_lu():
    """x'' = 4 x with h = 1.2 s: M + K_t / beta' < 0, so the structured Cholesky path cannot be used; the
    LU fallback must give the trapezoidal rule's own answer q1 = (q0 + h v0 + h^2 a0 / 4) / (1 - h^2)."""

    class Unstable(Oscillator):
        tangent_k = np.array([[-4.0]])

        def residual_parts(self, q, v, t, inputs=None):
            return np.eye(1), 4.0 * q

    h = 1.2
    s = _run(Unstable(), [1.0], [0.0], [4.0], [], h, h, 1.0)[-1]
    assert s.q[0] == pytest.approx((1.0 + h * h * 4.0 / 4.0) / (1.0 - h * h), rel=1e-12)
