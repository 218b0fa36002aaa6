"""Inverse dynamics of the rigid robot by virtual work (the feedforward tau_0 of paper Eq. 12).

With R_P = I the rigid robot has the three platform coordinates P as independent coordinates. Each chain's
joint rates follow from theta_dot_i = A_i^-1 P_dot, A_i = dB_i/dtheta_i (:mod:`flexrobot.kinematics`), and
its accelerations from A_i theta_ddot_i = P_ddot - A_i_dot theta_dot_i. The principle of virtual work with
delta theta_i = A_i^-1 delta P and delta theta_1 = J_d delta P (J_d = d theta_1 / dP) gives

    J_d^T tau = sum_i A_i^-T (M_i theta_ddot_i - F_i) + m_P (P_ddot - g)  =  M_x P_ddot + h_x

with M_i, F_i the chain's mass matrix and forces in its joint coordinates (:class:`~flexrobot.system.RobotModel`,
rigid). No constraint multipliers are involved, so comparing these torques with the prescribed-drive
multipliers of :mod:`flexrobot.dynamics` checks the constrained formulation independently.

Every quantity has a batch form for N samples at once (``*_batch``: arrays with a leading N, the same
numbers as the per-sample methods): the chains' joint-space terms come from one compiled loop over the
model's kernel (:meth:`RobotModel.mass_matrices_and_forces`), the kinematics and the virtual-work mapping
from broadcast numpy (forward kinematics: Newton on all samples together).
"""

from __future__ import annotations

import numpy as np

from .errors import WorkspaceError
from .kinematics import Kinematics
from .system import RobotModel


def _inv3(a: np.ndarray) -> np.ndarray:
    """Inverses of a stack of 3x3 matrices (..., 3, 3) by the adjugate (Cramer's rule): for the batches'
    many small matrices, much faster than LAPACK's per-matrix call."""
    c0 = np.cross(a[..., 1, :], a[..., 2, :])
    c1 = np.cross(a[..., 2, :], a[..., 0, :])
    c2 = np.cross(a[..., 0, :], a[..., 1, :])
    det = np.einsum("...k,...k->...", a[..., 0, :], c0)
    return np.stack((c0, c1, c2), axis=-1) / det[..., None, None]


