"""Inverse dynamics of the rigid robot by virtual work (the feedforward tau_0 of paper Eq. 12).

With R_P = I the rigid robot has the three platform coordinates P as independent coordinates. Each chain's
joint rates follow from theta_dot_i = A_i^-1 P_dot, A_i = dB_i/dtheta_i (:mod:`flexrobot.kinematics`), and
its accelerations from A_i theta_ddot_i = P_ddot - A_i_dot theta_dot_i. The principle of virtual work with
delta theta_i = A_i^-1 delta P and delta theta_1 = J_d delta P (J_d = d theta_1 / dP) gives

    J_d^T tau = sum_i A_i^-T (M_i theta_ddot_i - F_i) + m_P (P_ddot - g)  =  M_x P_ddot + h_x

with M_i, F_i the chain's mass matrix and forces in its joint coordinates (:class:`~flexrobot.system.RobotModel`,
rigid). No constraint multipliers are involved, so comparing these torques with the prescribed-drive
multipliers of :mod:`flexrobot.dynamics` checks the constrained formulation independently.
"""

from __future__ import annotations

import numpy as np

from .kinematics import Kinematics
from .system import RobotModel


class RigidModel:
    """The rigid robot's dynamics in task (P) and drive (theta_1) coordinates.

    This is the nominal model that model-based controllers use (paper Eq. 12: M_0, C_0, G_0). In drive
    coordinates tau = M_d(theta_1) theta_1_ddot + h_d(theta_1, theta_1_dot); the last configuration and
    state are cached, so a controller asking for M_d and tau at one instant pays once.

    Parameters
    ----------
    config : RobotConfig
        Its masses are the controller's knowledge (nominal parameters, payload if known).
    """

    def __init__(self, config):
        self.config = config
        self.kin = Kinematics(config)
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
        """M_x (3x3, kg) and h_x (3,, N) with J_d^T tau = M_x P_ddot + h_x; also returns J_d (rad/m)."""
        p = np.asarray(p, dtype=float)
        theta = self.kin.inverse(p)
        a_inv = self.kin.chain_jacobians(theta)
        m_x, h_x, _, _ = self._chain_terms(theta, a_inv, p, np.asarray(p_dot, dtype=float))
        return m_x, h_x, a_inv[:, 0, :]

    def torques_task(self, p, p_dot, p_ddot) -> np.ndarray:
        """Drive torques (N m) for a platform state (m, m/s, m/s^2)."""
        m_x, h_x, j_d = self.task_dynamics(p, p_dot)
        return np.linalg.solve(j_d.T, m_x @ np.asarray(p_ddot, dtype=float) + h_x)

    def feedforward(self, trajectory, times_s) -> np.ndarray:
        """tau_0 (n x 3, N m) along a trajectory (paper Eq. 12), computed in advance."""
        return np.array([self.torques_task(*trajectory.state(t)) for t in times_s])

    # -- drive coordinates (what a joint-space controller sees) -----------------------------------
    def drive_dynamics(self, theta1, theta1_dot):
        """M_d (3x3, kg m^2) and h_d (3,, N m) with tau = M_d theta1_ddot + h_d.

        From J_d^T tau = M_x P_ddot + h_x and theta1_ddot = J_d P_ddot - b (b_i: the drive row of
        A_i^-1 A_i_dot theta_dot_i): M_d = J_d^-T M_x J_d^-1, h_d = J_d^-T (M_x J_d^-1 b + h_x).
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
        """Reduced inertia in drive coordinates M_d (kg m^2)."""
        theta1 = np.asarray(theta1, dtype=float)
        if self._state_key is not None and self._state_key[0] == theta1.tobytes():
            return self._state_value[0]
        return self.drive_dynamics(theta1, np.zeros(3))[0]

    def torques(self, theta1, theta1_dot, theta1_ddot) -> np.ndarray:
        """Drive torques (N m) for drive angles, rates and accelerations (rad, rad/s, rad/s^2)."""
        m_d, h_d = self.drive_dynamics(theta1, theta1_dot)
        return m_d @ np.asarray(theta1_ddot, dtype=float) + h_d
