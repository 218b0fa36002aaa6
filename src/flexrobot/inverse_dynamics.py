"""Inverse dynamics of the rigid robot by virtual work (the feedforward tau_0 of paper Eq. 12).

With R_P = I the rigid robot has the three platform coordinates P as independent coordinates. Each chain's
joint rates follow from theta_dot_i = A_i^-1 P_dot, A_i = dB_i/dtheta_i (:mod:`flexrobot.kinematics`), and
its accelerations from A_i theta_ddot_i = P_ddot - A_i_dot theta_dot_i. The principle of virtual work with
delta theta_i = A_i^-1 delta P and delta theta_1 = J_d delta P (J_d = d theta_1 / dP) gives

    J_d^T tau = sum_i A_i^-T (M_i theta_ddot_i - F_i) + m_P (P_ddot - g)  =  M_x P_ddot + h_x

with M_i, F_i the chain's mass matrix and forces in its joint coordinates (:class:`~flexrobot.system.RobotModel`,
rigid). No constraint multipliers are involved, so comparing these torques with the prescribed-drive
multipliers of :mod:`flexrobot.dynamics` checks the constrained formulation independently.

The computation of one sample in drive coordinates (forward kinematics by Newton on the closure, the chains'
closed-form inverse kinematics and tip Jacobians of :mod:`flexrobot.chain`, one pass of the model's kernel,
the virtual-work mapping) is one compiled function, :func:`drive_dynamics_kernel`; the batch forms
(``*_batch``, arrays with a leading N) are a compiled loop over it, the same numbers as the per-sample
methods. A drive state whose platform a chain cannot reach is named by the Python kinematics
(:class:`~flexrobot.errors.WorkspaceError`).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .errors import WorkspaceError
from .kinematics import Kinematics
from .system import RobotModel, _evaluate_kernel

#: Forward kinematics (as :meth:`Kinematics.platform_position`): Newton on the closure until the step is below
#: FK_TOL_M (m), at most FK_MAX_ITER iterations, from FK_START_M (m) or the previous sample's platform centre.
FK_TOL_M = 1e-13
FK_MAX_ITER = 50
FK_START_M = (0.0, 0.0, -0.7)
#: Rows of the kernels' scratch array (3-vectors).
_SCRATCH_ROWS = 36
# kernel status codes
_OK, _REFUSED, _NOT_CONVERGED = 0, 1, 2


@njit(cache=True)
def _inv3_into(a, out):
    """out = a^-1 (3 x 3) by the adjugate (Cramer's rule)."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    det = a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02
    out[0, 0], out[1, 0], out[2, 0] = c00 / det, c01 / det, c02 / det
    out[0, 1] = (a[2, 1] * a[0, 2] - a[2, 2] * a[0, 1]) / det
    out[1, 1] = (a[2, 2] * a[0, 0] - a[2, 0] * a[0, 2]) / det
    out[2, 1] = (a[2, 0] * a[0, 1] - a[2, 1] * a[0, 0]) / det
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) / det
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) / det
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) / det


@njit(cache=True)
def _cross(a, b, out):
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]


@njit(cache=True)
def _chain_ik(geo, lengths, limits, i, p, out) -> bool:
    """Joint angles (theta_1, theta_2, theta_3) of chain ``i`` at platform centre ``p`` into ``out``, as
    :meth:`Kinematics.chain_ik`; False if it refuses the point (reach, branch, elbow or driven link angle).
    geo (3, 5, 3): per chain u, t, z, A, r_p u;  lengths: l1, l2, l3 (m);  limits: min elbow sine, min
    driven cosine."""
    u, t, z, a, r = geo[i, 0], geo[i, 1], geo[i, 2], geo[i, 3], geo[i, 4]
    l1, l2, l3 = lengths[0], lengths[1], lengths[2]
    b0, b1, b2 = p[0] + r[0] - a[0], p[1] + r[1] - a[1], p[2] + r[2] - a[2]
    sin3 = (b0 * t[0] + b1 * t[1] + b2 * t[2]) / l3
    if not abs(sin3) < 1.0:
        return False
    th3 = np.arcsin(sin3)
    l3c = l3 * np.cos(th3)
    big_l = np.hypot(l2, l3c)
    delta = np.arctan2(l3c, l2)
    x = b0 * u[0] + b1 * u[1] + b2 * u[2]
    y = -(b0 * z[0] + b1 * z[1] + b2 * z[2])
    dist = np.hypot(x, y)
    if dist > l1 + big_l or dist < abs(l1 - big_l):
        return False
    cos_g = (dist * dist - l1 * l1 - big_l * big_l) / (2.0 * l1 * big_l)
    gamma = np.arccos(min(max(cos_g, -1.0), 1.0))
    th1 = np.arctan2(y, x) - np.arctan2(big_l * np.sin(gamma), l1 + big_l * np.cos(gamma))
    th1 = np.arctan2(np.sin(th1), np.cos(th1))
    if np.cos(th1) <= 0.0 or abs(np.sin(gamma)) < limits[0] or np.cos(th3) < limits[1]:
        return False
    out[0], out[1], out[2] = th1, gamma - delta, th3
    return True


