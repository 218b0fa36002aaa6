"""Forward dynamics of the robot: static equilibrium, consistent initial state, time integration.

Two ways to drive the robot (issue 2):

* prescribed drives (the paper's "inverse dynamics by setting the drive", SPEC section 3a): three
  rheonomic constraints theta_i1 - theta_i1,d(t) = 0 are added; their multipliers are the drive torques
  (tau_i = -lambda_i, since the constraint force on theta_i1 is -lambda_i and must equal the motor's);
* given drive torques tau(t) (the plant of the closed loop): the drives are free and tau enters F.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, NamedTuple

import numpy as np
from numba import njit

from .envelope import Envelope
from .errors import SimulationError
from .chain import chains_from_config
from .integrators import IntegratorState, kkt_matrix
from .kinematics import Kinematics
from .results import STATES_EVERY_S, Results
from .sensors import Measurement, strain_output
from .stepper import Stepper, constraint_errors
from .system import RobotModel, strain_energy_kernel


class ConstrainedSystem:
    """A :class:`RobotModel` with optional prescribed drives, in the form the integrator needs.

    Parameters
    ----------
    model : RobotModel
        The robot's equations.
    drive : callable or None
        ``drive(t) -> (theta1, theta1_dot, theta1_ddot)`` (rad, rad/s, rad/s^2; 3 each) for prescribed drives,
        e.g. a :class:`DriveTable`; None = free drives (the torques enter F).

    Examples
    --------
        >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.kinematics import Kinematics
    >>> model = RobotModel.from_config(default_config())
    >>> p0 = np.array([0.1, 0.0, -0.7])
    >>> theta = Kinematics(default_config()).inverse(p0)
    >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
    >>> q0 = model.rigid_coordinates(theta, p0)
    >>> held.n, held.n_constraints   # the closure's 12 rows and the three drives'
    (87, 15)
    """

    def __init__(self, model: RobotModel, drive=None):
        self.model = model
        self.drive = drive
        self.n = model.n_coordinates
        self.tangent_k, self.tangent_c = model.tangent_stiffness_damping()
        self._tangent_k_q = self.tangent_k.copy()
        self._tangent_axial_N = np.full((3, model.axial_force_elements), np.nan)
        self._drive_rows = np.zeros((3, self.n))
        self._drive_rows[np.arange(3), model.drive_indices] = 1.0
        self._data = model.workspace(extra_rows=0 if drive is None else 3)
        if drive is not None:
            self._data.phi_q[model.n_closure:] = self._drive_rows

    def tangent_stiffness(self, q, t=None):
        """K_t(q) for the Newton iteration matrix, refreshed when the links' axial forces have changed
        (:meth:`RobotModel.refresh_tangent_stiffness`; a buffer that later calls overwrite). Without geometric
        stiffening it is the constant ``tangent_k``.

        Parameters
        ----------
        q : array_like (n,)
            Coordinates.
        t : float, optional
            Time (s); unused (the stiffness does not depend on it).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> model = RobotModel.from_config(default_config())
        >>> p0 = np.array([0.1, 0.0, -0.7])
        >>> theta = Kinematics(default_config()).inverse(p0)
        >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
        >>> q0 = model.rigid_coordinates(theta, p0)
        >>> held.tangent_stiffness(q0).shape
        (87, 87)
        """
        if not self.model.geometric_stiffening:
            return self.tangent_k
        self.model.refresh_tangent_stiffness(q, self._tangent_k_q, self._tangent_axial_N)
        return self._tangent_k_q

    @property
    def n_constraints(self) -> int:
        """Constraint rows: the closure's, plus three with prescribed drives.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> model = RobotModel.from_config(default_config())
        >>> p0 = np.array([0.1, 0.0, -0.7])
        >>> theta = Kinematics(default_config()).inverse(p0)
        >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
        >>> q0 = model.rigid_coordinates(theta, p0)
        >>> held.n_constraints, ConstrainedSystem(model).n_constraints
        (15, 12)
        """
        return self.model.n_closure + (3 if self.drive is not None else 0)

    def evaluate(self, q, v, t, tau=None):
        """M, F, Phi, Phi_q in one pass (preallocated buffers, overwritten by the next call).

        Parameters
        ----------
        q, v : array_like (n,)
            Coordinates and their rates.
        t : float
            Time (s), for the prescribed drives.
        tau : array_like (3,), optional
            Drive torques (N m) in F; None: 0.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> model = RobotModel.from_config(default_config())
        >>> p0 = np.array([0.1, 0.0, -0.7])
        >>> theta = Kinematics(default_config()).inverse(p0)
        >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
        >>> q0 = model.rigid_coordinates(theta, p0)
        >>> mass, force, phi, phi_q = held.evaluate(q0, np.zeros(87), 0.0)
        >>> phi.shape, bool(np.abs(phi).max() < 1e-12)   # the rigid IK meets the closure and the drives
        ((15,), True)
        """
        data = self.model.evaluate(q, v, tau, self._data)
        if self.drive is not None:
            data.phi[self.model.n_closure:] = q[self.model.drive_indices] - self.drive(t)[0]
        return data.mass, data.force, data.phi, data.phi_q

    def residual_parts(self, q, v, t, tau=None):
        """M(q) and F(q, q_dot) + B tau (:meth:`RobotModel.mass_matrix_and_forces`).

        Parameters
        ----------
        q, v : array_like (n,)
            Coordinates and their rates.
        t : float
            Time (s); unused (the forces do not depend on it).
        tau : array_like (3,), optional
            Drive torques (N m); None: 0.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> model = RobotModel.from_config(default_config())
        >>> p0 = np.array([0.1, 0.0, -0.7])
        >>> theta = Kinematics(default_config()).inverse(p0)
        >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
        >>> q0 = model.rigid_coordinates(theta, p0)
        >>> mass, force = held.residual_parts(q0, np.zeros(87), 0.0)
        >>> mass.shape, force.shape
        ((87, 87), (87,))
        """
        return self.model.mass_matrix_and_forces(q, v, tau)

    def constraints(self, q, t):
        """Phi(q, t): the closure and, with prescribed drives, theta_i1 - theta_i1,d(t) (rad).

        Parameters
        ----------
        q : array_like (n,)
            Coordinates.
        t : float
            Time (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> model = RobotModel.from_config(default_config())
        >>> p0 = np.array([0.1, 0.0, -0.7])
        >>> theta = Kinematics(default_config()).inverse(p0)
        >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
        >>> q0 = model.rigid_coordinates(theta, p0)
        >>> held.constraints(q0, 0.0).shape
        (15,)
        """
        phi = self.model.constraints(q)
        if self.drive is None:
            return phi
        return np.concatenate((phi, q[self.model.drive_indices] - self.drive(t)[0]))

    def constraint_jacobian(self, q, t):
        """Phi_q (n_constraints x n): the closure's Jacobian and the drives' unit rows.

        Parameters
        ----------
        q : array_like (n,)
            Coordinates.
        t : float
            Time (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> model = RobotModel.from_config(default_config())
        >>> p0 = np.array([0.1, 0.0, -0.7])
        >>> theta = Kinematics(default_config()).inverse(p0)
        >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
        >>> q0 = model.rigid_coordinates(theta, p0)
        >>> jac = held.constraint_jacobian(q0, 0.0)
        >>> jac.shape, jac[12:, model.drive_indices].tolist()
        ((15, 87), [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
        """
        jac = self.model.constraint_jacobian(q)
        if self.drive is None:
            return jac
        return np.vstack((jac, self._drive_rows))

    def constraint_time_derivative(self, t):
        """Phi_t (for the velocity constraint Phi_q q_dot + Phi_t = 0): minus the drives' rates (rad/s).

        Parameters
        ----------
        t : float
            Time (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> model = RobotModel.from_config(default_config())
        >>> p0 = np.array([0.1, 0.0, -0.7])
        >>> theta = Kinematics(default_config()).inverse(p0)
        >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
        >>> q0 = model.rigid_coordinates(theta, p0)
        >>> held.constraint_time_derivative(0.0)[-3:]   # held drives: at rest
        array([-0., -0., -0.])
        """
        out = np.zeros(self.n_constraints)
        if self.drive is not None:
            out[-3:] = -self.drive(t)[1]
        return out

    def constraint_acceleration_rhs(self, q, v, t, eps: float = 1e-6):
        """gamma with Phi_q q_ddot = gamma: -(Phi_q q_dot)_q q_dot - Phi_tt (central difference along q_dot).

        Parameters
        ----------
        q, v : array_like (n,)
            Coordinates and their rates.
        t : float
            Time (s).
        eps : float
            Length of the central-difference step along q_dot (in q's units).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> model = RobotModel.from_config(default_config())
        >>> p0 = np.array([0.1, 0.0, -0.7])
        >>> theta = Kinematics(default_config()).inverse(p0)
        >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
        >>> q0 = model.rigid_coordinates(theta, p0)
        >>> float(np.abs(held.constraint_acceleration_rhs(q0, np.zeros(87), 0.0)).max())   # at rest
        0.0
        """
        speed = np.linalg.norm(v)
        out = np.zeros(self.n_constraints)
        if speed > 0.0:
            hstep = eps / speed
            jp = self.constraint_jacobian(q + hstep * v, t)
            jm = self.constraint_jacobian(q - hstep * v, t)
            out -= (jp - jm) @ v / (2.0 * hstep)
        if self.drive is not None:
            out[-3:] += self.drive(t)[2]
        return out

    def drive_torques(self, lam) -> np.ndarray:
        """Drive torques (N m) from the multipliers of the prescribed drives: tau_i = -lambda_i.

        Parameters
        ----------
        lam : array_like (..., n_constraints)
            Multipliers (the last three: the drives').

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> model = RobotModel.from_config(default_config())
        >>> p0 = np.array([0.1, 0.0, -0.7])
        >>> theta = Kinematics(default_config()).inverse(p0)
        >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
        >>> q0 = model.rigid_coordinates(theta, p0)
        >>> held.drive_torques(np.arange(15.0))
        array([-12., -13., -14.])
        """
        return -lam[-3:]


def static_equilibrium(system: ConstrainedSystem, q0, t0: float = 0.0, tol: float = 1e-12, max_iter: int = 100):
    """Static equilibrium near ``q0`` with the drives held: F(q, 0) = Phi_q^T lambda, Phi(q, t0) = 0.

    Newton iteration with the constant matrix [K_t, Phi_q^T; Phi_q, 0] (K_t: the links' elastic stiffness;
    the small geometric and gravity stiffness is left out, so convergence is linear and fast). Where that
    iteration does not converge (soft links, e.g. a dense material at the link's given mass: the left-out load
    stiffness, d(Phi_q^T lambda - F)/dq, is then no longer small against K_t), the equilibrium is found again from ``q0`` by full Newton, with that
    tangent by central differences (:func:`residual_stiffness`).

    Parameters
    ----------
    system : ConstrainedSystem
        With its drives held (prescribed).
    q0 : array_like (n,)
        Start (e.g. the rigid IK's coordinates).
    t0 : float
        Time (s) of the drives' angles.
    tol : float
        Convergence: the largest change of q in a step (m, rad).
    max_iter : int
        Newton steps before a SimulationError.

    Returns
    -------
    q : ndarray (n,)
    lam : ndarray (n_constraints,)
        The drive torques that hold the robot are ``system.drive_torques(lam)``.

    Examples
    --------
        >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.kinematics import Kinematics
    >>> model = RobotModel.from_config(default_config())
    >>> p0 = np.array([0.1, 0.0, -0.7])
    >>> theta = Kinematics(default_config()).inverse(p0)
    >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
    >>> q0 = model.rigid_coordinates(theta, p0)
    >>> q, lam = static_equilibrium(held, q0)
    >>> held.drive_torques(lam).round(1)   # N m
    array([-14.1, -11.3, -11.3])
    >>> round(float(np.abs(model.tip_deflection(q)).max()) * 1e3, 2)   # the links' sag (mm)
    0.12
    """
    if system.drive is None:
        raise ValueError("static_equilibrium needs a system whose drives are held (prescribed drives)")
    q, lam, why = _static_newton(system, q0, t0, tol, max_iter, full_tangent=False)
    if why:
        q, lam, why = _static_newton(system, q0, t0, tol, max_iter, full_tangent=True)
    if why:
        raise SimulationError(f"static equilibrium did not converge at t = {t0} s ({why})")
    return q, lam


#: the constant-matrix iteration of :func:`static_equilibrium` is taken as diverging when a step grows past this
#: multiple of its first one
_STATIC_DIVERGENCE = 1e3


def _static_newton(system: ConstrainedSystem, q0, t0: float, tol: float, max_iter: int, full_tangent: bool):
    """The iteration of :func:`static_equilibrium`: (q, lambda, None), or (None, None, why it stopped).

    With ``full_tangent`` the upper block is the residual's tangent at each iterate (full Newton,
    :func:`residual_stiffness`), else the constant elastic K_t."""
    n, m = system.n, system.n_constraints
    q = np.array(q0, dtype=float)
    lam = np.zeros(m)
    zero = np.zeros(n)
    kkt = np.empty((n + m, n + m))
    first = None
    for _ in range(max_iter):
        _, force = system.residual_parts(q, zero, t0)
        phi_q = system.constraint_jacobian(q, t0)
        res = np.concatenate((phi_q.T @ lam - force, system.constraints(q, t0)))
        upper = residual_stiffness(system, q, lam, t0) if full_tangent else system.tangent_k
        try:
            step = np.linalg.solve(kkt_matrix(upper, phi_q, out=kkt), -res)
        except np.linalg.LinAlgError:
            return None, None, "singular iteration matrix"
        size = np.max(np.abs(step[:n]))
        if not np.isfinite(size):
            return None, None, "non-finite step"
        first = size if first is None else first
        if size > _STATIC_DIVERGENCE * max(first, tol):
            return None, None, f"diverging: step {size:.3g} after a first step of {first:.3g}"
        q += step[:n]
        lam += step[n:]
        if size < tol:
            return q, lam, None
    return None, None, f"{max_iter} iterations, last step {size:.3g}"


def residual_stiffness(system: ConstrainedSystem, q, lam, t: float = 0.0, eps: float = 1e-7) -> np.ndarray:
    """K_t = d(Phi_q^T lambda - F)/dq at rest (v = 0), by central differences (N/m, N m/rad).

    The whole tangent of the static residual: the elastic stiffness, the geometric and gravity (load)
    stiffness and the joints' d(Phi_q^T lambda)/dq.

    Parameters
    ----------
    system : ConstrainedSystem
        The system.
    q : array_like (n,)
        Coordinates.
    lam : array_like (n_constraints,)
        Multipliers.
    t : float
        Time (s).
    eps : float
        Central-difference step (in q's units).

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.kinematics import Kinematics
    >>> model = RobotModel.from_config(default_config())
    >>> p0 = np.array([0.1, 0.0, -0.7])
    >>> theta = Kinematics(default_config()).inverse(p0)
    >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
    >>> q, lam = static_equilibrium(held, model.rigid_coordinates(theta, p0))
    >>> k = residual_stiffness(held, q, lam)
    >>> k.shape   # what the elastic K_t leaves out is small against it (the unloaded link's weight)
    (87, 87)
    >>> bool(np.abs(k - held.tangent_k).max() < 1e-3 * np.abs(held.tangent_k).max())
    True
    """
    n = system.n
    zero = np.zeros(n)
    q = np.asarray(q, dtype=float)

    def g(qq):
        _, force = system.residual_parts(qq, zero, t)
        return system.constraint_jacobian(qq, t).T @ lam - force

    k = np.zeros((n, n))
    dq = np.zeros(n)
    for j in range(n):
        dq[j] = eps
        k[:, j] = (g(q + dq) - g(q - dq)) / (2 * eps)
        dq[j] = 0.0
    return k


class DriveTable:
    """Drive angles, rates and accelerations (rad, rad/s, rad/s^2) from the rigid IK of a trajectory,
    tabulated on the time grid t_k = k h (checks the trajectory against the workspace first).

    The one table of prescribed drives: our prescribed-drive runs and the Exudyn engine's read it. Called at
    a time off the grid it evaluates the IK there.

    Parameters
    ----------
    kinematics : Kinematics
        The rigid mechanism.
    trajectory : Trajectory
        The desired platform centre P_d(t).
    step_s : float
        Grid step h (s).
    t_end_s : float
        End of the table (s).

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import smooth_circle
    >>> drives = DriveTable(Kinematics(default_config()), smooth_circle(), 1e-3, 0.01)
    >>> drives.table.shape   # t_k x (angle, rate, acceleration) x drive
    (11, 3, 3)
    >>> bool((drives(0.0)[1] == 0.0).all())   # the smooth circle starts at rest (rad/s)
    True
    """

    def __init__(self, kinematics: Kinematics, trajectory, step_s: float, t_end_s: float):
        self.kin, self.trajectory, self.h = kinematics, trajectory, step_s
        _, (p, p_dot, p_ddot), th = kinematics.check_trajectory(trajectory, t_end_s, step_s)
        thd, thdd = kinematics._rates(th, p_dot, p_ddot)
        self.table = np.stack((th[:, :, 0], thd[:, :, 0], thdd[:, :, 0]), axis=1)
        #: the platform centre P_d(t_k) (m), (n, 3)
        self.platform_m = p

    def _evaluate(self, t):
        th, thd, thdd = self.kin.joint_trajectory(*self.trajectory.state(t))
        return np.array([th[:, 0], thd[:, 0], thdd[:, 0]])

    def grid_index(self, t):
        """k if ``t`` is the grid's t_k = k h (to 1e-9 relative), else None.

        Parameters
        ----------
        t : float
            Time (s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import smooth_circle
        >>> drives = DriveTable(Kinematics(default_config()), smooth_circle(), 1e-3, 0.01)
        >>> drives.grid_index(0.004), drives.grid_index(0.0045), drives.grid_index(0.02)
        (4, None, None)
        """
        k = int(round(t / self.h))
        if 0 <= k < len(self.table) and abs(t - k * self.h) < 1e-9 * max(1.0, abs(t)):
            return k
        return None

    def __call__(self, t):
        k = self.grid_index(t)
        return self._evaluate(t) if k is None else self.table[k]


def consistent_state(system: ConstrainedSystem, q, v_guess, t, tau=None):
    """Project ``v_guess`` onto the velocity constraints (mass metric) and solve for q_ddot and lambda.

    Both are solves with the KKT matrix [M, Phi_q^T; Phi_q, 0] (:func:`flexrobot.integrators.kkt_matrix`).

    Parameters
    ----------
    system : ConstrainedSystem
        The system.
    q : array_like (n,)
        Coordinates (meeting the constraints).
    v_guess : array_like (n,)
        Velocity to project.
    t : float
        Time (s).
    tau : array_like (3,), optional
        Drive torques (N m); None: 0.

    Returns
    -------
    v, acc : ndarray (n,)
    lam : ndarray (n_constraints,)

    Examples
    --------
        >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.kinematics import Kinematics
    >>> model = RobotModel.from_config(default_config())
    >>> p0 = np.array([0.1, 0.0, -0.7])
    >>> theta = Kinematics(default_config()).inverse(p0)
    >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
    >>> q0 = model.rigid_coordinates(theta, p0)
    >>> q, _ = static_equilibrium(held, q0)
    >>> v, acc, lam = consistent_state(held, q, np.ones(87), 0.0)
    >>> bool(np.abs(held.constraint_jacobian(q, 0.0) @ v).max() < 1e-9)   # Phi_q v = 0
    True
    """
    mass, force = system.residual_parts(q, v_guess, t, tau)
    phi_q = system.constraint_jacobian(q, t)
    n = system.n
    kkt = kkt_matrix(mass, phi_q)
    rhs = np.concatenate((np.zeros(n), -system.constraint_time_derivative(t) - phi_q @ v_guess))
    v = v_guess + np.linalg.solve(kkt, rhs)[:n]
    mass, force = system.residual_parts(q, v, t, tau)
    rhs = np.concatenate((force, system.constraint_acceleration_rhs(q, v, t)))
    sol = np.linalg.solve(kkt, rhs)
    return v, sol[:n], sol[n:]


@dataclass
class RunOptions:
    """Numerical settings of a run.

    Every step's Newton iteration meets the closure to 10 x ``newton_tol`` (m, rad) or the run stops with a
    SimulationError, so the constraint error cannot grow unnoticed.

    Attributes
    ----------
    step_s : float
        Time step h (s).
    rho_inf : float
        Spectral radius at infinity of the generalized-alpha method, in [0, 1].
    output_every : int
        Record every this many steps.
    progress : bool
        A progress bar over the steps.
    newton_tol : float
        Newton tolerance (m, rad).
    newton_max_iter : int
        Newton iterations per step before the step fails.

    Examples
    --------
    >>> RunOptions(step_s=5e-4).rho_inf
    0.8
    """

    step_s: float = 1e-3
    rho_inf: float = 0.8
    output_every: int = 1
    progress: bool = False
    newton_tol: float = 1e-10
    newton_max_iter: int = 30


def _rigid_state(kin: Kinematics, model: RobotModel, trajectory, t):
    p, pd, pdd = trajectory.state(t)
    theta, theta_dot, _ = kin.joint_trajectory(p, pd, pdd)
    q = model.rigid_coordinates(theta, p)
    v = model.rigid_coordinates(theta_dot, pd)
    return q, v


class PrescribedDriveRun:
    """Integrate the robot with its drives following the rigid IK of ``trajectory``.

    Parameters
    ----------
    config : RobotConfig
        The robot.
    trajectory : Trajectory
        The desired platform centre P_d(t).
    t_end_s : float
        End time (s).
    rigid : bool
        Rigid driven links.
    options : RunOptions
        Numerical settings (default :class:`RunOptions`).

    Examples
    --------
        >>> from flexrobot.config import default_config
    >>> from flexrobot.trajectories import smooth_circle
    >>> run = PrescribedDriveRun(default_config(), smooth_circle(), 0.005)
    >>> res = run.run()
    >>> res.t_s, res.tau_Nm[0].round(1)   # s; N m, holding the robot at the circle's start
    (array([0.   , 0.001, 0.002, 0.003, 0.004, 0.005]), array([-14.1, -11.3, -11.3]))
    """

    def __init__(self, config, trajectory, t_end_s: float, rigid: bool = False, options: RunOptions | None = None):
        self.config = config
        self.trajectory = trajectory
        self.t_end_s = float(t_end_s)
        self.options = options or RunOptions()
        self.kin = Kinematics(config)
        self.model = RobotModel.from_config(config, rigid=rigid)
        self.drive = DriveTable(self.kin, trajectory, self.options.step_s, self.t_end_s)
        self.system = ConstrainedSystem(self.model, self.drive)

    def initial_state(self, t0: float = 0.0) -> IntegratorState:
        """Static equilibrium at the trajectory's point at ``t0`` (with its elastic sag), velocity projected.

        Parameters
        ----------
        t0 : float
            Time (s) on the trajectory.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.trajectories import smooth_circle
        >>> run = PrescribedDriveRun(default_config(), smooth_circle(), 0.005)
        >>> state = run.initial_state()
        >>> state.t, run.system.drive_torques(state.lam).round(1)   # s; N m
        (0.0, array([-14.1, -11.3, -11.3]))
        """
        q, v = _rigid_state(self.kin, self.model, self.trajectory, t0)
        q, _ = static_equilibrium(self.system, q, t0)
        v, acc, lam = consistent_state(self.system, q, v, t0)
        return IntegratorState(t=t0, q=q, v=v, acc=acc, a=acc.copy(), lam=lam)

    def run(self) -> Results:
        """Integrate to ``t_end_s``; on divergence raise SimulationError with the results so far.

        The steps run in compiled code (:class:`~flexrobot.stepper.Stepper`), the first step alone and then
        ``CHECK_EVERY`` steps per call; after each call the state is checked against the envelope (:meth:`Envelope.check_model`) and a
        pending SIGINT / SIGTERM stops the run (status "interrupted"). q and lambda are logged by the compiled
        loop and the outputs (torques, constraint error, tip deflections) derived from them after the run.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.trajectories import smooth_circle
        >>> run = PrescribedDriveRun(default_config(), smooth_circle(), 0.005)
        >>> res = run.run()
        >>> res.info["status"], bool(res.extra["constraint_error_m"].max() < 1e-9)
        ('ok', True)
        """
        opts = self.options
        wall0 = time.perf_counter()
        stepper = Stepper(self.model, opts.step_s, rho_inf=opts.rho_inf, tol=opts.newton_tol,
                          max_iter=opts.newton_max_iter, drive_angles=self.drive.table[:, 0, :])
        state = stepper.state_arrays(self.initial_state(0.0))
        n_steps = int(round(self.t_end_s / opts.step_s))
        every = max(1, int(opts.output_every))
        n_out = 1 + n_steps // every
        log_q, log_lam = np.empty((n_out, stepper.n)), np.empty((n_out, stepper.m))
        log_q[0], log_lam[0] = state.q, state.lam
        envelope = Envelope(self.config.envelope, every=1)  # one call per chunk of CHECK_EVERY steps
        bar = _progress(n_steps, opts.progress, "dynamics")
        status, done, checking = "ok", 0, False
        try:
            while done < n_steps:
                k = min(1 if done == 0 else self.CHECK_EVERY, n_steps - done)  # checks after steps 1, 11, 21, ...
                stepper.advance(state, k, every=every, log=(log_q[1:], log_lam[1:]))
                done += k
                checking = True
                envelope.check_model(state.t, self.model, state.q, self.system.drive_torques(state.lam),
                                     self.trajectory)
                checking = False
                bar.update(k)
        except SimulationError as err:  # also Interrupted: the results so far go with it
            done = int(round(state.t / opts.step_s)) - (1 if checking else 0)  # the checked step is not kept
            status = f"{err.status}: {err}"
            rows = 1 + min(stepper.logged, done // every)
            err.partial = self._results(log_q[:rows], log_lam[:rows], every, self._info(stepper, wall0, done, status))
            raise
        finally:
            bar.close()
        return self._results(log_q, log_lam, every, self._info(stepper, wall0, n_steps, status))

    #: steps per compiled call: the envelope is checked, a pending signal seen, the progress bar moved after each
    CHECK_EVERY = 10

    def _results(self, q, lam, every, info) -> Results:
        model = self.model
        t = self.options.step_s * every * np.arange(len(q))
        cerr = np.empty(len(q))
        constraint_errors(model.kernel_data[:12], np.ascontiguousarray(q), cerr)
        extra = {"constraint_error_m": cerr}
        chains = chains_from_config(model.config)
        if len(q):
            extra.update(elastic_outputs(model, chains, q))
        pd = self.drive.platform_m[:every * len(q):every]
        return Results(t, self.system.drive_torques(lam.T).T.reshape(-1, 3), q[:, model.platform_slice].copy(), pd,
                       info=info, extra=extra, states=reduced_states(model, t, q), config_toml=model.config.to_toml())

    def _info(self, stepper, wall0, steps, status):
        return {
            "engine": "flexrobot",
            "mode": "prescribed-drives",
            "config": self.config.name,
            "trajectory": getattr(self.trajectory, "name", "custom"),
            "load_factor": self.config.payload.load_factor,
            "rigid": self.model.rigid,
            "elements": None if self.model.rigid else self.config.fem.elements,
            "modes": None if self.model.rigid else self.config.fem.modes,
            "geometric_stiffening": self.model.geometric_stiffening,
            "step_s": stepper.h,
            "rho_inf": stepper.p.rho_inf,
            "steps": int(steps),
            "newton_iterations": stepper.iterations,
            "factorizations": stepper.factorizations,
            "wall_s": time.perf_counter() - wall0,
            "status": status,
        }


#: Names (unit suffixes) of :func:`elastic_outputs`, in the order of :func:`elastic_outputs_kernel`'s columns.
ELASTIC_OUTPUTS = tuple([name for i in (1, 2, 3) for name in
                         (f"tip_deflection{i}_m", *(f"tip_deflection{i}_{axis}_m" for axis in "xyz"))]
                        + [f"platform_alpha{j}_rad" for j in (1, 2, 3)])


@njit(cache=True)
def elastic_outputs_kernel(qs, tip_disp, n_chain, axes, rotation_start, out):
    """The columns of :data:`ELASTIC_OUTPUTS` (N, 15) for coordinates ``qs`` (N, n): per chain the norm and the
    global components of the driven link's tip deflection, then the platform's Cardan angles (see
    :func:`elastic_outputs`). tip_disp (3, n_e): the tip displacement per elastic coordinate; axes (3, 3, 3):
    per chain u_i, t_i, z."""
    ne = tip_disp.shape[1]
    for k in range(qs.shape[0]):
        q = qs[k]
        for i in range(3):
            o = i * n_chain
            lx, ly, lz = 0.0, 0.0, 0.0
            for c in range(ne):
                lx += tip_disp[0, c] * q[o + 3 + c]
                ly += tip_disp[1, c] * q[o + 3 + c]
                lz += tip_disp[2, c] * q[o + 3 + c]
            beta, th3 = q[o] + q[o + 1], q[o + 2]
            cb, sb, c3, s3 = np.cos(beta), np.sin(beta), np.cos(th3), np.sin(th3)
            out[k, 4 * i] = np.sqrt(lx * lx + ly * ly + lz * lz)
            for j in range(3):  # the chain's frame, as Chain.directions / driven_frame: d, e2 x d, e2
                u, t, z = axes[i, 0], axes[i, 1], axes[i, 2]
                e2_j = cb * u[j] - sb * z[j]
                d_j = c3 * (-sb * u[j] - cb * z[j]) + s3 * t[j]
                j1, j2 = (j + 1) % 3, (j + 2) % 3
                e2_1, e2_2 = cb * u[j1] - sb * z[j1], cb * u[j2] - sb * z[j2]
                d_1 = c3 * (-sb * u[j1] - cb * z[j1]) + s3 * t[j1]
                d_2 = c3 * (-sb * u[j2] - cb * z[j2]) + s3 * t[j2]
                out[k, 4 * i + 1 + j] = lx * d_j + ly * (e2_1 * d_2 - e2_2 * d_1) + lz * e2_j
        for j in range(3):
            out[k, 12 + j] = q[rotation_start + j]


class CompiledPlant(NamedTuple):
    """A plant for the compiled closed loop (:meth:`RobotPlant.compiled`).

    Parameters
    ----------
    step : tuple
        :meth:`~flexrobot.stepper.Stepper.kernel_arguments` of the plant's state (advanced in place).
    steps_per_period : int
        Integrator steps per control period.
    step_s : float
        The integrator step h (s).
    n_coordinates : int
        Length of q (a snapshot).
    measure : tuple
        :func:`plant_measure_kernel`'s arguments after q, v: drive indices, the platform's first index, the
        strain rows (n_strain, n).
    outputs : tuple
        :func:`plant_outputs_kernel`'s arguments after q.
    output_names : tuple of str
        The columns :func:`plant_outputs_kernel` writes (:meth:`RobotPlant.outputs`' keys, in order).
    finish : callable
        ``finish(k_first, status)`` after the compiled steps, the last call's from grid step ``k_first`` (None:
        no call): the plant's time at its last converged step; SimulationError naming the time if a step failed.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> compiled = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7])).compiled(1e-3)
    >>> compiled.steps_per_period, compiled.n_coordinates, len(compiled.output_names)
    (1, 87, 16)
    """

    step: tuple
    steps_per_period: int
    step_s: float
    n_coordinates: int
    measure: tuple
    outputs: tuple
    output_names: tuple
    finish: Callable


def plant_measurement(model, strain_rows, state: IntegratorState) -> Measurement:
    """The true :class:`~flexrobot.sensors.Measurement` of a torque-driven plant of ``model`` in ``state``
    (:meth:`RobotPlant.measure`): drive angles and rates, the platform centre and its velocity, the root strains.

    Parameters
    ----------
    model : RobotModel
        The plant's equations.
    strain_rows : ndarray (n_strain, n) or None
        :func:`~flexrobot.sensors.strain_output` of the model (None: no strain gauges, a rigid model).
    state : IntegratorState
        The plant's state.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> model = RobotModel.from_config(default_config(), rigid=True)
    >>> q = np.zeros(model.n_coordinates)
    >>> q[model.platform_slice] = [0.1, 0.0, -0.7]
    >>> state = IntegratorState(t=0.5, q=q, v=np.zeros_like(q), acc=q, a=q, lam=np.zeros(12))
    >>> m = plant_measurement(model, None, state)
    >>> m.t_s, m.platform_m, m.strain
    (0.5, array([ 0.1,  0. , -0.7]), None)
    """
    rows = np.zeros((0, model.n_coordinates)) if strain_rows is None else np.ascontiguousarray(strain_rows, dtype=float)
    out = np.empty(12 + rows.shape[0])  # the compiled loop's kernel: the same numbers on both loops
    plant_measure_kernel(np.ascontiguousarray(state.q, dtype=float), np.ascontiguousarray(state.v, dtype=float),
                         np.asarray(model.drive_indices, dtype=np.int64), int(model.platform_slice.start), rows, out)
    return Measurement(t_s=state.t, theta1_rad=out[0:3], theta1_dot_rad_s=out[3:6], platform_m=out[6:9],
                       platform_dot_m_s=out[9:12], strain=None if strain_rows is None else out[12:])


@njit(cache=True)
def plant_measure_kernel(q, v, drive_index, platform_start, strain_rows, out):
    """:meth:`RobotPlant.measure` into ``out``: theta_1 (3), theta_1_dot (3), P (3), P_dot (3), the root strains
    C q (n_strain)."""
    for i in range(3):
        out[i], out[3 + i] = q[drive_index[i]], v[drive_index[i]]
        out[6 + i], out[9 + i] = q[platform_start + i], v[platform_start + i]
    for r in range(strain_rows.shape[0]):
        acc = 0.0
        for j in range(strain_rows.shape[1]):
            acc += strain_rows[r, j] * q[j]
        out[12 + r] = acc


@njit(cache=True)
def plant_outputs_kernel(q, args, row):
    """:meth:`RobotPlant.outputs` into ``row``: the columns of :data:`ELASTIC_OUTPUTS`, then the strain energy (J)."""
    tip_disp, n_chain, axes, rotation_start, starts, n_elastic, stiffness, rows, nonzeros, parameters, geometric = args
    elastic_outputs_kernel(q.reshape((1, q.shape[0])), tip_disp, n_chain, axes, rotation_start,
                           row[:len(ELASTIC_OUTPUTS)].reshape((1, len(ELASTIC_OUTPUTS))))
    row[len(ELASTIC_OUTPUTS)] = strain_energy_kernel(q, starts, n_elastic, stiffness, rows, nonzeros, parameters,
                                                     geometric)


def elastic_outputs(model, chains, q) -> dict:
    """The per-sample outputs of the elastic motion at coordinates ``q``: each driven link's tip deflection,
    its norm ``tip_deflection{i}_m`` and its components along the global axes ``tip_deflection{i}_{x,y,z}_m``
    (m, the floating-frame displacement rotated by the link's frame, :meth:`Chain.driven_frame`), and the
    platform's Cardan angles ``platform_alpha{1,2,3}_rad`` (rad; the small rotations of Eq. 8's Delta P, zero
    for the rigid IK).

    Parameters
    ----------
    model : RobotModel
        The robot's equations.
    chains : list of Chain
        :func:`~flexrobot.chain.chains_from_config` of the model's robot (or its ``Kinematics.chains``).
    q : array_like (n,) or (N, n)
        Coordinates; for (N, n) every value is an array (N,).

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.chain import chains_from_config
    >>> from flexrobot.config import default_config
    >>> model = RobotModel.from_config(default_config())
    >>> out = elastic_outputs(model, chains_from_config(default_config()), np.zeros(87))
    >>> out["tip_deflection1_m"], out["platform_alpha3_rad"]   # undeformed
    (0.0, 0.0)
    """
    qs = np.ascontiguousarray(q, dtype=float)
    out = np.empty((len(qs) if qs.ndim == 2 else 1, len(ELASTIC_OUTPUTS)))
    elastic_outputs_kernel(qs.reshape(-1, model.n_coordinates), _tip_disp(model), model.n_chain, _axes(chains),
                           model.rotation_slice.start, out)
    if qs.ndim == 2:
        return {key: out[:, j].copy() for j, key in enumerate(ELASTIC_OUTPUTS)}
    return dict(zip(ELASTIC_OUTPUTS, out[0].tolist()))


def _tip_disp(model) -> np.ndarray:
    return np.ascontiguousarray(model.link.tip_disp if model.n_elastic else np.zeros((3, 0)), dtype=float)


def _axes(chains) -> np.ndarray:
    return np.ascontiguousarray([[c.u, c.t, c.z] for c in chains], dtype=float)


def reduced_states(model, t_s, q) -> dict:
    """``Results.states``: the samples of (t_s, q) every :data:`~flexrobot.results.STATES_EVERY_S`.

    Parameters
    ----------
    model : RobotModel
        The robot's equations (rigid or not).
    t_s : ndarray (N,)
        Times (s), evenly spaced.
    q : ndarray (N, n)
        Coordinates at those times.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> model = RobotModel.from_config(default_config(), rigid=True)
    >>> t = 1e-3 * np.arange(101)
    >>> reduced_states(model, t, np.zeros((101, 15)))["t_s"][:3]   # s
    array([0.  , 0.01, 0.02])
    """
    if len(t_s) < 2:
        return {"t_s": t_s, "q": q, "rigid": model.rigid}
    every = max(1, int(round(STATES_EVERY_S / (t_s[1] - t_s[0]))))
    return {"t_s": t_s[::every], "q": q[::every], "rigid": model.rigid}


class _NoBar:
    def update(self, n):
        pass

    def close(self):
        pass


def _progress(total, enabled, desc):
    if not enabled:
        return _NoBar()
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit="step", leave=False)


def linearized_modes(system: ConstrainedSystem, q, lam, t: float = 0.0, eps: float = 1e-7):
    """Natural frequencies (Hz) of the constrained system linearised about an equilibrium (q, lambda).

    K_t = d(Phi_q^T lambda - F)/dq (:func:`residual_stiffness`), restricted with M to the null space of Phi_q
    (the motions the joints and drives allow).

    Parameters
    ----------
    system : ConstrainedSystem
        The system (drives held: the modes of the robot with locked drives).
    q : array_like (n,)
        The equilibrium's coordinates.
    lam : array_like (n_constraints,)
        Its multipliers.
    t : float
        Time (s).
    eps : float
        Central-difference step (in q's units).

    Examples
    --------
        >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.kinematics import Kinematics
    >>> model = RobotModel.from_config(default_config())
    >>> p0 = np.array([0.1, 0.0, -0.7])
    >>> theta = Kinematics(default_config()).inverse(p0)
    >>> held = ConstrainedSystem(model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
    >>> q0 = model.rigid_coordinates(theta, p0)
    >>> q, lam = static_equilibrium(held, q0)
    >>> round(float(linearized_modes(held, q, lam)[0]))   # Hz, the first mode (SPEC section 4: ~43 Hz)
    43
    """
    import scipy.linalg as sla

    k = residual_stiffness(system, q, lam, t, eps)
    mass, _ = system.residual_parts(q, np.zeros(system.n), t)
    z = sla.null_space(system.constraint_jacobian(q, t))
    kz = z.T @ k @ z
    w2 = sla.eigh(0.5 * (kz + kz.T), z.T @ mass @ z, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None)) / (2 * np.pi)


class RobotPlant:
    """The robot driven by drive torques: the plant of a closed loop (drives free, tau an input).

    It starts at rest in the static equilibrium at ``p0`` (the elastic sag under gravity and payload
    already there, SPEC section 5), and is advanced with torques held constant over each call
    (zero-order hold) or given as a function of time. :meth:`measure` returns what sensors can see. It
    implements :class:`flexrobot.simulation.Plant`.

    Parameters
    ----------
    config : RobotConfig
        The true robot (payload, friction, damping included).
    p0 : array (3,)
        Initial platform centre (m).
    rigid : bool
        Rigid driven links.
    options : RunOptions
        Numerical settings (default :class:`RunOptions`).
    kinematics : Kinematics, optional
        The rigid mechanism's kinematics of ``config``'s geometry (a :class:`~flexrobot.runs.Run` passes its
        own, built once for the plant, the nominal model and the reference); default: built from ``config``.

    Examples
    --------
        >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
    >>> plant.advance(0.002, plant.holding_torques)
    >>> plant.t, plant.measure().platform_m.round(4) + 0.0   # s; m
    (0.002, array([ 0.1,  0. , -0.7]))
    """

    def __init__(self, config, p0, rigid: bool = False, options: RunOptions | None = None, kinematics=None):
        self.config = config
        self.options = options or RunOptions()
        self.kin = Kinematics(config) if kinematics is None else kinematics
        self.model = RobotModel.from_config(config, rigid=rigid)
        self.chains = self.kin.chains
        self.system = ConstrainedSystem(self.model)
        self._strain_rows = strain_output(self.model) if self.model.n_elastic else None
        self._tip_disp, self._axes = _tip_disp(self.model), _axes(self.chains)
        self._outputs = np.empty((1, len(ELASTIC_OUTPUTS)))
        self._rest = None  # (p0, q, v, acc, lambda, holding torques) of the last equilibrium
        self.reset(p0)

    def reset(self, p0_m) -> None:
        """Start again at rest in the static equilibrium at a platform centre, t = 0.

        Parameters
        ----------
        p0_m : array_like (3,)
            Platform centre (m).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> plant.reset(np.array([0.0, 0.0, -0.7]))
        >>> plant.t, plant.holding_torques.round(1)   # s; N m
        (0.0, array([-12.4, -12.4, -12.4]))
        """
        p0 = np.asarray(p0_m, dtype=float)
        key = p0.tobytes()
        if self._rest is None or self._rest[0] != key:  # the equilibrium at a new point (else the last one again)
            theta = self.kin.inverse(p0)
            held = ConstrainedSystem(self.model, lambda t: np.array([theta[:, 0], np.zeros(3), np.zeros(3)]))
            q, lam = static_equilibrium(held, self.model.rigid_coordinates(theta, p0))
            holding = held.drive_torques(lam)
            zero = np.zeros(self.model.n_coordinates)
            v, acc, lam = consistent_state(self.system, q, zero, 0.0, holding)
            for a in (q, v, acc, lam, holding):
                a.setflags(write=False)
            self._rest = (key, q, v, acc, lam, holding)
        _, q, v, acc, lam, holding = self._rest
        self.holding_torques = holding.copy()
        self.stepper = Stepper(self.model, self.options.step_s, rho_inf=self.options.rho_inf,
                               tol=self.options.newton_tol, max_iter=self.options.newton_max_iter)
        self.state = self.stepper.state_arrays(IntegratorState(t=0.0, q=q, v=v, acc=acc, a=acc, lam=lam))

    @property
    def t(self) -> float:
        """Current time (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> plant.t
        0.0
        """
        return self.state.t

    def advance(self, t_end_s: float, tau) -> None:
        """Integrate to ``t_end_s`` with the given drive torques.

        Parameters
        ----------
        t_end_s : float
            Where to stop (s), on the step grid.
        tau : array_like (3,) or callable
            Drive torques (N m): held over the interval, or ``tau(t)`` evaluated at each step's end t_k + h
            (before the compiled steps run).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> plant.advance(0.003, lambda t: plant.holding_torques)
        >>> plant.t
        0.003
        """
        h = self.stepper.h
        n = max(int(round((t_end_s - self.state.t) / h)), 0)
        if callable(tau):
            tau = np.array([tau(self.state.t + (k + 1) * h) for k in range(n)], dtype=float).reshape(n, 3)
        self.stepper.advance(self.state, n, tau)

    def measure(self) -> Measurement:
        """Drive encoders, the platform centre and the links' root strain gauges, true values (the sensors add
        noise).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> m = plant.measure()
        >>> m.t_s, m.platform_m.round(4) + 0.0, m.strain.shape   # s; m; two bending strains per driven link
        (0.0, array([ 0.1,  0. , -0.7]), (6,))
        """
        return plant_measurement(self.model, self._strain_rows, self.state)

    def outputs(self) -> dict:
        """What the results log besides the measurement: tip deflections (m), the platform's rotation (rad) and the
        links' strain energy (J), see :func:`elastic_outputs`.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> out = plant.outputs()
        >>> round(out["tip_deflection1_m"] * 1e3, 2), out["strain_energy_J"] > 0   # the static sag (mm)
        (0.12, True)
        """
        elastic_outputs_kernel(self.state.q[None], self._tip_disp, self.model.n_chain, self._axes,
                               self.model.rotation_slice.start, self._outputs)
        out = dict(zip(ELASTIC_OUTPUTS, self._outputs[0].tolist()))
        out["strain_energy_J"] = self.model.strain_energy_J(self.state.q)
        return out

    def compiled(self, period_s: float):
        """The plant for the compiled closed loop (:class:`CompiledPlant`), advanced ``period_s`` (s) per control
        period; None if the period is not a whole number of steps or the plant is not at t = 0.

        Parameters
        ----------
        period_s : float
            The control period (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> compiled = plant.compiled(2e-3)
        >>> compiled.steps_per_period, compiled.output_names[-1]
        (2, 'strain_energy_J')
        """
        h = self.stepper.h
        steps = int(round(period_s / h))
        if steps < 1 or abs(steps * h - period_s) > 1e-9 * period_s or self.state.t != 0.0:
            return None
        state, stepper = self.state, self.stepper
        rows = np.zeros((0, self.model.n_coordinates)) if self._strain_rows is None else self._strain_rows
        measure = (self.model.drive_indices.astype(np.int64), int(self.model.platform_slice.start),
                   np.ascontiguousarray(rows, dtype=float))
        outputs = (self._tip_disp, int(self.model.n_chain), self._axes, int(self.model.rotation_slice.start),
                   *self.model.strain_energy_terms)

        def finish(k_first, status):
            if k_first is not None:
                state.t = k_first * h
                stepper.conclude(state, k_first, status)

        return CompiledPlant(stepper.kernel_arguments(state), steps, h, self.model.n_coordinates, measure, outputs,
                             ELASTIC_OUTPUTS + ("strain_energy_J",), finish)

    def snapshot(self) -> np.ndarray:
        """The coordinates q (for drawing the run).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> plant.snapshot().shape
        (87,)
        """
        return self.state.q.copy()

    def description(self) -> dict:
        """The robot, for drawing the run: rigid or not, and its configuration as TOML.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> d = plant.description()
        >>> d["rigid"], d["config_toml"].splitlines()[0]
        (False, 'name = "paper-robot"')
        """
        return {"rigid": self.model.rigid, "config_toml": self.config.to_toml()}

    def energy(self) -> dict:
        """Kinetic, gravitational, strain and total energy (J) of the current state (one kernel pass).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> plant.energy()["kinetic_J"]   # at rest
        0.0
        """
        return self.model.energy(self.state.q, self.state.v)

