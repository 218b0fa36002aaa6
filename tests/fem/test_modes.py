"""Tests of the cantilever modes and the Craig-Bampton basis (flexrobot.fem.modes)."""

import math

import numpy as np
import pytest
from scipy.optimize import brentq

from flexrobot.config import default_config
from flexrobot.errors import ConfigError
from flexrobot.fem.beam import BeamMesh, BeamSection
from flexrobot.fem.modes import (
    cantilever_modes,
    craig_bampton_basis,
    grouped_frequencies,
    link_mesh,
    link_modes,
    reduced_basis,
)

#: Clamped-free Euler-Bernoulli roots of cos(bL) cosh(bL) = -1, as tabulated (7 digits).
BETA_L = np.array([1.875104, 4.694091, 7.854757])


def driven_link():
    link = default_config().driven_link
    return BeamSection.from_link(link), link.length_m


def bending_hz(section, L, beta_L):
    """f = (beta L)^2 / (2 pi L^2) sqrt(E I / (rho A))."""
    EI = section.elastic_modulus_Pa * section.second_moment_z_m4
    return np.asarray(beta_L) ** 2 / (2 * np.pi * L**2) * np.sqrt(EI / section.mass_per_length_kg_m)


def rod_hz(wave_speed_m_s, L, n):
    """Fixed-free rod: f_n = (2n - 1) / (4 L) c."""
    return (2 * np.asarray(n) - 1) / (4 * L) * wave_speed_m_s


def rod_fe_hz(wave_speed_m_s, L, n_elements, n):
    """Exact discrete frequency of a fixed-free rod of linear elements with consistent mass.

    The nodal mode sin(kappa x), kappa = (2n - 1) pi / (2 L), solves the FE equations exactly, with
    omega_h^2 = 6 c^2 / h^2 (1 - cos kappa h) / (2 + cos kappa h)  (dispersion of the consistent-mass
    linear element; Hughes, "The Finite Element Method", 1987, sec. 9.2).
    """
    h = L / n_elements
    kh = (2 * np.asarray(n) - 1) * np.pi / (2 * L) * h
    return wave_speed_m_s / h * np.sqrt(6 * (1 - np.cos(kh)) / (2 + np.cos(kh))) / (2 * np.pi)


def test_mode_counts_by_kind():
    section, L = driven_link()
    for n in (1, 3, 8):
        modes = cantilever_modes(BeamMesh(section, L, n))
        assert len(modes["bending_hz"]) == 4 * n
        assert len(modes["axial_hz"]) == n
        assert len(modes["torsion_hz"]) == n
        for key in modes:
            assert modes[key] == sorted(modes[key])


def test_first_three_bending_frequencies_at_8_elements():
    section, L = driven_link()
    modes = cantilever_modes(BeamMesh(section, L, 8))
    f = np.array(modes["bending_hz"])
    exact = bending_hz(section, L, BETA_L)
    # circular section: the two planes pair up, (y, z) for each mode
    np.testing.assert_allclose(f[0:6:2], exact, rtol=1e-3)
    np.testing.assert_allclose(f[1:6:2], exact, rtol=1e-3)
    # (equal up to the eigensolver's round-off, eps * lambda_max / lambda_min ~ 1e-10 here)
    np.testing.assert_allclose(f[0:6:2], f[1:6:2], rtol=1e-9)
    # the consistent mass Rayleigh-Ritz estimate is an upper bound
    assert np.all(f[0:6:2] > exact * (1 - 1e-6))


def test_bending_planes_use_their_own_second_moment():
    section = BeamSection(2.0e11, 8.0e10, 7800.0, 1.0e-3, 2.0e-7, 5.0e-7, 3.0e-7, 7.0e-7)
    L = 1.0
    f = np.array(cantilever_modes(BeamMesh(section, L, 8))["bending_hz"])
    rhoA = section.mass_per_length_kg_m
    f_y = BETA_L[0] ** 2 / (2 * np.pi * L**2) * np.sqrt(section.elastic_modulus_Pa * section.second_moment_y_m4 / rhoA)
    f_z = BETA_L[0] ** 2 / (2 * np.pi * L**2) * np.sqrt(section.elastic_modulus_Pa * section.second_moment_z_m4 / rhoA)
    np.testing.assert_allclose(f[:2], [f_y, f_z], rtol=1e-4)


