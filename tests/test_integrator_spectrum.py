"""Generalized-alpha's parameters at rho_inf < 1, where a wrong gamma or beta formula shows (at rho_inf = 1 the
usual slips, e.g. gamma = 1/2 + alpha_m - alpha_f or beta = (gamma + 1/2) / 4, give the right numbers).

Checked two ways: the closed forms of Chung & Hulbert (1993, Eqs. 17, 24, 25) evaluated by hand, and the
property they are chosen for: the one-step amplification matrix of the undamped oscillator has the spectral
radius rho_inf as omega h -> infinity, and stays stable (<= 1) at every omega h.
"""

import numpy as np
import pytest

from flexrobot.integrators import GeneralizedAlpha, GeneralizedAlphaParameters, IntegratorState


class Oscillator:
    """x'' + omega^2 x = 0, unit mass."""

    n = 1
    tangent_c = np.zeros((1, 1))

    def __init__(self, omega2):
        self.omega2 = omega2
        self.tangent_k = np.array([[omega2]])

    def residual_parts(self, q, v, t, inputs=None):
        return np.eye(1), -self.omega2 * q

    def constraints(self, q, t):
        return np.zeros(0)

    def constraint_jacobian(self, q, t):
        return np.zeros((0, 1))


def spectral_radius(rho_inf, omega_h, h=1e-3):
    """Spectral radius of the map (x, h x', h^2 a) -> one step later, the acceleration consistent (-omega^2 x)."""
    system = Oscillator((omega_h / h) ** 2)
    integ = GeneralizedAlpha(system, h, rho_inf=rho_inf, tol=1e-14)
    columns = []
    for x, hv, h2a in np.eye(3):
        s = IntegratorState(0.0, np.array([x]), np.array([hv / h]), np.array([-system.omega2 * x]),
                            np.array([h2a / h**2]), np.zeros(0))
        s1 = integ.step(s)
        columns.append([s1.q[0], h * s1.v[0], h**2 * s1.a[0]])
    return np.abs(np.linalg.eigvals(np.array(columns).T)).max()


@pytest.mark.parametrize("rho_inf,expected", [
    (0.5, (0.0, 1.0 / 3.0, 5.0 / 6.0, 4.0 / 9.0)),
    (0.0, (-1.0, 0.0, 1.5, 1.0)),
    (0.8, (0.6 / 1.8, 0.8 / 1.8, 0.5 + 0.2 / 1.8, 0.25 * (1.0 + 0.2 / 1.8) ** 2)),
])
def test_parameters_below_rho_one_are_chung_hulberts(rho_inf, expected):
    """alpha_m = (2 rho - 1)/(rho + 1), alpha_f = rho/(rho + 1), gamma = 1/2 - alpha_m + alpha_f,
    beta = (1 - alpha_m + alpha_f)^2 / 4, evaluated by hand."""
    p = GeneralizedAlphaParameters(rho_inf)
    assert (p.alpha_m, p.alpha_f, p.gamma, p.beta) == pytest.approx(expected, abs=1e-14)


@pytest.mark.parametrize("rho_inf", [0.0, 0.5, 0.8, 1.0])
def test_high_frequency_spectral_radius_is_rho_inf(rho_inf):
    assert spectral_radius(rho_inf, 1e5) == pytest.approx(rho_inf, abs=2e-3)


@pytest.mark.parametrize("rho_inf", [0.5, 0.8])
def test_stable_and_little_damped_at_low_frequency(rho_inf):
    radii = np.array([spectral_radius(rho_inf, wh) for wh in (0.01, 0.1, 1.0, 3.0, 10.0, 100.0)])
    assert np.all(radii <= 1.0 + 1e-9), radii
    assert radii[0] > 1.0 - 1e-6  # the resolved band is (nearly) undamped: dissipation O((omega h)^3)


def test_the_parameters_are_an_immutable_description():
    import dataclasses

    with pytest.raises(dataclasses.FrozenInstanceError):
        GeneralizedAlphaParameters(0.5).rho_inf = 0.8
