"""Tests of the 12-DOF Euler-Bernoulli beam element and its clamped-free assembly (flexrobot.fem.beam)."""

import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from flexrobot.config import default_config
from flexrobot.fem.beam import GAUSS_POINTS, BeamMesh, BeamSection, element_mass, element_stiffness


def circular_section(E=7.0e10, nu=0.33, rho=2740.0, d=0.03):
    """Solid circular section: A = pi d^2/4, I = pi d^4/64, J = pi d^4/32, G = E / (2 (1 + nu))."""
    area = math.pi * d**2 / 4.0
    inertia = math.pi * d**4 / 64.0
    polar = math.pi * d**4 / 32.0
    return BeamSection(E, E / (2.0 * (1.0 + nu)), rho, area, inertia, inertia, polar, polar)


def rectangular_like_section():
    """A section with I_y != I_z and J != J_p, so that swapped constants would show up."""
    return BeamSection(2.0e11, 8.0e10, 7800.0, 1.0e-3, 2.0e-7, 5.0e-7, 3.0e-7, 7.0e-7)


def rigid_body_modes(length_m):
    """The 6 rigid-body motions of a 2-node element (node 0 at x = 0, node 1 at x = L).

    Translations along x, y, z; small rotations alpha about x (theta_x = alpha, no centreline
    displacement), about y (u_z = -alpha x, theta_y = alpha, as theta_y = -dw/dx) and about z
    (u_y = alpha x, theta_z = alpha, as theta_z = dv/dx).
    """
    modes = np.zeros((12, 6))
    for node, x in ((0, 0.0), (1, length_m)):
        o = 6 * node
        modes[o + 0, 0] = 1.0
        modes[o + 1, 1] = 1.0
        modes[o + 2, 2] = 1.0
        modes[o + 3, 3] = 1.0
        modes[o + 2, 4], modes[o + 4, 4] = -x, 1.0
        modes[o + 1, 5], modes[o + 5, 5] = x, 1.0
    return modes


@pytest.mark.parametrize("section", [circular_section(), rectangular_like_section()])
def test_element_matrices_symmetric(section):
    for L in (0.1, 0.8, 2.5):
        k = element_stiffness(section, L)
        m = element_mass(section, L)
        np.testing.assert_array_equal(k, k.T)
        np.testing.assert_array_equal(m, m.T)


@pytest.mark.parametrize("section", [circular_section(), rectangular_like_section()])
def test_element_stiffness_has_exactly_the_six_rigid_body_modes(section):
    L = 0.2
    k = element_stiffness(section, L)
    eig = np.linalg.eigvalsh(k)
    scale = np.abs(eig).max()
    # six zero eigenvalues (to round-off), the seventh clearly positive
    assert np.all(np.abs(eig[:6]) < 1e-12 * scale)
    assert eig[6] > 1e-6 * scale
    rigid = rigid_body_modes(L)
    # each rigid-body motion is strain free ...
    for j in range(6):
        np.testing.assert_allclose(k @ rigid[:, j], 0.0, atol=1e-12 * scale * np.linalg.norm(rigid[:, j]))
    # ... and together they span the whole nullspace
    null = scipy.linalg.null_space(k, rcond=1e-12)
    assert null.shape[1] == 6
    assert np.linalg.matrix_rank(rigid) == 6
    np.testing.assert_allclose(null @ (null.T @ rigid), rigid, atol=1e-12)


@pytest.mark.parametrize("section", [circular_section(), rectangular_like_section()])
def test_element_mass_positive_definite_with_rigid_body_inertia(section):
    L = 0.3
    m = element_mass(section, L)
    scipy.linalg.cholesky(m)  # raises LinAlgError unless positive definite
    assert np.linalg.eigvalsh(m)[0] > 0.0
    rigid = rigid_body_modes(L)
    mass = section.density_kg_m3 * section.area_m2 * L
    # kinetic energy of unit translations is the element mass; of a unit twist rho J_p L
    for j in range(3):
        assert rigid[:, j] @ m @ rigid[:, j] == pytest.approx(mass, rel=1e-14)
    assert rigid[:, 3] @ m @ rigid[:, 3] == pytest.approx(section.density_kg_m3 * section.polar_moment_m4 * L, rel=1e-14)
    # small rotation about y or z (rotary inertia neglected): integral rho A x^2 dx = m L^2 / 3
    for j in (4, 5):
        assert rigid[:, j] @ m @ rigid[:, j] == pytest.approx(mass * L**2 / 3.0, rel=1e-13)


def assemble_clamped(element_matrix, n_elements):
    """Independent assembly: full (n + 1) nodes, then drop the clamped node 0."""
    n_full = 6 * (n_elements + 1)
    out = np.zeros((n_full, n_full))
    for e in range(n_elements):
        out[6 * e:6 * e + 12, 6 * e:6 * e + 12] += element_matrix
    return out[6:, 6:]