class RigidModel:
    """The rigid robot's dynamics in task (P) and drive (theta_1) coordinates.

    This is the nominal model that model-based controllers use (paper Eq. 12: M_0, C_0, G_0). In drive
    coordinates tau = M_d(theta_1) theta_1_ddot + h_d(theta_1, theta_1_dot); the last configuration and
    state are cached, so a controller asking for M_d and tau at one instant pays once.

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
        >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> model = RigidModel(default_config())
    >>> p = np.array([0.1, 0.0, -0.7])
    >>> theta1 = model.kin.inverse(p)[:, 0]   # the drive angles there (rad)
    >>> model.torques(theta1, np.zeros(3), np.zeros(3)).round(2)   # holding the rigid robot at rest (N m)
    array([-14.14, -11.25, -11.25])
    """

    def __init__(self, config, kinematics=None):
        self.config = config
        self.kin = Kinematics(config) if kinematics is None else kinematics
        self.model = RobotModel.from_config(config, rigid=True)
        self._p_guess = None
        self._config_key = None
        self._state_key = None

    def _chain_terms(self, theta, a_inv, p, p_dot):
        """M_x, h_x from the chains' joint-space equations mapped by virtual work."""
        model = self.model
        theta_dot = np.einsum("ijk,k->ij", a_inv, p_dot)
        q = model.rigid_coordinates(theta, p)
        v = model.rigid_coordinates(theta_dot, p_dot)
        mass, force = model.mass_matrix_and_forces(q, v)
        m_x = model.platform.mass_kg * np.eye(3)
        h_x = -model.platform.mass_kg * model.gravity
        nc = model.n_chain
        vps = []
        for i, chain in enumerate(self.kin.chains):
            s = slice(i * nc, i * nc + 3)
            m_i, f_i = mass[s, s], force[s]
            vp = chain.tip_velocity_product(theta[i], theta_dot[i])
            vps.append(vp)
            m_x += a_inv[i].T @ m_i @ a_inv[i]
            h_x += a_inv[i].T @ (-m_i @ (a_inv[i] @ vp) - f_i)
        return m_x, h_x, theta_dot, vps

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
        p = np.asarray(p, dtype=float)
        theta = self.kin.inverse(p)
        a_inv = self.kin.chain_jacobians(theta)
        m_x, h_x, _, _ = self._chain_terms(theta, a_inv, p, np.asarray(p_dot, dtype=float))
        return m_x, h_x, a_inv[:, 0, :]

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
        m_x, h_x, j_d = self.task_dynamics(p, p_dot)
        return np.linalg.solve(j_d.T, m_x @ np.asarray(p_ddot, dtype=float) + h_x)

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
        states = [trajectory.state(t) for t in times_s]
        p, p_dot, p_ddot = (np.array([st[j] for st in states], dtype=float).reshape(-1, 3) for j in range(3))
        return self.torques_task_batch(p, p_dot, p_ddot)

    # -- batches of samples ----------------------------------------------------------------------
    def _chain_terms_batch(self, theta, a_inv, p, p_dot):
        """:meth:`_chain_terms` for N samples: theta (N, 3, 3), a_inv (N, 3, 3, 3), p, p_dot (N, 3)."""
        model = self.model
        nc = model.n_chain
        theta_dot = np.einsum("nijk,nk->nij", a_inv, p_dot)
        q, v = np.zeros((len(p), model.n_coordinates)), np.zeros((len(p), model.n_coordinates))
        for i in range(3):
            q[:, i * nc:i * nc + 3], v[:, i * nc:i * nc + 3] = theta[:, i], theta_dot[:, i]
        q[:, model.platform_slice], v[:, model.platform_slice] = p, p_dot
        mass, force = model.mass_matrices_and_forces(q, v)
        m_x = np.broadcast_to(model.platform.mass_kg * np.eye(3), (len(p), 3, 3)).copy()
        h_x = np.broadcast_to(-model.platform.mass_kg * model.gravity, (len(p), 3)).copy()
        vps = np.empty_like(theta)
        for i, chain in enumerate(self.kin.chains):
            s = slice(i * nc, i * nc + 3)
            m_i, f_i, a_i = mass[:, s, s], force[:, s], a_inv[:, i]
            vps[:, i] = chain.tip_velocity_product(theta[:, i], theta_dot[:, i])
            a_t = np.swapaxes(a_i, 1, 2)
            m_x += a_t @ m_i @ a_i
            h_x += (a_t @ (-(m_i @ (a_i @ vps[:, i, :, None])) - f_i[..., None]))[..., 0]
        return m_x, h_x, theta_dot, vps

    def _joint_angles_batch(self, p):
        """theta (N, 3, 3) and A_i^-1 (N, 3, 3, 3) for platform centres p (N, 3), reach checked."""
        theta = np.stack([self.kin.chain_ik(c, p) for c in self.kin.chains], axis=1)
        a_inv = np.stack([_inv3(c.tip_jacobian(theta[:, i])) for i, c in enumerate(self.kin.chains)], axis=1)
        return theta, a_inv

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
        p, p_dot, p_ddot = (np.asarray(x, dtype=float).reshape(-1, 3) for x in (p, p_dot, p_ddot))
        theta, a_inv = self._joint_angles_batch(p)
        self.kin._check_conditioning(p, theta)
        m_x, h_x, _, _ = self._chain_terms_batch(theta, a_inv, p, p_dot)
        j_d_t = np.swapaxes(a_inv[:, :, 0, :], 1, 2)
        return (_inv3(j_d_t) @ ((m_x @ p_ddot[..., None])[..., 0] + h_x)[..., None])[..., 0]

    def platform_positions(self, theta1, tol_m: float = 1e-13, max_iter: int = 50) -> np.ndarray:
        """Forward kinematics for N drive-angle triples: Newton on the closure, all samples together (as
        :meth:`Kinematics.platform_position`, from its default guess).

        Parameters
        ----------
        theta1 : array_like (N, 3)
            Drive angles (rad).
        tol_m : float
            Newton tolerance on the platform centre (m).
        max_iter : int
            Newton iterations before a WorkspaceError.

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
        p = np.tile([0.0, 0.0, -0.7], (len(theta1), 1))
        for _ in range(max_iter):
            theta, a_inv = self._joint_angles_batch(p)
            step = (_inv3(a_inv[:, :, 0, :]) @ (theta[:, :, 0] - theta1)[..., None])[..., 0]
            p = p - step
            if np.max(np.linalg.norm(step, axis=1), initial=0.0) < tol_m:
                return p
        raise WorkspaceError(f"forward kinematics did not converge for {len(theta1)} drive-angle samples")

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
        theta1 = np.asarray(theta1, dtype=float).reshape(-1, 3)
        theta1_dot = np.asarray(theta1_dot, dtype=float).reshape(-1, 3)
        p = self.platform_positions(theta1)
        theta, a_inv = self._joint_angles_batch(p)
        j_inv = _inv3(a_inv[:, :, 0, :])
        p_dot = (j_inv @ theta1_dot[..., None])[..., 0]
        m_x, h_x, _, vps = self._chain_terms_batch(theta, a_inv, p, p_dot)
        b = np.einsum("nik,nik->ni", a_inv[:, :, 0, :], vps)
        j_inv_t = np.swapaxes(j_inv, 1, 2)
        m_d = j_inv_t @ m_x @ j_inv
        h_d = (j_inv_t @ ((m_x @ (j_inv @ b[..., None]))[..., 0] + h_x)[..., None])[..., 0]
        return m_d, h_d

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
        theta1 = np.asarray(theta1, dtype=float)
        theta1_dot = np.asarray(theta1_dot, dtype=float)
        key = (theta1.tobytes(), theta1_dot.tobytes())
        if key == self._state_key:
            return self._state_value
        p, theta, a_inv, j_inv = self._configuration(theta1)
        p_dot = j_inv @ theta1_dot
        m_x, h_x, theta_dot, vps = self._chain_terms(theta, a_inv, p, p_dot)
        b = np.array([a_inv[i, 0] @ vps[i] for i in range(3)])
        m_d = j_inv.T @ m_x @ j_inv
        h_d = j_inv.T @ (m_x @ (j_inv @ b) + h_x)
        self._state_key, self._state_value = key, (m_d, h_d)
        return m_d, h_d

    def _configuration(self, theta1):
        """Platform centre (forward kinematics), joint angles, A_i^-1 and J_d^-1 for drive angles (cached)."""
        key = theta1.tobytes()
        if key != self._config_key:
            p = self.kin.platform_position(theta1, guess=self._p_guess)
            self._p_guess = p
            theta = self.kin.inverse(p, check=False)
            a_inv = self.kin.chain_jacobians(theta)
            self._config_key, self._config_value = key, (p, theta, a_inv, np.linalg.inv(a_inv[:, 0, :]))
        return self._config_value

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
        return m_d @ np.asarray(theta1_ddot, dtype=float) + h_d