@njit(cache=True)
def _directions(geo, i, theta, w):
    """e1, e2, n0, d of chain ``i`` at ``theta`` into w[0:4] (:meth:`ChainGeometry.directions`)."""
    u, t, z = geo[i, 0], geo[i, 1], geo[i, 2]
    beta = theta[0] + theta[1]
    c1, s1, cb, sb = np.cos(theta[0]), np.sin(theta[0]), np.cos(beta), np.sin(beta)
    c3, s3 = np.cos(theta[2]), np.sin(theta[2])
    for k in range(3):
        w[0, k] = c1 * u[k] - s1 * z[k]
        w[1, k] = cb * u[k] - sb * z[k]
        w[2, k] = -sb * u[k] - cb * z[k]
        w[3, k] = c3 * w[2, k] + s3 * t[k]


@njit(cache=True)
def _tip_jacobian(geo, lengths, i, theta, jac, w):
    """dB/dtheta (3 x 3) of chain ``i`` at ``theta`` into ``jac`` (:meth:`ChainGeometry.tip_jacobian`); w[0:7]."""
    _directions(geo, i, theta, w)
    t, e1, e2, d, r2, r1, c = geo[i, 1], w[0], w[1], w[3], w[4], w[5], w[6]
    for k in range(3):
        r2[k] = lengths[1] * e2[k] + lengths[2] * d[k]
        r1[k] = lengths[0] * e1[k] + r2[k]
    _cross(t, r1, c)
    jac[:, 0] = c
    _cross(t, r2, c)
    jac[:, 1] = c
    for k in range(3):
        r1[k] = lengths[2] * d[k]
    _cross(e2, r1, c)
    jac[:, 2] = c


@njit(cache=True)
def _tip_velocity_product(geo, lengths, i, theta, theta_dot, out, w):
    """(d/dt dB/dtheta) theta_dot of chain ``i`` into ``out`` (:meth:`ChainGeometry.tip_velocity_product`);
    w[0:8]."""
    _directions(geo, i, theta, w)
    t, e1, e2, n0, d, omega, rd, c, c2 = geo[i, 1], w[0], w[1], w[2], w[3], w[4], w[5], w[6], w[7]
    w1, w2, w3 = theta_dot[0], theta_dot[1], theta_dot[2]
    wb = w1 + w2
    for k in range(3):
        omega[k] = wb * t[k] + w3 * e2[k]
        rd[k] = lengths[2] * d[k]
        n0[k] = w3 * wb * n0[k]  # the angular acceleration's velocity product alpha_vp
        out[k] = -lengths[0] * w1 * w1 * e1[k] - lengths[1] * wb * wb * e2[k]
    _cross(n0, rd, c)
    _cross(omega, rd, c2)
    _cross(omega, c2, rd)
    for k in range(3):
        out[k] += c[k] + rd[k]


@njit(cache=True)
def _configuration(geo, lengths, limits, p, theta, a_inv, w) -> bool:
    """theta (3, 3) and A_i^-1 (3, 3, 3) at platform centre ``p``; False if a chain refuses ``p``. w[0:11]."""
    for i in range(3):
        if not _chain_ik(geo, lengths, limits, i, p, theta[i]):
            return False
        _tip_jacobian(geo, lengths, i, theta[i], w[8:11], w)
        _inv3_into(w[8:11], a_inv[i])
    return True


