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

    This is the nominal model that model-based controllers use (paper Eq. 12: M_0, C_0, G_0).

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

    def task_dynamics(self, p, p_dot):
        """M_x (3x3, kg) and h_x (3,, N) with J_d^T tau = M_x P_ddot + h_x; also returns J_d (rad/m)."""
        p = np.asarray(p, dtype=float)
        p_dot = np.asarray(p_dot, dtype=float)
        kin, model = self.kin, self.model
        theta = kin.inverse(p)
        a_inv = kin.chain_jacobians(theta)
        theta_dot = np.einsum("ijk,k->ij", a_inv, p_dot)
        q = model.rigid_coordinates(theta, p)
        v = model.rigid_coordinates(theta_dot, p_dot)
        mass, force = model.mass_matrix_and_forces(q, v)
        m_x = model.platform.mass_kg * np.eye(3)
        h_x = -model.platform.mass_kg * model.gravity
        nc = model.n_chain
        for i, chain in enumerate(kin.chains):
            s = slice(i * nc, i * nc + 3)
            m_i, f_i = mass[s, s], force[s]
            vp = chain.tip_velocity_product(theta[i], theta_dot[i])
            m_x += a_inv[i].T @ m_i @ a_inv[i]
            h_x += a_inv[i].T @ (-m_i @ (a_inv[i] @ vp) - f_i)
        return m_x, h_x, a_inv[:, 0, :]

    def torques_task(self, p, p_dot, p_ddot) -> np.ndarray:
        """Drive torques (N m) for a platform state (m, m/s, m/s^2)."""
        m_x, h_x, j_d = self.task_dynamics(p, p_dot)
        return np.linalg.solve(j_d.T, m_x @ np.asarray(p_ddot, dtype=float) + h_x)

    def feedforward(self, trajectory, times_s) -> np.ndarray:
        """tau_0 (n x 3, N m) along a trajectory (paper Eq. 12), computed in advance."""
        return np.array([self.torques_task(*trajectory.state(t)) for t in times_s])

    # -- drive coordinates (what a joint-space controller sees) -----------------------------------
    def _task_state(self, theta1, theta1_dot):
        p = self.kin.platform_position(theta1, guess=self._p_guess)
        self._p_guess = p
        j_d = self.kin.drive_jacobian(p)
        return p, np.linalg.solve(j_d, np.asarray(theta1_dot, dtype=float)), j_d

    def mass_matrix(self, theta1) -> np.ndarray:
        """Reduced inertia in drive coordinates M_d = J_d^-T M_x J_d^-1 (kg m^2)."""
        p, _, j_d = self._task_state(theta1, np.zeros(3))
        m_x, _, _ = self.task_dynamics(p, np.zeros(3))
        j_inv = np.linalg.inv(j_d)
        return j_inv.T @ m_x @ j_inv

    def torques(self, theta1, theta1_dot, theta1_ddot) -> np.ndarray:
        """Drive torques (N m) for drive angles, rates and accelerations (rad, rad/s, rad/s^2)."""
        p, p_dot, j_d = self._task_state(theta1, theta1_dot)
        theta = self.kin.inverse(p)
        theta_dot = self.kin.velocities(theta, p_dot)
        # theta1_ddot = J_d P_ddot - b, with b_i the drive row of A_i^-1 (A_i_dot theta_dot_i)
        a_inv = self.kin.chain_jacobians(theta)
        b = np.array([a_inv[i, 0] @ c.tip_velocity_product(theta[i], theta_dot[i])
                      for i, c in enumerate(self.kin.chains)])
        p_ddot = np.linalg.solve(j_d, np.asarray(theta1_ddot, dtype=float) + b)
        return self.torques_task(p, p_dot, p_ddot)
