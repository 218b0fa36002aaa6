"""Geometric (stress) stiffening of the beam: the axial strain with its quadratic bending part.

The axial strain of the centreline is the consistent (von Karman) nonlinear one,

    eps = u' + 1/2 (v'^2 + w'^2),

and each element stores the strain energy of its mean axial strain (a standard choice for the shallow
beam: Crisfield, "Non-linear Finite Element Analysis of Solids and Structures", vol. 1, 1991, sec. 3.8;
Sharf, "Geometric stiffening in multibody dynamics formulations", J. Guidance 18(4), 1995),

    eps_e = (u_2 - u_1) / L_e + s_e / (2 L_e),     s_e = integral over the element of (v'^2 + w'^2) dx,
    U_e   = 1/2 EA L_e eps_e^2,                     N_e = EA eps_e (the element's axial force, N).

For a linear axial field u' is constant in the element, so eps_e is the element mean of eps; using the mean
rather than eps point by point keeps the quartic term from locking the bending (membrane locking). The
linear part 1/2 EA/L_e (u_2 - u_1)^2 is the axial term of the linear stiffness K; this module gives the
rest, U_e - 1/2 EA/L_e (u_2 - u_1)^2, its gradient (the internal force added to K q)

    g = sum_e [ EA s_e / 2 a_e + N_e h_e ],     h_e = 1/2 ds_e/dq = sum_p c_p d_p,   c_p = d_p . q,

and its Hessian (the Newton tangent added to K)

    K_g = sum_e [ N_e D_e^T D_e + EA (a_e h_e^T + h_e a_e^T) + EA / L_e h_e h_e^T ],

where a_e is the row (u_2 - u_1)/L_e, and the rows d_p = sqrt(dx_p) dv/dx (or dw/dx) at the element's
Gauss points p, so that s_e = sum_p c_p^2 (exact: v'^2 is a quartic, the 4-point rule integrates degree 7).
At a straight state with axial force N the tangent is K + N K_G0 with K_G0 the element's classical geometric
stiffness (Przemieniecki, "Theory of Matrix Structural Analysis", 1968, sec. 15.2), tested in
``tests/fem/test_geometric.py``. The energy is a function of q alone: the term is conservative.

In a reduced basis q_f = Psi eta the rows are projected, a_e Psi and d_p Psi, and the same formulas hold in
eta: the energy is evaluated exactly on the subspace (a Ritz approximation of the nonlinear strain energy).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
from numba import njit

from .beam import DOFS_PER_NODE, GAUSS_POINTS, BeamMesh


def element_geometric_stiffness(length_m: float) -> np.ndarray:
    """Classical 12x12 geometric stiffness of one element for a unit axial force (1/m, m; Przemieniecki).

    Bending in x-y (DOFs 1, 5, 7, 11) and x-z (2, 4, 8, 10) each get
    1/(30 L) [[36, 3L, -36, 3L], [3L, 4L^2, -3L, -L^2], [-36, -3L, 36, -3L], [3L, -L^2, -3L, 4L^2]]
    (with the sign of the slopes of the x-z plane, theta_y = -dw/dx).

    Parameters
    ----------
    length_m : float
        Element length L (m).

    Examples
    --------
    >>> kg = element_geometric_stiffness(0.5)
    >>> float(kg[1, 1]) == 36 / (30 * 0.5), bool(np.allclose(kg, kg.T)), float(kg[0, 0])   # none axial
    (True, True, 0.0)
    """
    L = length_m
    k = np.zeros((12, 12))
    for idx, s in (([1, 5, 7, 11], 1.0), ([2, 4, 8, 10], -1.0)):
        k[np.ix_(idx, idx)] = 1.0 / (30.0 * L) * np.array([
            [36.0, s * 3 * L, -36.0, s * 3 * L],
            [s * 3 * L, 4 * L * L, -s * 3 * L, -L * L],
            [-36.0, -s * 3 * L, 36.0, -s * 3 * L],
            [s * 3 * L, -L * L, -s * 3 * L, 4 * L * L],
        ])
    return k


def _slopes(xi: float, length_m: float) -> np.ndarray:
    """Rows dv/dx and dw/dx (2, 12) of one element at xi = x / L."""
    L = length_m
    d1 = (-6 * xi + 6 * xi**2) / L
    d2 = 1 - 4 * xi + 3 * xi**2
    d3 = (6 * xi - 6 * xi**2) / L
    d4 = -2 * xi + 3 * xi**2
    out = np.zeros((2, 12))
    out[0, [1, 5, 7, 11]] = d1, d2, d3, d4
    out[1, [2, 4, 8, 10]] = d1, -d2, d3, -d4
    return out


@dataclass(frozen=True, eq=False)
class GeometricStiffening:
    """The strain rows of the nonlinear axial strain of a mesh, in the coordinates of a basis.

    Attributes
    ----------
    rows : ndarray (n_el (1 + 2 G), n)
        Per element e (element-major): the mean-strain row a_e, then 2 G slope rows sqrt(dx) v', sqrt(dx) w'
        (G = ``GAUSS_POINTS``), all times the basis Psi.
    n_elements : int
        Number of elements (of strains: 1 for one mean strain per link).
    slope_rows_per_element : int
        2 G.
    axial_rigidity_N : float
        EA (N).
    element_length_m : float
        Length L_e over which each strain is averaged (m).

    Examples
    --------
    >>> from flexrobot.spinup import krb_mesh
    >>> geo = GeometricStiffening.from_mesh(krb_mesh(2))
    >>> geo.rows.shape, geo.n_elements, geo.slope_rows_per_element   # 2 x (1 + 2 x 4) rows, 12 DOFs
    ((18, 12), 2, 8)
    """

    rows: np.ndarray
    n_elements: int
    slope_rows_per_element: int
    axial_rigidity_N: float
    element_length_m: float

    @classmethod
    def from_mesh(cls, mesh: BeamMesh, basis: np.ndarray | None = None, per_link: bool = False) -> "GeometricStiffening":
        """Strain rows of ``mesh`` in the coordinates of ``basis`` (None: the nodal DOFs).

        ``per_link``: one mean axial strain for the whole link (u_tip / L + s / (2 L), s over the link)
        instead of one per element: what the per-element model gives when the axial force is uniform along
        the link, and the choice for a reduced basis, whose interior axial field cannot follow the
        foreshortening -1/2 int v'^2 (per-element strains would then store spurious membrane energy).

        Parameters
        ----------
        mesh : BeamMesh
            The clamped-free beam.
        basis : ndarray (n_free, n), optional
            Reduction basis Psi with q_f = Psi eta (e.g. :func:`flexrobot.fem.modes.reduced_basis`).
        per_link : bool
            One mean axial strain for the whole link instead of one per element.

        Examples
        --------
        >>> from flexrobot.spinup import krb_mesh
        >>> from flexrobot.fem.modes import reduced_basis
        >>> mesh = krb_mesh(2)
        >>> geo = GeometricStiffening.from_mesh(mesh, reduced_basis(mesh, 1), per_link=True)
        >>> geo.rows.shape, geo.n_elements, geo.element_length_m   # 1 + 2 x 8 rows in 7 coordinates
        ((17, 7), 1, 8.0)
        """
        if per_link:
            elementwise = cls.from_mesh(mesh, basis)
            per = 1 + elementwise.slope_rows_per_element
            rows = elementwise.rows.reshape(mesh.n_elements, per, -1)
            axial = rows[:, 0].sum(axis=0) * mesh.element_length_m / mesh.length_m  # sum (u2 - u1) / L
            slopes = rows[:, 1:].reshape(-1, rows.shape[2])
            return cls(np.ascontiguousarray(np.vstack((axial, slopes))), 1, slopes.shape[0],
                       elementwise.axial_rigidity_N, mesh.length_m)
        n_free = mesh.n_free_dofs
        basis = np.eye(n_free) if basis is None else basis
        le = mesh.element_length_m
        gx, gw = np.polynomial.legendre.leggauss(GAUSS_POINTS)
        xi_pts, w_pts = 0.5 * (gx + 1.0), 0.5 * gw * le
        per = 1 + 2 * GAUSS_POINTS
        rows = np.zeros((mesh.n_elements * per, n_free))
        for e in range(mesh.n_elements):
            dofs = np.arange(DOFS_PER_NODE * e, DOFS_PER_NODE * (e + 2)) - DOFS_PER_NODE
            keep = dofs >= 0
            block = np.zeros((per, 12))
            block[0, 0], block[0, 6] = -1.0 / le, 1.0 / le
            for g, (xi, w) in enumerate(zip(xi_pts, w_pts)):
                block[1 + 2 * g:3 + 2 * g] = np.sqrt(w) * _slopes(xi, le)
            rows[e * per:(e + 1) * per, dofs[keep]] = block[:, keep]
        sec = mesh.section
        return cls(np.ascontiguousarray(rows @ basis), mesh.n_elements, 2 * GAUSS_POINTS,
                   sec.elastic_modulus_Pa * sec.area_m2, le)

    @functools.cached_property
    def row_nonzeros(self) -> np.ndarray:
        """Each strain row's non-zero columns (rows x (1 + w), int): [count, columns...], the rest 0 (an
        element's rows touch its own DOFs only: its slopes 4 of them, its mean strain 2).

        Examples
        --------
        >>> from flexrobot.spinup import krb_mesh
        >>> nz = GeometricStiffening.from_mesh(krb_mesh(2)).row_nonzeros
        >>> nz[0, :1 + nz[0, 0]].tolist()   # element 1's mean strain: u_x of its free node
        [1, 0]
        >>> nz[10, :1 + nz[10, 0]].tolist()   # element 2's first v' row: u_y, theta_z of both its nodes
        [4, 1, 5, 7, 11]
        """
        mask = self.rows != 0.0
        counts = mask.sum(axis=1)
        out = np.zeros((len(mask), 1 + int(counts.max(initial=0))), dtype=np.int64)
        out[:, 0] = counts
        for r, row in enumerate(mask):
            out[r, 1:1 + counts[r]] = np.nonzero(row)[0]
        return out

    @property
    def parameters(self) -> np.ndarray:
        """(EA, L_e, n_elements, 2 G): the scalars of :func:`geometric_force_into` and friends.

        Examples
        --------
        >>> from flexrobot.spinup import krb_mesh
        >>> GeometricStiffening.from_mesh(krb_mesh(2)).parameters[1:]
        array([4., 2., 8.])
        """
        return np.array([self.axial_rigidity_N, self.element_length_m, self.n_elements,
                         self.slope_rows_per_element], dtype=np.float64)

    def axial_forces_N(self, q) -> np.ndarray:
        """N_e = EA eps_e of each element (N, tension positive).

        Parameters
        ----------
        q : ndarray (n,)
            Elastic coordinates (m, rad).

        Examples
        --------
        >>> from flexrobot.spinup import krb_mesh
        >>> mesh = krb_mesh(2)
        >>> q = np.zeros(12); q[6] = 1e-4   # tip stretched 0.1 mm, straight: only element 2 strains
        >>> n = GeometricStiffening.from_mesh(mesh).axial_forces_N(q)
        >>> float(n[0]), bool(np.isclose(n[1], mesh.section.elastic_modulus_Pa * mesh.section.area_m2 * 1e-4 / 4.0))
        (0.0, True)
        """
        out = np.zeros(self.n_elements)
        axial_forces_into(self.rows, self.row_nonzeros, self.parameters, np.ascontiguousarray(q, dtype=np.float64), out)
        return out

    def strain_energy_J(self, q) -> float:
        """U - 1/2 q^T K q: the axial strain energy beyond the linear one (J).

        Parameters
        ----------
        q : ndarray (n,)
            Elastic coordinates (m, rad).

        Examples
        --------
        >>> from flexrobot.spinup import krb_mesh
        >>> geo = GeometricStiffening.from_mesh(krb_mesh(2))
        >>> q = np.zeros(12); q[6] = 1e-4   # straight: no bending slopes, nothing beyond the linear energy
        >>> geo.strain_energy_J(q)
        0.0
        """
        return float(geometric_energy(self.rows, self.row_nonzeros, self.parameters, np.ascontiguousarray(q, dtype=np.float64)))

    def internal_force(self, q) -> np.ndarray:
        """g = dU/dq beyond K q (N, N m).

        Parameters
        ----------
        q : ndarray (n,)
            Elastic coordinates (m, rad).

        Examples
        --------
        >>> from flexrobot.spinup import krb_mesh
        >>> geo = GeometricStiffening.from_mesh(krb_mesh(1))
        >>> q = np.array([0.0, 0.1, 0.0, 0.0, 0.0, 0.02])   # tip deflected in x-y
        >>> eps = 1e-7 * np.eye(6)[1]   # the gradient of the energy, by a central difference
        >>> fd = (geo.strain_energy_J(q + eps) - geo.strain_energy_J(q - eps)) / 2e-7
        >>> bool(np.isclose(geo.internal_force(q)[1], fd, rtol=1e-6))
        True
        """
        out = np.zeros(self.rows.shape[1])
        geometric_force_into(self.rows, self.row_nonzeros, self.parameters, np.ascontiguousarray(q, dtype=np.float64), out, 1.0)
        return out

    def tangent_stiffness(self, q) -> np.ndarray:
        """K_g = d^2 U / dq^2 beyond K (n x n).

        Parameters
        ----------
        q : ndarray (n,)
            Elastic coordinates (m, rad).

        Examples
        --------
        >>> from flexrobot.spinup import krb_mesh
        >>> mesh = krb_mesh(1)
        >>> geo = GeometricStiffening.from_mesh(mesh)
        >>> q = np.zeros(6); q[0] = 1e-4   # straight, axial force N: K_g = N K_G0 (Przemieniecki)
        >>> n = geo.axial_forces_N(q)[0]
        >>> bool(np.allclose(geo.tangent_stiffness(q)[1:, 1:],
        ...                  n * element_geometric_stiffness(8.0)[7:, 7:], rtol=1e-6, atol=1e-9 * n))
        True
        """
        n = self.rows.shape[1]
        out = np.zeros((n, n))
        geometric_tangent_into(self.rows, self.row_nonzeros, self.parameters, np.ascontiguousarray(q, dtype=np.float64), out)
        return out


@njit(cache=True)
def _element_state(rows, nz, par, q, e):
    """(a_e . q, s_e) of element e (its rows' non-zeros ``nz``: :attr:`GeometricStiffening.row_nonzeros`)."""
    n_row = 1 + int(par[3])
    r0 = e * n_row
    a = 0.0
    for z in range(1, 1 + nz[r0, 0]):
        a += rows[r0, nz[r0, z]] * q[nz[r0, z]]
    s = 0.0
    for r in range(r0 + 1, r0 + n_row):
        c = 0.0
        for z in range(1, 1 + nz[r, 0]):
            c += rows[r, nz[r, z]] * q[nz[r, z]]
        s += c * c
    return a, s


@njit(cache=True)
def axial_forces_into(rows, nz, par, q, out):
    """out[e] = N_e (N) of each element."""
    ea, le = par[0], par[1]
    for e in range(int(par[2])):
        a, s = _element_state(rows, nz, par, q, e)
        out[e] = ea * (a + 0.5 * s / le)


@njit(cache=True)
def geometric_energy(rows, nz, par, q):
    """sum_e EA (a_e.q s_e / 2 + s_e^2 / (8 L_e)): U beyond the linear axial energy (J)."""
    ea, le = par[0], par[1]
    u = 0.0
    for e in range(int(par[2])):
        a, s = _element_state(rows, nz, par, q, e)
        u += ea * (0.5 * a * s + s * s / (8.0 * le))
    return u


@njit(cache=True)
def geometric_force_into(rows, nz, par, q, out, sign):
    """out += sign * g(q) (the gradient of :func:`geometric_energy`)."""
    scratch = np.empty(int(par[3]))
    for e in range(int(par[2])):
        element_force_into(rows, nz, par, q, out, sign, e, scratch)


@njit(cache=True)
def element_force_into(rows, nz, par, q, out, sign, e, scratch):
    """out += sign * g_e(q) of element e, on its rows' non-zeros ``nz`` (:attr:`GeometricStiffening.row_nonzeros`);
    ``scratch``: 2 G floats, overwritten."""
    ea, le = par[0], par[1]
    n_slope = int(par[3])
    r0 = e * (1 + n_slope)
    a = 0.0
    for z in range(1, 1 + nz[r0, 0]):
        a += rows[r0, nz[r0, z]] * q[nz[r0, z]]
    s = 0.0
    for k in range(n_slope):
        r = r0 + 1 + k
        c = 0.0
        for z in range(1, 1 + nz[r, 0]):
            c += rows[r, nz[r, z]] * q[nz[r, z]]
        scratch[k] = c
        s += c * c
    axial = ea * (a + 0.5 * s / le)
    fa = sign * 0.5 * ea * s
    for z in range(1, 1 + nz[r0, 0]):
        out[nz[r0, z]] += fa * rows[r0, nz[r0, z]]
    for k in range(n_slope):
        r = r0 + 1 + k
        f = sign * axial * scratch[k]
        for z in range(1, 1 + nz[r, 0]):
            out[nz[r, z]] += f * rows[r, nz[r, z]]


@njit(cache=True)
def geometric_tangent_into(rows, nz, par, q, out):
    """out += K_g(q) (n x n) on the elements' non-zeros ``nz`` (:attr:`GeometricStiffening.row_nonzeros`);
    allocation apart from an n-vector and n indices."""
    ea, le = par[0], par[1]
    n_row = 1 + int(par[3])
    n = q.shape[0]
    h = np.zeros(n)
    cols = np.empty(n, dtype=np.int64)  # the coordinates where a_e or h_e is non-zero
    for e in range(int(par[2])):
        r0 = e * n_row
        a, s = _element_state(rows, nz, par, q, e)
        axial = ea * (a + 0.5 * s / le)
        for r in range(r0 + 1, r0 + n_row):
            c = 0.0
            for z in range(1, 1 + nz[r, 0]):
                c += rows[r, nz[r, z]] * q[nz[r, z]]
            for z in range(1, 1 + nz[r, 0]):
                h[nz[r, z]] += c * rows[r, nz[r, z]]
            for zi in range(1, 1 + nz[r, 0]):
                i = nz[r, zi]
                di = axial * rows[r, i]
                for zj in range(1, 1 + nz[r, 0]):
                    out[i, nz[r, zj]] += di * rows[r, nz[r, zj]]
        n_cols = 0
        for i in range(n):
            if rows[r0, i] != 0.0 or h[i] != 0.0:
                cols[n_cols] = i
                n_cols += 1
        for ti in range(n_cols):
            i = cols[ti]
            ai, hi = rows[r0, i], h[i]
            for tj in range(n_cols):
                j = cols[tj]
                out[i, j] += ea * (ai * h[j] + hi * rows[r0, j] + hi * h[j] / le)
        for ti in range(n_cols):
            h[cols[ti]] = 0.0


__all__ = ["GeometricStiffening", "element_geometric_stiffness", "axial_forces_into", "geometric_energy",
           "geometric_force_into", "element_force_into",
           "geometric_tangent_into"]