@njit(cache=True)
def _forward_kinematics(geo, lengths, limits, theta1, p, theta, a_inv, w) -> int:
    """Platform centre ``p`` (in: the start, out: the solution) for drive angles ``theta1`` by Newton on the
    closure (:meth:`Kinematics.platform_position`), theta and A_i^-1 there; the status. w[0:18]."""
    jd, jd_inv, res = w[11:14], w[14:17], w[17]
    for _ in range(FK_MAX_ITER):
        if not _configuration(geo, lengths, limits, p, theta, a_inv, w):
            return _REFUSED
        for i in range(3):
            jd[i] = a_inv[i, 0]
            res[i] = theta[i, 0] - theta1[i]
        _inv3_into(jd, jd_inv)
        norm2 = 0.0
        for k in range(3):
            step = jd_inv[k, 0] * res[0] + jd_inv[k, 1] * res[1] + jd_inv[k, 2] * res[2]
            p[k] -= step
            norm2 += step * step
        if np.sqrt(norm2) < FK_TOL_M:
            return _OK if _configuration(geo, lengths, limits, p, theta, a_inv, w) else _REFUSED
    return _NOT_CONVERGED


@njit(cache=True)
def _task_terms(geo, lengths, kd, n_chain, m_platform, gravity, theta, a_inv, p, p_dot, q, v, mass, force,
                m_x, h_x, vps, w):
    """M_x (3, 3), h_x (3,) with J_d^T tau = M_x P_ddot + h_x, and each chain's tip velocity product vps
    (3, 3), from theta and A_i^-1 at ``p`` and the platform velocity ``p_dot`` (module docstring). kd: the rigid
    model's kernel data, then tau, Phi, Phi_q, scalars placeholders; q, v, mass, force: its buffers. w[0:27]."""
    thd, ma, vec, rhs = w[18:21], w[21:24], w[24], w[25]
    q[:] = 0.0
    v[:] = 0.0
    mass[:, :] = 0.0
    force[:] = 0.0
    for i in range(3):
        for j in range(3):
            thd[i, j] = a_inv[i, j, 0] * p_dot[0] + a_inv[i, j, 1] * p_dot[1] + a_inv[i, j, 2] * p_dot[2]
            q[i * n_chain + j], v[i * n_chain + j] = theta[i, j], thd[i, j]
    for k in range(3):
        q[3 * n_chain + k], v[3 * n_chain + k] = p[k], p_dot[k]
    _evaluate_kernel(kd[0], kd[1], kd[2], kd[3], kd[4], kd[5], kd[6], kd[7], kd[8], kd[9], kd[10], kd[11], q, v,
                     kd[12], True, False, mass, force, kd[13], kd[14], kd[15])
    for r in range(3):
        for c in range(3):
            m_x[r, c] = m_platform if r == c else 0.0
        h_x[r] = -m_platform * gravity[r]
    for i in range(3):
        s = i * n_chain
        a = a_inv[i]
        _tip_velocity_product(geo, lengths, i, theta[i], thd[i], vps[i], w)
        for r in range(3):  # ma = M_i A_i^-1, vec = A_i^-1 vp_i
            vec[r] = a[r, 0] * vps[i, 0] + a[r, 1] * vps[i, 1] + a[r, 2] * vps[i, 2]
            for c in range(3):
                ma[r, c] = mass[s + r, s] * a[0, c] + mass[s + r, s + 1] * a[1, c] + mass[s + r, s + 2] * a[2, c]
        for r in range(3):  # rhs = -M_i A_i^-1 vp_i - F_i
            rhs[r] = -(mass[s + r, s] * vec[0] + mass[s + r, s + 1] * vec[1] + mass[s + r, s + 2] * vec[2]) - force[s + r]
        for r in range(3):
            h_x[r] += a[0, r] * rhs[0] + a[1, r] * rhs[1] + a[2, r] * rhs[2]
            for c in range(3):
                m_x[r, c] += a[0, r] * ma[0, c] + a[1, r] * ma[1, c] + a[2, r] * ma[2, c]