def test_axial_and_torsion_frequencies_at_8_elements():
    section, L = driven_link()
    n = 8
    modes = cantilever_modes(BeamMesh(section, L, n))
    c_axial = math.sqrt(section.elastic_modulus_Pa / section.density_kg_m3)
    c_torsion = math.sqrt(section.shear_modulus_Pa / section.density_kg_m3)
    for got, c in ((modes["axial_hz"], c_axial), (modes["torsion_hz"], c_torsion)):
        got = np.array(got)
        # the FE frequencies are exactly the discrete dispersion relation ...
        np.testing.assert_allclose(got, rod_fe_hz(c, L, n, np.arange(1, n + 1)), rtol=1e-10)
        # ... so the first is above the exact one by (kappa h)^2 / 24 = (pi / 16)^2 / 24 = 0.161 %
        err = got[0] / rod_hz(c, L, 1) - 1
        assert 0.0 < err < 1.65e-3
        assert err == pytest.approx((np.pi / (2 * n)) ** 2 / 24, rel=0.01)


def test_torsion_and_axial_converge_at_second_order():
    section, L = driven_link()
    c = math.sqrt(section.shear_modulus_Pa / section.density_kg_m3)
    ns = np.array([2, 4, 8])
    errs = [cantilever_modes(BeamMesh(section, L, n))["torsion_hz"][0] / rod_hz(c, L, 1) - 1 for n in ns]
    rate = np.polyfit(np.log(L / ns), np.log(errs), 1)[0]
    assert 1.95 < rate < 2.05


def test_first_bending_frequency_converges_at_fourth_order():
    section, L = driven_link()
    beta1 = brentq(lambda b: np.cos(b) * np.cosh(b) + 1.0, 1.5, 2.5)  # 1.8751040687...
    exact = bending_hz(section, L, beta1)
    ns = np.array([1, 2, 4, 8])
    errs = np.array([cantilever_modes(BeamMesh(section, L, n))["bending_hz"][0] / exact - 1 for n in ns])
    assert np.all(errs > 0) and np.all(np.diff(errs) < 0)
    rate = np.polyfit(np.log(L / ns), np.log(errs), 1)[0]
    assert rate > 3.5  # Hermite cubic, consistent mass: error ~ h^4 (measured 3.72 over 1..8 elements)


@pytest.mark.parametrize(
    "variant, bending, axial, torsion",
    [("paper-robot", 33.0, 1600.0, 1000.0), ("table2-as-printed", 56.0, 2700.0, 1700.0)],
)
def test_spec_driven_link_frequencies(variant, bending, axial, torsion):
    # unit-slip check against SPEC section 3's rounded values (1.0 kHz carries 2 digits: 5 %)
    modes = link_modes(default_config(variant))
    assert modes["bending_hz"][0] == pytest.approx(bending, rel=0.05)
    assert modes["axial_hz"][0] == pytest.approx(axial, rel=0.05)
    assert modes["torsion_hz"][0] == pytest.approx(torsion, rel=0.05)


def test_link_modes_uses_config_elements_unless_given():
    cfg = default_config()
    assert link_modes(cfg) == cantilever_modes(link_mesh(cfg, cfg.fem.elements))
    assert len(link_modes(cfg, 2)["axial_hz"]) == 2
    assert len(link_modes(cfg.with_fem(elements=3))["axial_hz"]) == 3


# --- Craig-Bampton --------------------------------------------------------------------------------

def link_mesh_8():
    section, L = driven_link()
    return BeamMesh(section, L, 8)


