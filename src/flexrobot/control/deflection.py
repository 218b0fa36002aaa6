"""Quasi-static deflection compensation: drive references that put the flexible robot's platform on P_d.

The rigid inverse kinematics gives drive angles theta_1d(t) that put the *rigid* platform on P_d(t); the
flexible robot driven along them sags by the links' elastic deflection under gravity, the payload and the
motion's inertia forces (a few tenths of a mm at 5x payload). The quasi-static compensation solves, at each
point of the trajectory, the equilibrium of the flexible model with the platform held at P_d and the drive
torques unknown:

    F(q, v_r) - M(q) a_r + B tau - Phi_q(q)^T lambda = 0,    Phi(q) = 0,    q_P - P_d = 0

(n + m + 3 equations in q, lambda, tau: the flexible robot's equations of motion, paper Eq. 10, with the
elastic rates and accelerations set to zero and the rigid coordinates' velocity v_r and acceleration a_r of
the rigid motion: the d'Alembert loads of the rigid motion). Its drive coordinates theta_1c = q_drives are
the compensated drive references; theta_1c - theta_1d is the deflection seen by the encoders. Newton
iteration with the constant matrix [[K_t, Phi_q^T, -B], [Phi_q, 0, 0], [S_P, 0, 0]] (K_t the links' elastic
stiffness, as :func:`flexrobot.dynamics.static_equilibrium`), warm-started from the previous point.

The offsets are solved on a grid (default 25 ms: they change at the trajectory's own frequencies, a few Hz) for the
nominal robot without and with a reference payload, and interpolated by cubic splines in time (giving the
offset's rate and acceleration) and linearly in the payload mass (the deflection is linear in the load to
first order; measured: 1.1 % off at 3x between 0 and 5x, about 1 um at the platform; the grid solution at
both masses is exact), so an online estimate of the
payload moves the references (:class:`CompensatedReference`). The dynamic version (stable inversion of the
non-minimum-phase flexible dynamics) is not implemented: the quasi-static part leaves the vibration to the
damping feedback.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..errors import FlexrobotError, SimulationError
from ..kinematics import Kinematics
from ..system import RobotModel

#: Grid step of the compensation along the trajectory (s).
DEFAULT_GRID_S = 0.025
#: Newton tolerance on the coordinates (m, rad).
DEFAULT_TOL = 1e-11


def platform_held_equilibrium(model: RobotModel, p_m, q0, v_rigid=None, a_rigid=None, tol: float = DEFAULT_TOL,
                              max_iter: int = 100):
    """The quasi-static equilibrium with the platform centre held at ``p_m`` (module docstring).

    Parameters
    ----------
    model : RobotModel
        The flexible robot.
    p_m : (3,) platform centre (m).
    q0 : (n,) starting coordinates (the rigid configuration at ``p_m``, or a neighbouring solution).
    v_rigid, a_rigid : (n,), optional
        Coordinates' velocity and acceleration of the rigid motion (elastic parts zero); zero if None.
    tol : float
        Newton tolerance on the step of q.
    max_iter : int
        Newton steps before a SimulationError.

    Returns
    -------
    q : (n,) coordinates, tau : (3,) drive torques (N m), lambda : (m,) closure multipliers.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.kinematics import Kinematics
    >>> model = RobotModel.from_config(default_config())
    >>> p = np.array([0.1, 0.0, -0.7])
    >>> theta = Kinematics(default_config()).inverse(p)
    >>> q, tau, lam = platform_held_equilibrium(model, p, model.rigid_coordinates(theta, p))
    >>> tau.round(2), q[model.platform_slice]   # N m; the platform stays where it is held (m)
    (array([-14.14, -11.25, -11.25]), array([ 0.1,  0. , -0.7]))
    >>> ((q[model.drive_indices] - theta[:, 0]) * 1e3).round(3)   # the drives' offsets for the sag (mrad)
    array([-0.063, -0.004, -0.004])
    """
    n, nk = model.n_coordinates, model.n_closure
    zero = np.zeros(n)
    v = zero if v_rigid is None else np.asarray(v_rigid, float)
    a = zero if a_rigid is None else np.asarray(a_rigid, float)
    drives = model.drive_indices
    platform = np.arange(n)[model.platform_slice]
    # residual R(q, lambda, tau) = [Phi_q^T lambda - F + M a - B tau;  Phi;  q_P - P] and its Newton matrix
    mat = np.zeros((n + nk + 3, n + nk + 3))
    mat[:n, :n] = model.tangent_stiffness_damping()[0]
    mat[drives, n + nk + np.arange(3)] = -1.0
    mat[n + nk + np.arange(3), platform] = 1.0
    q = np.array(q0, dtype=float)
    lam, tau = np.zeros(nk), np.zeros(3)
    step = np.zeros(1)
    for _ in range(max_iter):
        mass, force = model.mass_matrix_and_forces(q, v)
        phi_q = model.constraint_jacobian(q)
        r1 = phi_q.T @ lam - force + mass @ a
        r1[drives] -= tau
        res = np.concatenate((r1, model.constraints(q), q[platform] - p_m))
        mat[:n, n:n + nk] = phi_q.T
        mat[n:n + nk, :n] = phi_q
        step = np.linalg.solve(mat, -res)
        q += step[:n]
        lam += step[n:n + nk]
        tau += step[n + nk:]
        if not np.all(np.isfinite(step)):
            break
        if np.max(np.abs(step[:n])) < tol:
            return q, tau, lam
    raise SimulationError(f"quasi-static equilibrium at P = {np.round(p_m, 6).tolist()} m did not converge "
                          f"(last step {np.max(np.abs(step)):.3g})")


class DeflectionCompensation:
    """The quasi-static drive offsets theta_1c(t) - theta_1d(t) along a trajectory, for any payload mass.

    Parameters
    ----------
    config : RobotConfig
        The nominal robot (what the controller believes: its masses; its own payload is replaced).
    trajectory : Trajectory
    t_end_s : float
        Length of the compensated part (after it the last offset is held).
    reference_mass_kg : float
        The second payload of the two solves (linear interpolation in the mass, extrapolation beyond); > 0.
    grid_s : float
        Grid step in time (s).
    inertia : bool
        Include the rigid motion's inertia forces (else gravity and payload weight only).

    Attributes
    ----------
    times_s : (N,) grid; offsets_rad : (2, N, 3) the offsets at mass 0 and ``reference_mass_kg``.

    Examples
    --------
    >>> from dataclasses import replace
    >>> from flexrobot.config import default_config
    >>> from flexrobot.trajectories import smooth_circle
    >>> cfg = default_config()
    >>> coarse = replace(cfg, fem=replace(cfg.fem, elements=1))   # one beam element per link: fast
    >>> compensation = DeflectionCompensation(coarse, smooth_circle(), 0.05)
    >>> compensation.times_s   # s
    array([0.   , 0.025, 0.05 , 0.075])
    """

    def __init__(self, config, trajectory, t_end_s: float, reference_mass_kg: float = 54.0,
                 grid_s: float = DEFAULT_GRID_S, inertia: bool = True):
        if not (np.isfinite(reference_mass_kg) and reference_mass_kg > 0):
            raise FlexrobotError(f"deflection compensation: reference mass {reference_mass_kg!r} kg must be > 0")
        if not (np.isfinite(grid_s) and grid_s > 0):
            raise FlexrobotError(f"deflection compensation: grid step {grid_s!r} s must be > 0")
        self.reference_mass_kg = float(reference_mass_kg)
        n = max(int(np.ceil(t_end_s / grid_s)), 3) + 1
        self.times_s = np.arange(n) * grid_s
        kin = Kinematics(config)  # one geometry for both masses
        self.offsets_rad = np.array([self._solve(config.with_load(m / config.total_link_mass_kg), kin, trajectory,
                                                 inertia) for m in (0.0, self.reference_mass_kg)])
        from scipy.interpolate import CubicSpline  # here: a slow import, needed by few runs

        self._splines = [CubicSpline(self.times_s, o, axis=0, bc_type="natural") for o in self.offsets_rad]
        self.t_end_s = float(self.times_s[-1])

    def _solve(self, config, kin, trajectory, inertia):
        model = RobotModel.from_config(config)
        if model.n_elastic == 0:
            raise FlexrobotError("deflection compensation needs flexible driven links (fem.elements >= 1)")
        out, q = [], None
        for t in self.times_s:
            p, p_dot, p_ddot = (np.asarray(x, float) for x in trajectory.state(t))
            theta, theta_dot, theta_ddot = kin.joint_trajectory(p, p_dot, p_ddot)
            rigid = model.rigid_coordinates(theta, p)
            v = model.rigid_coordinates(theta_dot, p_dot) if inertia else None
            a = model.rigid_coordinates(theta_ddot, p_ddot) if inertia else None
            if q is not None:  # warm start: the previous point's elastic deflection on this rigid configuration
                rigid = rigid + (q - q_rigid)
            q_rigid = model.rigid_coordinates(theta, p)
            q, _, _ = platform_held_equilibrium(model, p, rigid, v, a)
            out.append(q[model.drive_indices] - theta[:, 0])
        return np.array(out)

    def offset(self, t_s: float, mass_kg: float):
        """Offset of the drive angles, rates, accelerations (each (3,); rad, rad/s, rad/s^2) at ``t_s`` for a
        payload of ``mass_kg``.

        Parameters
        ----------
        t_s : float
            Time (s); after ``t_end_s`` the last offset is held (rates and accelerations 0).
        mass_kg : float
            Payload mass (kg), interpolated linearly between the two solves.

        Examples
        --------
        >>> from dataclasses import replace
        >>> from flexrobot.config import default_config
        >>> from flexrobot.trajectories import smooth_circle
        >>> cfg = default_config()
        >>> coarse = replace(cfg, fem=replace(cfg.fem, elements=1))   # one beam element per link: fast
        >>> compensation = DeflectionCompensation(coarse, smooth_circle(), 0.05)
        >>> (compensation.offset(0.0, 10.8)[0] * 1e3).round(3)   # mrad: the sag of 5x the links' mass
        array([-0.299, -0.089, -0.089])
        """
        lo, hi = self._splines
        out = np.empty((3, 3))
        _blended_cubic(lo.x, lo.c, hi.c, float(t_s), float(mass_kg) / self.reference_mass_kg, out)
        return out[0], out[1], out[2]

    def offsets(self, times_s, mass_kg: float) -> np.ndarray:
        """:meth:`offset` at each of ``times_s`` (s) in one compiled call: (n, 3, 3), rows value, rate,
        acceleration (rad, rad/s, rad/s^2).

        Parameters
        ----------
        times_s : array_like (n,)
            Times (s).
        mass_kg : float
            Payload mass (kg).

        Examples
        --------
        >>> from dataclasses import replace
        >>> from flexrobot.config import default_config
        >>> from flexrobot.trajectories import smooth_circle
        >>> cfg = default_config()
        >>> compensation = DeflectionCompensation(replace(cfg, fem=replace(cfg.fem, elements=1)), smooth_circle(), 0.05)
        >>> table = compensation.offsets([0.0, 0.02], 10.8)
        >>> table.shape, bool(np.array_equal(table[1], np.array(compensation.offset(0.02, 10.8))))
        ((2, 3, 3), True)
        """
        lo, hi = self._splines
        times = np.ascontiguousarray(times_s, dtype=float).ravel()
        out = np.empty((len(times), 3, 3))
        _blended_cubic_table(lo.x, lo.c, hi.c, times, float(mass_kg) / self.reference_mass_kg, out)
        return out


@njit(cache=True)
def _blended_cubic(knots, c_lo, c_hi, t_s, w, out):
    """``out`` (3, 3): value, first and second derivative at ``t_s`` of (1 - w) lo + w hi, two piecewise cubics
    on ``knots`` (scipy PPoly coefficients (4, n - 1, 3), descending powers); held (derivatives 0) outside
    [knots[0], knots[-1]]."""
    n = knots.shape[0]
    t = min(max(t_s, knots[0]), knots[n - 1])
    i = min(max(np.searchsorted(knots, t, side="right") - 1, 0), n - 2)  # knots[i] <= t < knots[i + 1]
    h = t - knots[i]
    held = t_s < knots[0] or t_s > knots[n - 1]
    for j in range(3):
        c0 = (1.0 - w) * c_lo[0, i, j] + w * c_hi[0, i, j]
        c1 = (1.0 - w) * c_lo[1, i, j] + w * c_hi[1, i, j]
        c2 = (1.0 - w) * c_lo[2, i, j] + w * c_hi[2, i, j]
        c3 = (1.0 - w) * c_lo[3, i, j] + w * c_hi[3, i, j]
        out[0, j] = ((c0 * h + c1) * h + c2) * h + c3
        out[1, j] = 0.0 if held else (3.0 * c0 * h + 2.0 * c1) * h + c2
        out[2, j] = 0.0 if held else 6.0 * c0 * h + 2.0 * c1


@njit(cache=True)
def _blended_cubic_table(knots, c_lo, c_hi, times_s, w, out):
    """:func:`_blended_cubic` at each of ``times_s`` into ``out`` (n, 3, 3)."""
    for k in range(times_s.shape[0]):
        _blended_cubic(knots, c_lo, c_hi, times_s[k], w, out[k])


@njit(cache=True)
def smooth_step_kernel(t_s, ramp_s, out):
    """w, dw/dt (1/s), d2w/dt2 (1/s^2) of the smooth step w = 3 u^2 - 2 u^3, u = max(t, 0) / ramp_s, into ``out``
    (3,) (:class:`CompensatedReference`'s ramp, for t < ramp_s)."""
    u = max(t_s, 0.0) / ramp_s
    out[0] = 3.0 * (u * u) - 2.0 * (u * u * u)
    out[1] = (6.0 * u - 6.0 * (u * u)) / ramp_s
    out[2] = (6.0 - 12.0 * u) / (ramp_s * ramp_s)


@njit(cache=True)
def sag_payload_kernel(jac, p, p_d, theta, theta_d, offset_0, offset_per_kg):
    """The payload (kg) that explains the platform's sag at rest (:meth:`ASMNNPlus.payload_from_sag
    <flexrobot.control.asmnn_plus.ASMNNPlus.payload_from_sag>`): least squares of J (P - P_d) - (theta - theta_d) =
    -(offset_0 + m offset_per_kg) (drive space, rad)."""
    num, den = 0.0, 0.0
    for i in range(3):
        sag = 0.0
        for j in range(3):
            sag += jac[i, j] * (p[j] - p_d[j])
        sag -= theta[i] - theta_d[i]
        num += (sag + offset_0[i]) * offset_per_kg[i]
        den += offset_per_kg[i] * offset_per_kg[i]
    return -num / den


class CompensatedReference:
    """A :class:`~flexrobot.control.Reference` whose drive references carry the quasi-static compensation.

    ``joint(t)`` = the rigid IK's theta_1d, rates and accelerations plus :meth:`DeflectionCompensation.offset`
    at the payload ``payload()`` (kg: a constant, or an online estimate's current value); ``task`` and
    ``drive_jacobian`` are the base reference's (the platform's target is unchanged). The sensors form the
    encoder error against it, so every controller and measurement ("encoders", "fused") tracks the
    compensated drive angles.

    Parameters
    ----------
    reference : Reference
        The desired motion (rigid IK).
    compensation : DeflectionCompensation
        The offsets along its trajectory.
    payload : callable
        ``payload() -> float`` kg.
    ramp_s : float
        The offsets enter over this time from t = 0 through the smooth step w = 3u^2 - 2u^3, u = t / ramp_s (0: at
        once): the robot starts at rest in its sag, and the offset switched on at t = 0 is a step of the drive
        references that rings the payload mode (docs/control.md).

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> from dataclasses import replace
    >>> coarse = replace(default_config(), fem=replace(default_config().fem, elements=1))
    >>> compensation = DeflectionCompensation(coarse, paper_circle(), 0.05)
    >>> compensated = CompensatedReference(reference, compensation, lambda: 10.8)   # a 10.8 kg payload
    >>> compensated.task(0.0)[0], compensated.kinematics is reference.kinematics   # the target is unchanged
    (array([ 0.1,  0. , -0.7]), True)
    >>> ramped = CompensatedReference(reference, compensation, lambda: 10.8, ramp_s=0.1)
    >>> bool(np.allclose(ramped.joint(0.0)[0], reference.joint(0.0)[0]))   # no offset at t = 0
    True
    """

    def __init__(self, reference, compensation: DeflectionCompensation, payload, ramp_s: float = 0.0):
        self.base, self.compensation, self.payload = reference, compensation, payload
        self.kinematics, self.trajectory = reference.kinematics, reference.trajectory
        if not (np.isfinite(ramp_s) and ramp_s >= 0.0):
            raise FlexrobotError(f"deflection compensation: ramp {ramp_s!r} s: must be finite and >= 0")
        self.ramp_s = float(ramp_s)

    def joint(self, t_s: float):
        """Compensated drive angles, rates, accelerations (each (3,), rad, rad/s, rad/s^2).

        Parameters
        ----------
        t_s : float
            Time (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from dataclasses import replace
        >>> coarse = replace(default_config(), fem=replace(default_config().fem, elements=1))
        >>> compensation = DeflectionCompensation(coarse, paper_circle(), 0.05)
        >>> compensated = CompensatedReference(reference, compensation, lambda: 10.8)   # a 10.8 kg payload
        >>> offset = compensated.joint(0.0)[0] - reference.joint(0.0)[0]
        >>> bool(np.allclose(offset, compensation.offset(0.0, 10.8)[0]))   # rad
        True
        """
        offset = self.compensation.offset(t_s, self.payload())
        if self.ramp_s > 0.0 and t_s < self.ramp_s:
            offset = self._ramped(float(t_s), offset)
        return tuple(b + o for b, o in zip(self.base.joint(t_s), offset))

    def _ramped(self, t_s: float, offset):
        """The offset (value, rate, acceleration) times the ramp's smooth step w(t) (product rule), t < ramp_s."""
        w = np.empty(3)
        smooth_step_kernel(t_s, self.ramp_s, w)
        o, o_dot, o_ddot = offset
        return w[0] * o, w[1] * o + w[0] * o_dot, w[2] * o + 2.0 * w[1] * o_dot + w[0] * o_ddot

    def table(self, times_s) -> tuple:
        """The base reference's :meth:`~flexrobot.control.Reference.table` at ``times_s`` (s) with the drive
        angles, rates and accelerations of :meth:`joint` (the offsets at the payload now, in one call).

        Parameters
        ----------
        times_s : array_like (N,)
            The instants (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from dataclasses import replace
        >>> coarse = replace(default_config(), fem=replace(default_config().fem, elements=1))
        >>> compensated = CompensatedReference(reference, DeflectionCompensation(coarse, paper_circle(), 0.05),
        ...                                    lambda: 10.8, ramp_s=0.1)
        >>> table = compensated.table([0.05, 0.5])
        >>> all(np.array_equal(table[j][i], compensated.joint(t)[j]) for j in range(3) for i, t in enumerate([0.05, 0.5]))
        True
        """
        times = np.asarray(times_s, dtype=float).ravel()
        base = self.base.table(times)
        offsets = self.compensation.offsets(times, self.payload())
        for k, t in enumerate(times):
            if self.ramp_s > 0.0 and t < self.ramp_s:  # as joint()
                offsets[k] = self._ramped(float(t), offsets[k].copy())
        return tuple(b + offsets[:, j] for j, b in enumerate(base[:3])) + tuple(base[3:])

    def task(self, t_s: float):
        """The base reference's platform centre, velocity, acceleration (m, m/s, m/s^2).

        Parameters
        ----------
        t_s : float
            Time (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from dataclasses import replace
        >>> coarse = replace(default_config(), fem=replace(default_config().fem, elements=1))
        >>> compensation = DeflectionCompensation(coarse, paper_circle(), 0.05)
        >>> compensated = CompensatedReference(reference, compensation, lambda: 10.8)   # a 10.8 kg payload
        >>> bool(np.array_equal(compensated.task(0.01)[1], reference.task(0.01)[1]))
        True
        """
        return self.base.task(t_s)

    def drive_jacobian(self, t_s: float) -> np.ndarray:
        """The base reference's d(theta_1)/dP (3, 3), rad/m.

        Parameters
        ----------
        t_s : float
            Time (s).

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from dataclasses import replace
        >>> coarse = replace(default_config(), fem=replace(default_config().fem, elements=1))
        >>> compensation = DeflectionCompensation(coarse, paper_circle(), 0.05)
        >>> compensated = CompensatedReference(reference, compensation, lambda: 10.8)   # a 10.8 kg payload
        >>> bool(np.array_equal(compensated.drive_jacobian(0.0), reference.drive_jacobian(0.0)))
        True
        """
        return self.base.drive_jacobian(t_s)