@njit(cache=True)
def drive_dynamics_kernel(geo, lengths, limits, kd, n_chain, m_platform, gravity, theta1, theta1_dot, p,
                          theta, a_inv, q, v, mass, force, m_x, h_x, vps, w, m_d, h_d) -> int:
    """M_d (3, 3) and h_d (3,) with tau = M_d theta1_ddot + h_d at drive angles and rates ``theta1``,
    ``theta1_dot`` (:meth:`RigidModel.drive_dynamics`): forward kinematics from ``p`` (in: the start, out:
    the platform centre), then M_d = J_d^-T M_x J_d^-1, h_d = J_d^-T (M_x J_d^-1 b + h_x), b_i = the drive row
    of A_i^-1 times chain i's tip velocity product. Returns the status (0: done; 1: a chain refuses an
    iterate; 2: no convergence). The other arguments are buffers (:class:`RigidModel`)."""
    status = _forward_kinematics(geo, lengths, limits, theta1, p, theta, a_inv, w)
    if status != _OK:
        return status
    jd, j_inv, p_dot, b, mb, tmp = w[11:14], w[26:29], w[29], w[30], w[31], w[32:35]
    for i in range(3):
        jd[i] = a_inv[i, 0]
    _inv3_into(jd, j_inv)
    for r in range(3):
        p_dot[r] = j_inv[r, 0] * theta1_dot[0] + j_inv[r, 1] * theta1_dot[1] + j_inv[r, 2] * theta1_dot[2]
    _task_terms(geo, lengths, kd, n_chain, m_platform, gravity, theta, a_inv, p, p_dot, q, v, mass, force,
                m_x, h_x, vps, w)
    for i in range(3):
        b[i] = a_inv[i, 0, 0] * vps[i, 0] + a_inv[i, 0, 1] * vps[i, 1] + a_inv[i, 0, 2] * vps[i, 2]
    for r in range(3):  # p_dot <- J_d^-1 b, then mb = M_x J_d^-1 b + h_x, tmp = M_x J_d^-1
        p_dot[r] = j_inv[r, 0] * b[0] + j_inv[r, 1] * b[1] + j_inv[r, 2] * b[2]
    for r in range(3):
        mb[r] = m_x[r, 0] * p_dot[0] + m_x[r, 1] * p_dot[1] + m_x[r, 2] * p_dot[2] + h_x[r]
        for c in range(3):
            tmp[r, c] = m_x[r, 0] * j_inv[0, c] + m_x[r, 1] * j_inv[1, c] + m_x[r, 2] * j_inv[2, c]
    for r in range(3):
        h_d[r] = j_inv[0, r] * mb[0] + j_inv[1, r] * mb[1] + j_inv[2, r] * mb[2]
        for c in range(3):
            m_d[r, c] = j_inv[0, r] * tmp[0, c] + j_inv[1, r] * tmp[1, c] + j_inv[2, r] * tmp[2, c]
    return _OK


@njit(cache=True)
def drive_torques_kernel(m_d, h_d, theta1_ddot, out):
    """tau = M_d theta1_ddot + h_d (3,), N m, into ``out`` (:meth:`RigidModel.torques`; the compiled CTC law)."""
    for r in range(3):
        out[r] = (m_d[r, 0] * theta1_ddot[0] + m_d[r, 1] * theta1_ddot[1] + m_d[r, 2] * theta1_ddot[2]) + h_d[r]


@njit(cache=True)
def _drive_dynamics_batch(geo, lengths, limits, kd, n_chain, m_platform, gravity, theta1s, theta1_dots, start,
                          theta, a_inv, q, v, mass, force, m_x, h_x, vps, w, m_ds, h_ds, ps, status):
    """:func:`drive_dynamics_kernel` for every row k, each from the platform centre ``start``; ps[k]: the
    platform centres, status[k]: each sample's status."""
    for k in range(theta1s.shape[0]):
        ps[k] = start
        status[k] = drive_dynamics_kernel(geo, lengths, limits, kd, n_chain, m_platform, gravity, theta1s[k],
                                          theta1_dots[k], ps[k], theta, a_inv, q, v, mass, force, m_x, h_x, vps, w,
                                          m_ds[k], h_ds[k])


@njit(cache=True)
def _task_dynamics_batch(geo, lengths, kd, n_chain, m_platform, gravity, thetas, a_invs, ps, p_dots, q, v, mass,
                         force, vps, w, m_xs, h_xs):
    """:func:`_task_terms` for every row k (joint angles and A_i^-1 given)."""
    for k in range(ps.shape[0]):
        _task_terms(geo, lengths, kd, n_chain, m_platform, gravity, thetas[k], a_invs[k], ps[k], p_dots[k], q, v,
                    mass, force, m_xs[k], h_xs[k], vps, w)


