"""The assembled constrained system of the robot: M(q), forces, closure constraints and their Jacobian.

Coordinates (SPEC section 3a), ``q = [chain 1 | chain 2 | chain 3 | P | alpha]`` with, per chain,
``[theta_1, theta_2, theta_3, eta]`` (eta: the driven link's elastic coordinates, empty for the rigid
model), the platform centre P (m) and its Cardan angles alpha (rad).

Each chain is a set of mass points (the two-point rules of the rigid rods and the Gauss points of the
flexible link), each with r_p(q), J_p = dr_p/dq and the velocity-product acceleration (J_p_dot q_dot). The
Lagrange equations (paper Eq. 7) of  T = 1/2 sum m_p |J_p q_dot|^2 + (section rotary energy)  give

    M = sum m_p J_p^T J_p + M_rot,        F = sum m_p J_p^T (g - J_p_dot q_dot) + F_rot - K q_f - C q_f_dot

(SPEC section 3a; Shabana, "Dynamics of Multibody Systems", ch. 5), so the rigid-elastic coupling
(inertia shape integrals, Coriolis and centrifugal terms) is in M and F in full. The closed loops add,
per chain, the tip closure r_tip(q) = P + R_P r_p u_i (3 equations) and the Hooke condition
a4 . a5 = 0 (1 equation); with multipliers lambda the equations of motion are (paper Eq. 10)

    M(q) q_ddot + Phi_q^T lambda = F(q, q_dot, t) + B tau.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bodies.flexible_link import FlexibleLinkModel, rigid_driven_link
from .bodies.platform import PlatformModel, cardan_rate_matrix, cardan_rotation
from .bodies.rigid_link import RodModel
from .chain import chains_from_config

CLOSURE_PER_CHAIN = 4


def _cross(a, b):
    """Row-wise cross product of broadcastable (..., 3) arrays."""
    return np.stack((a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
                     a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
                     a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]), axis=-1)


def _skew_rows(v):
    """Cross-product matrices of each row of v (k, 3) -> (k, 3, 3)."""
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -v[..., 2], v[..., 1]
    out[..., 1, 0], out[..., 1, 2] = v[..., 2], -v[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -v[..., 1], v[..., 0]
    return out


@dataclass(frozen=True, eq=False)
class RobotModel:
    """Constant description of the robot's equations (built once from a configuration).

    Parameters
    ----------
    config : RobotConfig
    rigid : bool
        Rigid driven links (no elastic coordinates).
    """

    config: object
    rigid: bool
    link: FlexibleLinkModel
    driving: RodModel
    intermediate: RodModel
    platform: PlatformModel
    gravity: np.ndarray
    radial: np.ndarray      # (3 chains, 3) u_i
    tangential: np.ndarray  # (3 chains, 3) t_i
    base: np.ndarray        # (3 chains, 3) A_i
    attach: np.ndarray      # (3 chains, 3) r_p u_i in platform coordinates

    @classmethod
    def from_config(cls, config, rigid: bool = False) -> "RobotModel":
        chains = chains_from_config(config)
        link = rigid_driven_link(config) if rigid else FlexibleLinkModel.from_config(config)
        return cls(
            config=config,
            rigid=rigid,
            link=link,
            driving=RodModel(config.driving_link.mass_kg, config.driving_link.length_m),
            intermediate=RodModel(config.intermediate_link.mass_kg, config.intermediate_link.length_m),
            platform=PlatformModel.from_config(config),
            gravity=config.gravity,
            radial=np.array([c.u for c in chains]),
            tangential=np.array([c.t for c in chains]),
            base=np.array([c.base_point for c in chains]),
            attach=np.array([c.platform_point for c in chains]),
        )

    # -- sizes and indices ------------------------------------------------------------------------
    @property
    def n_elastic(self) -> int:
        """Elastic coordinates per chain."""
        return self.link.n_coordinates

    @property
    def n_chain(self) -> int:
        return 3 + self.n_elastic

    @property
    def n_coordinates(self) -> int:
        return 3 * self.n_chain + 6

    @property
    def n_closure(self) -> int:
        return 3 * CLOSURE_PER_CHAIN

    @property
    def drive_indices(self) -> np.ndarray:
        """Index of theta_i1 in q for each chain."""
        return np.arange(3) * self.n_chain

    @property
    def platform_slice(self) -> slice:
        return slice(3 * self.n_chain, 3 * self.n_chain + 3)

    @property
    def rotation_slice(self) -> slice:
        return slice(3 * self.n_chain + 3, 3 * self.n_chain + 6)

    def elastic_slices(self):
        return [slice(i * self.n_chain + 3, (i + 1) * self.n_chain) for i in range(3)]

    # -- chain kinematics -------------------------------------------------------------------------
    def _chain_frames(self, qc):
        th1, th2, th3 = qc[:, 0:1], qc[:, 1:2], qc[:, 2:3]
        beta = th1 + th2
        u, t = self.radial, self.tangential
        z = np.array([0.0, 0.0, 1.0])
        e1 = np.cos(th1) * u - np.sin(th1) * z
        e2 = np.cos(beta) * u - np.sin(beta) * z
        n0 = -np.sin(beta) * u - np.cos(beta) * z
        d = np.cos(th3) * n0 + np.sin(th3) * t
        y = np.cos(th3) * t - np.sin(th3) * n0
        frame = np.stack((d, y, e2), axis=2)  # columns of the driven link's floating frame
        c = self.base + self.driving.length_m * e1
        dpt = c + self.intermediate.length_m * e2
        return e1, e2, n0, frame, c, dpt

    def _points(self, q, v):
        """Positions, Jacobians, velocity-product accelerations and weights of every chain's mass points."""
        nc, ne = self.n_chain, self.n_elastic
        qc = q[: 3 * nc].reshape(3, nc)
        vc = v[: 3 * nc].reshape(3, nc)
        eta, eta_dot = qc[:, 3:], vc[:, 3:]
        e1, e2, n0, frame, c, dpt = self._chain_frames(qc)
        t = self.tangential
        w1, wb, w3 = vc[:, 0:1], vc[:, 0:1] + vc[:, 1:2], vc[:, 2:3]
        l1 = self.driving.length_m

        x1 = self.driving.positions_m[None, :, None]
        x2 = self.intermediate.positions_m[None, :, None]
        r1 = self.base[:, None, :] + x1 * e1[:, None, :]
        r2 = c[:, None, :] + x2 * e2[:, None, :]
        ubar = np.zeros((3, len(self.link.x_m), 3))
        ubar[:, :, 0] = self.link.x_m
        if ne:
            ubar += np.einsum("pia,ca->cpi", self.link.n_disp, eta)
        rho = np.einsum("cij,cpj->cpi", frame, ubar)
        r3 = dpt[:, None, :] + rho
        r = np.concatenate((r1, r2, r3), axis=1)
        n1, n2 = r1.shape[1], r2.shape[1]

        jac = np.zeros((3, r.shape[1], 3, nc))
        tt = t[:, None, :]
        jac[:, :, :, 0] = _cross(tt, r - self.base[:, None, :])
        jac[:, n1:, :, 1] = _cross(tt, r[:, n1:] - c[:, None, :])
        jac[:, n1 + n2:, :, 2] = _cross(e2[:, None, :], rho)
        if ne:
            a_n = np.einsum("cij,pja->cpia", frame, self.link.n_disp)
            jac[:, n1 + n2:, :, 3:] = a_n

        omega = wb * t + w3 * e2
        alpha_vp = w3 * wb * n0
        a_d = -l1 * w1 * w1 * e1 - self.intermediate.length_m * wb * wb * e2
        vp1 = -x1 * (w1 * w1 * e1)[:, None, :]
        vp2 = -l1 * (w1 * w1 * e1)[:, None, :] - x2 * (wb * wb * e2)[:, None, :]
        om = omega[:, None, :]
        vp3 = a_d[:, None, :] + _cross(alpha_vp[:, None, :], rho) + _cross(om, _cross(om, rho))
        if ne:
            vp3 = vp3 + 2.0 * _cross(om, np.einsum("cpia,ca->cpi", a_n, eta_dot))
        vp = np.concatenate((vp1, vp2, vp3), axis=1)
        weights = np.concatenate((self.driving.weights_kg, self.intermediate.weights_kg, self.link.mass_weight_kg))
        return r, jac, vp, weights, (e1, e2, n0, frame, c, dpt)

    # -- dynamics ---------------------------------------------------------------------------------
    def mass_matrix_and_forces(self, q, v, tau=None):
        """Mass matrix M(q) (n x n) and force vector F(q, q_dot) + B tau (n,).

        F holds gravity, quadratic velocity (Coriolis, centrifugal) forces, elastic and Rayleigh damping
        forces of the links, joint friction and the drive torques ``tau`` (N m, about +t_i; None = 0).
        """
        nc, ne, n = self.n_chain, self.n_elastic, self.n_coordinates
        r, jac, vp, w, frames = self._points(q, v)
        qc = q[: 3 * nc].reshape(3, nc)
        vc = v[: 3 * nc].reshape(3, nc)

        mass = np.zeros((n, n))
        force = np.zeros(n)
        jw = jac * w[None, :, None, None]
        m_chain = np.einsum("cpia,cpib->cab", jw, jac)
        f_chain = np.einsum("cpia,cpi->ca", jw, self.gravity - vp)

        # rotary inertia of the driven link's sections: torsion (with elastic twist) and transverse
        s3, c3 = np.sin(qc[:, 2]), np.cos(qc[:, 2])
        wb, w3 = vc[:, 0] + vc[:, 1], vc[:, 2]
        jt = self.link.twist_weight_kg_m2
        a = np.zeros((3, len(jt), nc))
        a[:, :, 0] = s3[:, None]
        a[:, :, 1] = s3[:, None]
        if ne:
            a[:, :, 3:] = self.link.n_twist[None]
        m_chain += np.einsum("p,cpa,cpb->cab", jt, a, a)
        spin = np.einsum("cpa,ca->cp", a, vc)  # section spin rate about the link axis (rad/s)
        s_sum = spin @ jt
        rate = c3 * w3 * wb
        f_chain -= rate[:, None] * np.einsum("p,cpa->ca", jt, a)
        f_chain[:, 0] -= c3 * w3 * s_sum
        f_chain[:, 1] -= c3 * w3 * s_sum
        f_chain[:, 2] += c3 * wb * s_sum
        it = self.link.transverse_rotary_inertia_kg_m2
        m_chain[:, 0:2, 0:2] += (it * c3 * c3)[:, None, None]
        m_chain[:, 2, 2] += it
        f_chain[:, 0] += 2.0 * it * c3 * s3 * w3 * wb
        f_chain[:, 1] += 2.0 * it * c3 * s3 * w3 * wb
        f_chain[:, 2] -= it * c3 * s3 * wb * wb

        if ne:
            f_chain[:, 3:] -= qc[:, 3:] @ self.link.stiffness.T + vc[:, 3:] @ self.link.damping.T
        fr = self.config.friction
        f_chain[:, 0] -= fr.drive_viscous_Nm_s_rad * vc[:, 0]
        if fr.drive_coulomb_Nm > 0.0:
            f_chain[:, 0] -= fr.drive_coulomb_Nm * np.tanh(vc[:, 0] / fr.coulomb_smoothing_rad_s)
        f_chain[:, 1:3] -= fr.passive_viscous_Nm_s_rad * vc[:, 1:3]
        if tau is not None:
            f_chain[:, 0] += tau

        for i in range(3):
            s = slice(i * nc, (i + 1) * nc)
            mass[s, s] = m_chain[i]
            force[s] = f_chain[i]
        ps = slice(3 * nc, n)
        alpha, alpha_dot = q[self.rotation_slice], v[self.rotation_slice]
        mass[ps, ps] = self.platform.mass_matrix(alpha)
        force[ps] = self.platform.forces(alpha, alpha_dot, self.gravity)
        return mass, force

    def tangent_stiffness_damping(self):
        """Constant parts of -dF/dq and -dF/dq_dot (elastic stiffness, Rayleigh damping, viscous friction).

        Used as the Newton iteration matrix's K_t and C_t; the configuration-dependent parts are left out
        (they are small against M / (beta h^2) at the step sizes used).
        """
        n, nc = self.n_coordinates, self.n_chain
        k = np.zeros((n, n))
        c = np.zeros((n, n))
        fr = self.config.friction
        coulomb_slope = fr.drive_coulomb_Nm / fr.coulomb_smoothing_rad_s
        for i, s in enumerate(self.elastic_slices()):
            k[s, s] = self.link.stiffness
            c[s, s] = self.link.damping
            c[i * nc, i * nc] += fr.drive_viscous_Nm_s_rad + coulomb_slope
            c[i * nc + 1, i * nc + 1] += fr.passive_viscous_Nm_s_rad
            c[i * nc + 2, i * nc + 2] += fr.passive_viscous_Nm_s_rad
        return k, c

    # -- closure constraints ----------------------------------------------------------------------
    def _tip(self, q):
        nc, ne = self.n_chain, self.n_elastic
        qc = q[: 3 * nc].reshape(3, nc)
        e1, e2, n0, frame, c, dpt = self._chain_frames(qc)
        ubar_tip = np.zeros((3, 3))
        ubar_tip[:, 0] = self.link.length_m
        a4_bar = np.zeros((3, 3))
        a4_bar[:, 2] = 1.0
        if ne:
            eta = qc[:, 3:]
            ubar_tip += eta @ self.link.tip_disp.T
            rot = eta @ self.link.tip_rot.T
            a4_bar[:, 0] = rot[:, 1]   # (e_z + theta x e_z) = (theta_y, -theta_x, 1)
            a4_bar[:, 1] = -rot[:, 0]
        rho_tip = np.einsum("cij,cj->ci", frame, ubar_tip)
        a4 = np.einsum("cij,cj->ci", frame, a4_bar)
        return e2, frame, c, dpt, rho_tip, a4

    def constraints(self, q) -> np.ndarray:
        """Closure residual (12,): per chain the tip-to-platform gap (m, 3) and a4 . a5 (1)."""
        e2, frame, c, dpt, rho_tip, a4 = self._tip(q)
        p = q[self.platform_slice]
        rot = cardan_rotation(q[self.rotation_slice])
        attach = self.attach @ rot.T
        a5 = self.tangential @ rot.T
        gap = dpt + rho_tip - p - attach
        hooke = np.einsum("ci,ci->c", a4, a5)
        return np.column_stack((gap, hooke)).ravel()

    def constraint_jacobian(self, q) -> np.ndarray:
        """Phi_q (12 x n) of :meth:`constraints`."""
        nc, ne, n = self.n_chain, self.n_elastic, self.n_coordinates
        e2, frame, c, dpt, rho_tip, a4 = self._tip(q)
        alpha = q[self.rotation_slice]
        rot = cardan_rotation(alpha)
        rg = rot @ cardan_rate_matrix(alpha)  # global angular velocity per alpha_dot
        t = self.tangential
        tip = dpt + rho_tip
        a5 = t @ rot.T
        attach = self.attach @ rot.T
        out = np.zeros((3, CLOSURE_PER_CHAIN, n))
        rows = np.arange(3)
        cols = rows * nc
        out[rows, :3, cols] = _cross(t, tip - self.base)
        out[rows, :3, cols + 1] = _cross(t, tip - c)
        out[rows, :3, cols + 2] = _cross(e2, rho_tip)
        hooke_beta = np.einsum("ci,ci->c", _cross(t, a4), a5)
        out[rows, 3, cols] = hooke_beta
        out[rows, 3, cols + 1] = hooke_beta
        out[rows, 3, cols + 2] = np.einsum("ci,ci->c", _cross(e2, a4), a5)
        if ne:
            fa5 = np.einsum("cij,ci->cj", frame, a5)
            for i in range(3):
                out[i, :3, cols[i] + 3:cols[i] + nc] = frame[i] @ self.link.tip_disp
                out[i, 3, cols[i] + 3:cols[i] + nc] = fa5[i, 0] * self.link.tip_rot[1] - fa5[i, 1] * self.link.tip_rot[0]
        out[:, :3, self.platform_slice] = -np.eye(3)
        # d(R r)/d alpha = -skew(R r) R G, so the gap's derivative is +skew(R r) R G
        out[:, :3, self.rotation_slice] = np.einsum("cij,jk->cik", _skew_rows(attach), rg)
        out[:, 3, self.rotation_slice] = _cross(a5, a4) @ rg
        return out.reshape(self.n_closure, n)

    # -- energy and outputs -----------------------------------------------------------------------
    def energy(self, q, v) -> dict:
        """Kinetic, gravitational and strain energy (J)."""
        mass, _ = self.mass_matrix_and_forces(q, v)
        r, _, _, w, _ = self._points(q, v)
        p = q[self.platform_slice]
        potential = -float(np.einsum("p,cpi,i->", w, r, self.gravity)) - self.platform.mass_kg * float(self.gravity @ p)
        strain = 0.0
        for s in self.elastic_slices():
            strain += 0.5 * float(q[s] @ self.link.stiffness @ q[s])
        kinetic = 0.5 * float(v @ mass @ v)
        return {"kinetic_J": kinetic, "gravity_J": potential, "strain_J": strain,
                "total_J": kinetic + potential + strain}

    def rigid_coordinates(self, theta: np.ndarray, p: np.ndarray) -> np.ndarray:
        """q for joint angles ``theta`` (3x3), platform centre ``p``, no elastic deformation, R_P = I."""
        q = np.zeros(self.n_coordinates)
        for i in range(3):
            q[i * self.n_chain:i * self.n_chain + 3] = theta[i]
        q[self.platform_slice] = p
        return q

    def tip_deflection(self, q) -> np.ndarray:
        """Elastic displacement of each driven link's tip in its floating frame (3 chains x 3, m)."""
        if not self.n_elastic:
            return np.zeros((3, 3))
        qc = q[: 3 * self.n_chain].reshape(3, self.n_chain)
        return qc[:, 3:] @ self.link.tip_disp.T