def test_craig_bampton_interface_identity_and_normalisation():
    mesh = link_mesh_8()
    K, M = mesh.stiffness_matrix(), mesh.mass_matrix()
    k = 5
    T = reduced_basis(mesh, k)
    assert T.shape == (mesh.n_free_dofs, 6 + k)
    np.testing.assert_array_equal(T[mesh.tip_dofs, :6], np.eye(6))
    np.testing.assert_array_equal(T[mesh.tip_dofs, 6:], 0.0)
    interior = np.arange(mesh.n_free_dofs - 6)
    # constraint modes are static: no force on the interior DOFs
    residual = (K @ T[:, :6])[interior]
    np.testing.assert_allclose(residual, 0.0, atol=1e-9 * np.abs(K).max())
    # normal modes are mass-normalised and K-orthogonal, ascending
    phi = T[:, 6:]
    np.testing.assert_allclose(phi.T @ M @ phi, np.eye(k), atol=1e-12)
    kphi = phi.T @ K @ phi
    np.testing.assert_allclose(kphi, np.diag(np.diag(kphi)), atol=1e-9 * np.abs(kphi).max())
    # the bending pairs are double (two planes): within a pair the order is the eigensolver's rounding
    assert np.all(np.diff(np.diag(kphi)) >= -1e-12 * np.abs(kphi).max())
    np.testing.assert_array_equal(T, craig_bampton_basis(K, M, mesh.tip_dofs, k))


def test_craig_bampton_with_all_interior_modes_is_exact():
    mesh = link_mesh_8()
    K, M = mesh.stiffness_matrix(), mesh.mass_matrix()
    full = cantilever_modes(mesh)
    reduced = grouped_frequencies(K, M, reduced_basis(mesh, mesh.n_free_dofs - 6))
    for key in full:
        assert len(reduced[key]) == len(full[key])
        np.testing.assert_allclose(reduced[key], full[key], rtol=1e-9)


@pytest.mark.parametrize("n_modes", [0, 1, 4, 42])
def test_craig_bampton_static_tip_load_is_exact(n_modes):
    mesh = link_mesh_8()
    K = mesh.stiffness_matrix()
    T = reduced_basis(mesh, n_modes)
    f = np.zeros(mesh.n_free_dofs)
    f[mesh.tip_dofs] = [120.0, -35.0, 80.0, 4.0, -6.0, 9.0]  # N and N m at the tip
    q_full = np.linalg.solve(K, f)
    q_red = T @ np.linalg.solve(T.T @ K @ T, T.T @ f)
    np.testing.assert_allclose(q_red, q_full, rtol=0, atol=1e-10 * np.abs(q_full).max())
    # with only a tip force F_y the deflection is the textbook F L^3 / (3 E I)
    f = np.zeros(mesh.n_free_dofs)
    f[mesh.n_free_dofs - 5] = 10.0
    q_red = T @ np.linalg.solve(T.T @ K @ T, T.T @ f)
    EI = mesh.section.elastic_modulus_Pa * mesh.section.second_moment_z_m4
    assert q_red[mesh.n_free_dofs - 5] == pytest.approx(10.0 * mesh.length_m**3 / (3 * EI), rel=1e-12)


def test_craig_bampton_four_modes_free_tip_bending():
    mesh = link_mesh_8()
    K, M = mesh.stiffness_matrix(), mesh.mass_matrix()
    full = np.array(cantilever_modes(mesh)["bending_hz"][:6])
    reduced = np.array(grouped_frequencies(K, M, reduced_basis(mesh, 4))["bending_hz"][:6])
    # first 3 bending modes of both planes (measured: 0.006 %, 0.11 %, 0.36 %); Rayleigh-Ritz upper bound
    np.testing.assert_allclose(reduced, full, rtol=5e-3)
    assert np.all(reduced >= full * (1 - 1e-12))


def test_craig_bampton_n_modes_zero_on_one_element_is_guyan():
    section, L = driven_link()
    mesh = BeamMesh(section, L, 1)
    T = reduced_basis(mesh, 0)
    np.testing.assert_array_equal(T, np.eye(6))
    with pytest.raises(ConfigError, match="interior"):
        reduced_basis(mesh, 1)


@pytest.mark.parametrize("n_modes", [-1, 43, 1.5])
def test_craig_bampton_rejects_bad_mode_counts(n_modes):
    with pytest.raises(ConfigError, match="n_modes"):
        reduced_basis(link_mesh_8(), n_modes)