def _inv3(a: np.ndarray) -> np.ndarray:
    """Inverses of a stack of 3x3 matrices (..., 3, 3) by the adjugate (Cramer's rule)."""
    c0 = np.cross(a[..., 1, :], a[..., 2, :])
    c1 = np.cross(a[..., 2, :], a[..., 0, :])
    c2 = np.cross(a[..., 0, :], a[..., 1, :])
    det = np.einsum("...k,...k->...", a[..., 0, :], c0)
    return np.stack((c0, c1, c2), axis=-1) / det[..., None, None]


class RigidModel:
    """The rigid robot's dynamics in task (P) and drive (theta_1) coordinates.

    This is the nominal model that model-based controllers use (paper Eq. 12: M_0, C_0, G_0). In drive
    coordinates tau = M_d(theta_1) theta_1_ddot + h_d(theta_1, theta_1_dot), computed by one compiled call
    (:func:`drive_dynamics_kernel`) into buffers the model keeps; the last state is cached, so a controller
    asking for M_d and tau at one instant pays once.

    Parameters
    ----------
    config : RobotConfig
        Its masses are the controller's knowledge (nominal parameters, payload if known).
    kinematics : Kinematics, optional
        The rigid mechanism's kinematics of ``config``'s geometry (the nominal robot differs from the true one
        in its masses only, so a run passes its one :class:`~flexrobot.kinematics.Kinematics`); default: built
        from ``config``.

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> model = RigidModel(default_config())
    >>> theta = Kinematics(default_config()).inverse([0.1, 0.0, -0.7])[:, 0]
    >>> tau = model.torques(theta, np.zeros(3), np.zeros(3))      # N m: holding the robot against gravity
    >>> bool(np.allclose(model.torques_batch(theta[None], np.zeros((1, 3)), np.zeros((1, 3)))[0], tau))
    True
    """

    def __init__(self, config, kinematics=None):
        self.config = config
        self.kin = Kinematics(config) if kinematics is None else kinematics
        self.model = RobotModel.from_config(config, rigid=True)
        model, chains = self.model, self.kin.chains
        self._geo = np.ascontiguousarray([[c.u, c.t, c.z, c.base_point, c.platform_point] for c in chains], dtype=float)
        self._lengths = np.array([chains[0].l1_m, chains[0].l2_m, chains[0].l3_m])
        self._limits = np.array([config.limits.min_elbow_sine, config.limits.min_driven_cosine])
        nk, n = 12, model.n_coordinates
        self._kd = tuple(model.kernel_data) + (np.zeros(nk), np.zeros((nk, 0)), np.zeros(1))
        self._consts = (model.n_chain, float(model.platform.mass_kg), np.asarray(model.gravity, dtype=float))
        # buffers: theta, A_i^-1, q, v, M, F, M_x, h_x, the velocity products, scratch
        self._buffers = (np.zeros((3, 3)), np.zeros((3, 3, 3)), np.zeros(n), np.zeros(n), np.zeros((n, n)),
                         np.zeros(n), np.zeros((3, 3)), np.zeros(3), np.zeros((3, 3)), np.zeros((_SCRATCH_ROWS, 3)))
        self._p = np.array(FK_START_M)  # the last platform centre: the next forward kinematics' start
        self._state_key = None

    # -- drive coordinates (what a joint-space controller sees) -----------------------------------
    def drive_dynamics(self, theta1, theta1_dot):
        """M_d (3x3, kg m^2) and h_d (3,, N m) with tau = M_d theta1_ddot + h_d.

        From J_d^T tau = M_x P_ddot + h_x and theta1_ddot = J_d P_ddot - b (b_i: the drive row of
        A_i^-1 A_i_dot theta_dot_i): M_d = J_d^-T M_x J_d^-1, h_d = J_d^-T (M_x J_d^-1 b + h_x).

        Parameters
        ----------
        theta1 : array_like (3,)
            Drive angles (rad).
        theta1_dot : array_like (3,)
            Drive rates (rad/s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> m_d, h_d = model.drive_dynamics(theta1, np.zeros(3))
        >>> m_d.diagonal().round(3), h_d.round(2)   # kg m^2; N m
        (array([0.657, 0.701, 0.701]), array([-14.14, -11.25, -11.25]))
        """
        theta1 = np.array(theta1, dtype=float)  # writable and C-contiguous: one kernel signature (sensors._vector)
        theta1_dot = np.array(theta1_dot, dtype=float)
        key = (theta1.tobytes(), theta1_dot.tobytes())
        if key == self._state_key:
            return self._state_value
        m_d, h_d = np.empty((3, 3)), np.empty(3)
        status = drive_dynamics_kernel(self._geo, self._lengths, self._limits, self._kd, *self._consts, theta1,
                                       theta1_dot, self._p, *self._buffers, m_d, h_d)
        if status:
            self._p[:] = FK_START_M
            self._refuse(theta1)
        self._state_key, self._state_value = key, (m_d, h_d)
        return m_d, h_d

    def compiled(self) -> tuple:
        """The arguments of :func:`drive_dynamics_kernel` but the drive state, in its order, then the outputs
        M_d, h_d: the model's own buffers and last platform centre (the compiled closed loop's CTC warm-starts
        from it, as :meth:`drive_dynamics` does). After using them, :meth:`forget` the cached state.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> len(RigidModel(default_config()).compiled())
        20
        """
        return (self._geo, self._lengths, self._limits, self._kd, *self._consts, self._p, *self._buffers,
                np.zeros((3, 3)), np.zeros(3))

    def forget(self) -> None:
        """Drop the cached last state (its buffers were used elsewhere, :meth:`compiled`).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> RigidModel(default_config()).forget()
        """
        self._state_key = None

    def restart(self) -> None:
        """Start the next forward kinematics from the workspace centre again, as a new model does (a controller's
        reset: a run does not depend on where the previous one ended), and drop the cached state.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> _ = model.torques(model.kin.inverse(np.array([0.1, 0.0, -0.7]))[:, 0], np.zeros(3), np.zeros(3))
        >>> model.restart()
        >>> model.compiled()[7]   # the next start (m)
        array([ 0. ,  0. , -0.7])
        """
        self._p[:] = FK_START_M
        self._state_key = None

    def refuse(self, theta1):
        """After a failed forward kinematics at ``theta1`` in the compiled loop: restart the next one from the
        workspace centre and raise the WorkspaceError of :meth:`drive_dynamics`.

        Parameters
        ----------
        theta1 : array_like (3,)
            The measured drive angles (rad).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> try:
        ...     RigidModel(default_config()).refuse(np.array([3.0, 3.0, 3.0]))
        ... except WorkspaceError as err:
        ...     print(type(err).__name__)
        WorkspaceError
        """
        self._p[:] = FK_START_M
        self._state_key = None
        self._refuse(np.asarray(theta1, dtype=float))

    def _refuse(self, theta1):
        """Raise the WorkspaceError that the Python kinematics give for drive angles ``theta1``."""
        p = self.kin.platform_position(theta1)
        self.kin.inverse(p, check=False)
        raise WorkspaceError(f"forward kinematics did not converge for theta_1 = {theta1} rad")

    def mass_matrix(self, theta1) -> np.ndarray:
        """Reduced inertia in drive coordinates M_d (kg m^2), the M_0 of the paper's Eq. 12.

        Parameters
        ----------
        theta1 : array_like (3,)
            Drive angles (rad).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> model.mass_matrix(theta1).round(4)
        array([[ 0.6571, -0.0832, -0.0832],
               [-0.0832,  0.7007, -0.1212],
               [-0.0832, -0.1212,  0.7007]])
        """
        theta1 = np.asarray(theta1, dtype=float)
        if self._state_key is not None and self._state_key[0] == theta1.tobytes():
            return self._state_value[0]
        return self.drive_dynamics(theta1, np.zeros(3))[0]

    def torques(self, theta1, theta1_dot, theta1_ddot) -> np.ndarray:
        """Drive torques (N m) tau = M_d theta1_ddot + h_d (paper Eq. 12's tau_0 along a desired motion).

        Parameters
        ----------
        theta1, theta1_dot, theta1_ddot : array_like (3,)
            Drive angles (rad), rates (rad/s), accelerations (rad/s^2).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> model.torques(theta1, np.zeros(3), np.ones(3)).round(2)
        array([-13.65, -10.76, -10.76])
        """
        m_d, h_d = self.drive_dynamics(theta1, theta1_dot)
        tau = np.empty(3)
        drive_torques_kernel(m_d, h_d, np.array(theta1_ddot, dtype=float), tau)
        return tau

    def drive_dynamics_batch(self, theta1, theta1_dot):
        """:meth:`drive_dynamics` for N samples.

        Parameters
        ----------
        theta1 : array_like (N, 3)
            Drive angles (rad).
        theta1_dot : array_like (N, 3)
            Drive rates (rad/s).

        Returns
        -------
        m_d : ndarray (N, 3, 3)
            Reduced inertias (kg m^2).
        h_d : ndarray (N, 3)
            Gravity and velocity torques (N m).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> m_d, h_d = model.drive_dynamics_batch(theta1[None], np.zeros((1, 3)))
        >>> m_d.shape, h_d.round(2)
        ((1, 3, 3), array([[-14.14, -11.25, -11.25]]))
        """
        m_d, h_d, _ = self._drive_batch(theta1, theta1_dot)
        return m_d, h_d

    def _drive_batch(self, theta1, theta1_dot):
        theta1 = np.ascontiguousarray(theta1, dtype=float).reshape(-1, 3)
        theta1_dot = np.ascontiguousarray(theta1_dot, dtype=float).reshape(-1, 3)
        n = len(theta1)
        m_d, h_d, p, status = np.empty((n, 3, 3)), np.empty((n, 3)), np.empty((n, 3)), np.zeros(n, dtype=np.int64)
        _drive_dynamics_batch(self._geo, self._lengths, self._limits, self._kd, *self._consts, theta1, theta1_dot,
                              np.array(FK_START_M), *self._buffers, m_d, h_d, p, status)
        if status.any():
            self._refuse(theta1[int(np.argmax(status != 0))])
        return m_d, h_d, p

    def torques_batch(self, theta1, theta1_dot, theta1_ddot) -> np.ndarray:
        """:meth:`torques` for N samples.

        Parameters
        ----------
        theta1, theta1_dot, theta1_ddot : array_like (N, 3)
            Drive angles (rad), rates (rad/s), accelerations (rad/s^2).

        Returns
        -------
        ndarray (N, 3)
            Drive torques (N m).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> model.torques_batch(theta1[None], np.zeros((1, 3)), np.ones((1, 3))).round(2)
        array([[-13.65, -10.76, -10.76]])
        """
        m_d, h_d = self.drive_dynamics_batch(theta1, theta1_dot)
        return (m_d @ np.asarray(theta1_ddot, dtype=float).reshape(-1, 3, 1))[..., 0] + h_d

    def mass_matrix_batch(self, theta1) -> np.ndarray:
        """:meth:`mass_matrix` for N drive-angle triples.

        Parameters
        ----------
        theta1 : array_like (N, 3)
            Drive angles (rad).

        Returns
        -------
        ndarray (N, 3, 3)
            M_d (kg m^2).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> bool(np.allclose(model.mass_matrix_batch(theta1[None])[0], model.mass_matrix(theta1)))
        True
        """
        theta1 = np.asarray(theta1, dtype=float).reshape(-1, 3)
        return self.drive_dynamics_batch(theta1, np.zeros_like(theta1))[0]

    def platform_positions(self, theta1) -> np.ndarray:
        """Forward kinematics for N drive-angle triples: Newton on the closure in the compiled kernel (as
        :meth:`Kinematics.platform_position`).

        Parameters
        ----------
        theta1 : array_like (N, 3)
            Drive angles (rad).

        Returns
        -------
        ndarray (N, 3)
            Platform centres (m).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> model.platform_positions(theta1[None]).round(6) + 0.0
        array([[ 0.1,  0. , -0.7]])
        """
        theta1 = np.asarray(theta1, dtype=float).reshape(-1, 3)
        return self._drive_batch(theta1, np.zeros_like(theta1))[2]

    # -- task coordinates -------------------------------------------------------------------------
    def task_dynamics_batch(self, p, p_dot):
        """M_x (N, 3, 3, kg), h_x (N, 3, N) with J_d^T tau = M_x P_ddot + h_x, and J_d (N, 3, 3, rad/m), for N
        platform states; reach and conditioning checked (WorkspaceError names a point).

        Parameters
        ----------
        p : array_like (N, 3)
            Platform centres (m).
        p_dot : array_like (N, 3)
            Their velocities (m/s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> m_x, h_x, j_d = model.task_dynamics_batch([[0.1, 0.0, -0.7]], np.zeros((1, 3)))
        >>> m_x.shape, h_x[0].round(1)   # at rest h_x is the weight (N)
        ((1, 3, 3), array([-5.5,  0. , 77.1]))
        """
        p = np.ascontiguousarray(p, dtype=float).reshape(-1, 3)
        p_dot = np.ascontiguousarray(p_dot, dtype=float).reshape(-1, 3)
        theta = np.stack([self.kin.chain_ik(c, p) for c in self.kin.chains], axis=1)
        self.kin._check_conditioning(p, theta)
        a_inv = np.ascontiguousarray(np.stack([_inv3(c.tip_jacobian(theta[:, i])) for i, c in enumerate(self.kin.chains)],
                                              axis=1))
        n = len(p)
        m_x, h_x = np.empty((n, 3, 3)), np.empty((n, 3))
        b = self._buffers
        _task_dynamics_batch(self._geo, self._lengths, self._kd, *self._consts, np.ascontiguousarray(theta), a_inv, p,
                             p_dot, b[2], b[3], b[4], b[5], b[8], b[9], m_x, h_x)
        return m_x, h_x, a_inv[:, :, 0, :]

    def task_dynamics(self, p, p_dot):
        """M_x (3x3, kg) and h_x (3,, N) with J_d^T tau = M_x P_ddot + h_x; also returns J_d (rad/m).

        Parameters
        ----------
        p : array_like (3,)
            Platform centre (m).
        p_dot : array_like (3,)
            Its velocity (m/s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> m_x, h_x, j_d = model.task_dynamics(p, np.zeros(3))
        >>> bool(np.allclose(m_x, m_x.T)), h_x.round(1)   # at rest h_x is the weight (N)
        (True, array([-5.5,  0. , 77.1]))
        """
        m_x, h_x, j_d = self.task_dynamics_batch(p, p_dot)
        return m_x[0], h_x[0], j_d[0]

    def torques_task_batch(self, p, p_dot, p_ddot) -> np.ndarray:
        """:meth:`torques_task` for N platform states (conditioning checked).

        Parameters
        ----------
        p, p_dot, p_ddot : array_like (N, 3)
            Platform centres (m), velocities (m/s), accelerations (m/s^2).

        Returns
        -------
        ndarray (N, 3)
            Drive torques (N m).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> model.torques_task_batch(np.tile(p, (2, 1)), np.zeros((2, 3)), np.zeros((2, 3))).round(2)
        array([[-14.14, -11.25, -11.25],
               [-14.14, -11.25, -11.25]])
        """
        m_x, h_x, j_d = self.task_dynamics_batch(p, p_dot)
        p_ddot = np.asarray(p_ddot, dtype=float).reshape(-1, 3)
        return (_inv3(np.swapaxes(j_d, 1, 2)) @ ((m_x @ p_ddot[..., None])[..., 0] + h_x)[..., None])[..., 0]

    def torques_task(self, p, p_dot, p_ddot) -> np.ndarray:
        """Drive torques (N m) for a platform state.

        Parameters
        ----------
        p, p_dot, p_ddot : array_like (3,)
            Platform centre (m), velocity (m/s), acceleration (m/s^2).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> model.torques_task(p, np.zeros(3), np.zeros(3)).round(2)
        array([-14.14, -11.25, -11.25])
        """
        return self.torques_task_batch(p, p_dot, p_ddot)[0]

    def feedforward(self, trajectory, times_s) -> np.ndarray:
        """tau_0 (n x 3, N m) along a trajectory (paper Eq. 12), computed in advance.

        Parameters
        ----------
        trajectory : Trajectory
            The desired platform centre P_d(t).
        times_s : array_like (n,)
            Times (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> model = RigidModel(default_config())
        >>> p = np.array([0.1, 0.0, -0.7])
        >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
        >>> from flexrobot.trajectories import paper_circle
        >>> model.feedforward(paper_circle(), [0.0, 0.5]).round(2)   # N m
        array([[-13.6 , -11.57, -11.57],
               [-13.03, -12.92, -10.79]])
        """
        return self.torques_task_batch(*trajectory.states(np.asarray(times_s, dtype=float).reshape(-1)))
