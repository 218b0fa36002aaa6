"""The flexible driven link in a floating frame of reference (paper Eqs. 1-4; SPEC section 3).

A point of the link's centreline at undeformed position x (m) along the link is, in global coordinates,

    r = r_D + A(theta) (x_bar + N(x) q_f)              (paper Eq. 2, with u_0 = x_bar, u_f = N q_f)

with A the floating frame (origin D, clamped there: the joint rotation theta_3 is a rigid coordinate),
N the beam interpolation (:mod:`flexrobot.fem.beam`) and q_f = Psi eta the elastic coordinates: nodal
DOFs (Psi = I, full FE) or Craig-Bampton coordinates (Psi from :func:`flexrobot.fem.modes.reduced_basis`).

This module holds the link's constant description: quadrature points and weights, interpolation matrices
in the reduced basis, stiffness and Rayleigh damping (which are constant in the floating frame), and the
tip's interpolation for the Hooke joint, and the inertia shape integrals (:meth:`FlexibleLinkModel.
inertia_shape_integrals`) from which :mod:`flexrobot.system` evaluates the rigid-elastic coupling per step
(Shabana, "Dynamics of Multibody Systems", 4th ed., ch. 5).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..fem.beam import BeamMesh, BeamSection
from ..fem.geometric import GeometricStiffening


@dataclass(frozen=True, eq=False)
class FlexibleLinkModel:
    """Precomputed floating-frame data of one driven link (identical for the three chains).

    Attributes
    ----------
    mesh : BeamMesh
        The link's clamped-free mesh (:mod:`flexrobot.fem.beam`).
    x_m : (p,) undeformed positions of the quadrature points along the link
    mass_weight_kg : (p,) rho A dx of each point
    twist_weight_kg_m2 : (p,) rho J dx of each point (torsional rotary inertia of the sections)
    transverse_rotary_inertia_kg_m2 : float
        rho I L, the sections' rotary inertia about transverse axes (rigid-body part only: Euler-Bernoulli)
    n_disp : (p, 3, n) displacement (body frame) per elastic coordinate at each point
    n_twist : (p, n) torsion angle per elastic coordinate at each point
    tip_disp : (3, n) tip displacement per elastic coordinate
    tip_rot : (3, n) tip small rotation per elastic coordinate
    stiffness : (n, n) K = Psi^T K_ff Psi (N/m, N m/rad)
    damping : (n, n) C = alpha M + beta K (Rayleigh) in the same coordinates
    mass : (n, n) Psi^T M_ff Psi
    basis : (n_free, n) Psi (identity for full FE)
    geometric : GeometricStiffening or None
        The axial strain's nonlinear part in the same coordinates (``config.fem.geometric_stiffening``;
        None: the linear floating-frame model): per element for full FE; for Craig-Bampton one mean axial
        strain of the link (its interior axial field cannot follow the foreshortening), exact for a uniform
        axial force, as the tip load gives (docs/model.md section 3a).

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> link = FlexibleLinkModel.from_config(default_config().with_fem(elements=2))
    >>> link.stiffness.shape, link.x_m.shape, round(float(link.mass_weight_kg.sum()), 9)   # 1.5 kg link
    ((12, 12), (8,), 1.5)
    """

    mesh: BeamMesh
    basis: np.ndarray
    x_m: np.ndarray
    mass_weight_kg: np.ndarray
    twist_weight_kg_m2: np.ndarray
    transverse_rotary_inertia_kg_m2: float
    n_disp: np.ndarray
    n_twist: np.ndarray
    tip_disp: np.ndarray
    tip_rot: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    mass: np.ndarray
    geometric: GeometricStiffening | None = None

    @property
    def n_coordinates(self) -> int:
        """Number n of elastic coordinates (nodal DOFs, or 6 + modes for Craig-Bampton).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> FlexibleLinkModel.from_config(default_config().with_fem(elements=2, modes=1)).n_coordinates
        7
        """
        return self.basis.shape[1]

    @property
    def length_m(self) -> float:
        """Length of the link (m).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> FlexibleLinkModel.from_config(default_config().with_fem(elements=1)).length_m
        0.8
        """
        return self.mesh.length_m

    @classmethod
    def from_config(cls, config) -> "FlexibleLinkModel":
        """Build from ``config.driven_link``, ``config.fem`` (elements, modes) and ``config.damping``.

        K and M are projected on the basis, K = Psi^T K_ff Psi, and C = alpha M + beta K (Rayleigh).

        Parameters
        ----------
        config : RobotConfig
            The robot (e.g. :func:`flexrobot.config.default_config`).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> cfg = default_config().with_fem(elements=2)
        >>> link = FlexibleLinkModel.from_config(cfg)
        >>> bool(np.allclose(link.damping, cfg.damping.rayleigh_beta_s * link.stiffness))   # alpha = 0
        True
        >>> link.geometric is not None   # geometric stiffening on by default
        True
        """
        link = config.driven_link
        section = BeamSection.from_link(link)
        mesh = BeamMesh(section, link.length_m, config.fem.elements)
        k_ff = mesh.stiffness_matrix()
        m_ff = mesh.mass_matrix()
        if config.fem.modes > 0:
            from ..fem.modes import reduced_basis

            basis = reduced_basis(mesh, config.fem.modes)
        else:
            basis = np.eye(mesh.n_free_dofs)
        x, wm, wt, nd, nt = mesh.quadrature()
        tip = mesh.tip_dofs
        k = basis.T @ k_ff @ basis
        m = basis.T @ m_ff @ basis
        k = 0.5 * (k + k.T)
        m = 0.5 * (m + m.T)
        c = config.damping.rayleigh_alpha_1_s * m + config.damping.rayleigh_beta_s * k
        rotary = section.density_kg_m3 * section.second_moment_y_m4 * link.length_m
        return cls(
            mesh=mesh,
            basis=basis,
            x_m=x,
            mass_weight_kg=wm,
            twist_weight_kg_m2=wt,
            transverse_rotary_inertia_kg_m2=rotary,
            n_disp=np.einsum("pia,ab->pib", nd, basis),
            n_twist=nt @ basis,
            tip_disp=basis[tip][:3],
            tip_rot=basis[tip][3:],
            stiffness=k,
            damping=c,
            mass=m,
            geometric=(GeometricStiffening.from_mesh(mesh, basis, per_link=config.fem.modes > 0)
                       if config.fem.geometric_stiffening else None),
        )

    def inertia_shape_integrals(self):
        """The link's inertia shape integrals (Shabana, "Dynamics of Multibody Systems", 4th ed., sec. 5.4),
        as sums over its quadrature points p with weights m_p = rho A dx, u_bar_p = (x_p, 0, 0):

            m = sum m_p,   s_x = sum m_p x_p,   s_xx = sum m_p x_p^2                     (kg, kg m, kg m^2)
            S_c = sum m_p N_p[c, :],    S_xc = sum m_p x_p N_p[c, :]                      (rows c = x, y, z)
            S_dc = sum m_p N_p[d, :]^T N_p[c, :]                                          (n x n, d, c = x, y, z)

        With them every sum over the points that the driven link's M and F need (``system._driven_link_inertia``)
        is a polynomial in the elastic coordinates and rates whose cost does not depend on the points: the same
        sums, evaluated in another order (they equal the point-by-point ones to rounding).

        Returns
        -------
        scalars : ndarray (3,)
            m, s_x, s_xx.
        first : ndarray (6, n)
            S_x, S_y, S_z, then S_xx, S_xy, S_xz (rows of the first moments, times x for the last three).
        second : ndarray (3, 3, n, n)
            S_dc.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> link = FlexibleLinkModel.from_config(default_config().with_fem(elements=2))
        >>> scalars, first, second = link.inertia_shape_integrals()
        >>> round(float(scalars[0]), 9), round(float(scalars[1] / scalars[0]), 9)   # 1.5 kg, centre at L / 2
        (1.5, 0.4)
        >>> bool(np.allclose(second[0, 0] + second[1, 1] + second[2, 2] + np.einsum(
        ...     "p,pa,pb->ab", link.twist_weight_kg_m2, link.n_twist, link.n_twist), link.mass))   # M = trace + torsion
        True
        """
        w, x, nd = self.mass_weight_kg, self.x_m, self.n_disp
        scalars = np.array([w.sum(), w @ x, w @ (x * x)])
        first = np.vstack((np.einsum("p,pcj->cj", w, nd), np.einsum("p,p,pcj->cj", w, x, nd)))
        second = np.einsum("p,pdj,pck->dcjk", w, nd, nd)
        return scalars, first, second

    def strain_energy_J(self, q_f) -> float:
        """Strain energy 1/2 q^T K q (+ the geometric part, if on) of elastic coordinates ``q_f`` (J).

        Parameters
        ----------
        q_f : ndarray (n,)
            Elastic coordinates of the link (m, rad).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> link = FlexibleLinkModel.from_config(default_config().with_fem(elements=2))
        >>> q = np.zeros(12); q[[0, 6]] = 0.5e-4, 1e-4   # uniform stretch, tip 0.1 mm: EA / (2 L) u^2
        >>> bool(np.isclose(link.strain_energy_J(q), link.mesh.section.elastic_modulus_Pa
        ...                 * link.mesh.section.area_m2 / (2 * 0.8) * 1e-8))
        True
        """
        q_f = np.asarray(q_f, dtype=float)
        u = 0.5 * float(q_f @ self.stiffness @ q_f)
        if self.geometric is not None:
            u += self.geometric.strain_energy_J(q_f)
        return u


def rigid_driven_link(config) -> FlexibleLinkModel:
    """The driven link as a rigid body: the same quadrature, no elastic coordinates.

    Parameters
    ----------
    config : RobotConfig
        The robot; ``config.fem.elements`` sets the quadrature (>= 1).

    Raises
    ------
    ConfigError
        If ``config.fem.elements`` < 1.

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> rigid = rigid_driven_link(default_config().with_fem(elements=1))
    >>> rigid.n_coordinates, round(float(rigid.mass_weight_kg.sum()), 9)
    (0, 1.5)
    """
    if config.fem.elements < 1:
        raise ConfigError("fem.elements must be >= 1")
    full = FlexibleLinkModel.from_config(config.with_fem(modes=0))
    n_points = len(full.x_m)
    return FlexibleLinkModel(
        mesh=full.mesh,
        basis=np.zeros((full.mesh.n_free_dofs, 0)),
        x_m=full.x_m,
        mass_weight_kg=full.mass_weight_kg,
        twist_weight_kg_m2=full.twist_weight_kg_m2,
        transverse_rotary_inertia_kg_m2=full.transverse_rotary_inertia_kg_m2,
        n_disp=np.zeros((n_points, 3, 0)),
        n_twist=np.zeros((n_points, 0)),
        tip_disp=np.zeros((3, 0)),
        tip_rot=np.zeros((3, 0)),
        stiffness=np.zeros((0, 0)),
        damping=np.zeros((0, 0)),
        mass=np.zeros((0, 0)),
    )