@pytest.mark.parametrize("section", [circular_section(), rectangular_like_section()])
@pytest.mark.parametrize("n_elements", [1, 2, 5])
def test_quadrature_mass_equals_closed_form_assembly(section, n_elements):
    L = 0.8
    mesh = BeamMesh(section, L, n_elements)
    expected = assemble_clamped(element_mass(section, L / n_elements), n_elements)
    got = mesh.mass_matrix()
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-13 * np.abs(expected).max())
    np.testing.assert_allclose(
        mesh.stiffness_matrix(), assemble_clamped(element_stiffness(section, L / n_elements), n_elements), rtol=0, atol=0
    )


def test_quadrature_weights_sum_to_link_mass_and_polar_inertia():
    link = default_config().driven_link
    mesh = BeamMesh(BeamSection.from_link(link), link.length_m, 3)
    x, wm, wt, nd, nt = mesh.quadrature()
    assert wm.sum() == pytest.approx(link.mass_kg, rel=1e-14)
    assert wt.sum() == pytest.approx(link.density_kg_m3 * link.polar_moment_m4 * link.length_m, rel=1e-14)
    assert x.min() > 0.0 and x.max() < link.length_m
    p = 3 * GAUSS_POINTS
    assert nd.shape == (p, 3, mesh.n_free_dofs) and nt.shape == (p, mesh.n_free_dofs)


# --- static tip loads: Hermite cubics are exact for a tip-loaded cantilever -------------------------

@pytest.mark.parametrize("n_elements", [1, 3, 8])
def test_tip_force_bending_both_planes(n_elements):
    section = rectangular_like_section()  # I_y != I_z: each plane must use its own I
    L, F = 1.3, 250.0
    mesh = BeamMesh(section, L, n_elements)
    K = mesh.stiffness_matrix()
    x = np.arange(1, n_elements + 1) * L / n_elements  # free node positions
    E = section.elastic_modulus_Pa
    for force_dof, disp, rot, EI, rot_sign in (
        (1, 1, 5, E * section.second_moment_z_m4, 1.0),   # F_y -> v, theta_z = +dv/dx
        (2, 2, 4, E * section.second_moment_y_m4, -1.0),  # F_z -> w, theta_y = -dw/dx
    ):
        f = np.zeros(mesh.n_free_dofs)
        f[mesh.n_free_dofs - 6 + force_dof] = F
        q = np.linalg.solve(K, f).reshape(-1, 6)
        tip = q[-1]
        assert tip[disp] == pytest.approx(F * L**3 / (3 * EI), rel=1e-12)
        assert tip[rot] == pytest.approx(rot_sign * F * L**2 / (2 * EI), rel=1e-12)
        # nodal deflection and slope along the beam: v = F x^2 (3L - x) / (6 EI), v' = F x (2L - x) / (2 EI)
        np.testing.assert_allclose(q[:, disp], F * x**2 * (3 * L - x) / (6 * EI), rtol=1e-12)
        np.testing.assert_allclose(q[:, rot], rot_sign * F * x * (2 * L - x) / (2 * EI), rtol=1e-12)
        others = [j for j in range(6) if j not in (disp, rot)]
        np.testing.assert_allclose(q[:, others], 0.0, atol=1e-12 * abs(tip[disp]))


@pytest.mark.parametrize("n_elements", [1, 4])
def test_tip_axial_force_and_torque(n_elements):
    section = rectangular_like_section()  # J != J_p: stiffness must use the torsion constant
    L, F, T = 0.9, 1.0e4, 30.0
    mesh = BeamMesh(section, L, n_elements)
    K = mesh.stiffness_matrix()
    f = np.zeros(mesh.n_free_dofs)
    f[-6 + 0] = F
    f[-6 + 3] = T
    tip = np.linalg.solve(K, f)[-6:]
    assert tip[0] == pytest.approx(F * L / (section.elastic_modulus_Pa * section.area_m2), rel=1e-12)
    assert tip[3] == pytest.approx(T * L / (section.shear_modulus_Pa * section.torsion_constant_m4), rel=1e-12)
    np.testing.assert_allclose(tip[[1, 2, 4, 5]], 0.0, atol=1e-12 * abs(tip[0]))


# --- property test: assembled clamped matrices are symmetric positive definite ---------------------

@settings(max_examples=25, deadline=None)
@given(
    E=st.floats(1.0e9, 4.0e11),
    nu=st.floats(0.0, 0.49),
    rho=st.floats(500.0, 2.0e4),
    d=st.floats(1.0e-3, 0.2),
    L=st.floats(0.05, 5.0),
    n_elements=st.integers(1, 6),
)
def test_assembled_matrices_symmetric_positive_definite(E, nu, rho, d, L, n_elements):
    mesh = BeamMesh(circular_section(E=E, nu=nu, rho=rho, d=d), L, n_elements)
    for matrix in (mesh.stiffness_matrix(), mesh.mass_matrix()):
        assert matrix.shape == (6 * n_elements, 6 * n_elements)
        np.testing.assert_allclose(matrix, matrix.T, rtol=0, atol=1e-14 * np.abs(matrix).max())
        scipy.linalg.cholesky(matrix)  # raises LinAlgError unless positive definite
