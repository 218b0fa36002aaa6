"""Position PID in drive coordinates, with optional feedforward, and a reproducible tuning procedure.

tau = [tau_0(t)] - K_P e - K_I integral(e dt) - K_D e_dot, e = theta_1 - theta_1d (rad).

Interpretation of the paper's gains (Section 5.3: K_P = diag(100, 150, 100), K_I = diag(0.2, 0.1, 0.1),
K_D = diag(50, 50, 48), no units or space given): joint (drive) space on the drive encoders, SI units,
K_P in N m/rad, K_I in N m/(rad s), K_D in N m s/rad, one decoupled loop per drive. The paper's Fig. 20
("position PID") shows no feedforward, so ``pid`` has none; ``pid-ff`` adds tau_0 (Eq. 12). The per-degree
reading (gains x 180/pi) is available as ``paper_pid_gains("deg")``; the task-space reading (per-axis X / Y / Z
gains in N/m, N/(m s), N s/m, mapped onto the drives through the drive Jacobian at the desired point) is
``gain_space="task"``. See docs/control.md.

Tuning (:func:`tune_pid`): pole placement on the nominal drive inertia plus a selection by simulation on
a tuning trajectory that differs from the test trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..errors import FlexrobotError
from ..trajectories import CircleTrajectory
from .base import Controller, Reference, gain_vector
from .feedforward import make_tau0

#: The paper's PID gains (Section 5.3), as printed.
PAPER_PID = {"kp": (100.0, 150.0, 100.0), "ki": (0.2, 0.1, 0.1), "kd": (50.0, 50.0, 48.0)}

#: Candidate closed-loop bandwidths of :func:`tune_pid` (Hz). Placed on the nominal (unloaded) inertia, so
#: the real loop is up to sqrt(12) times slower with the 5x payload; the top candidate puts K_D = 3 m omega
#: at the collocated damping budget of about 130 N m s/rad (docs/control.md), the simulation picks.
DEFAULT_BANDWIDTHS_HZ = (1.0, 2.0, 3.0, 4.0, 6.0, 8.0, 10.0)

#: Bandwidth used when ``pid-tuned`` is built without a simulation to select one (Hz).
DEFAULT_RULE_BANDWIDTH_HZ = 3.0


def tuning_trajectory(jump_start: bool = False) -> CircleTrajectory:
    """The trajectory on which the controllers are tuned and the network is trained (not the paper's circle).

    A smaller, faster, off-centre circle at another height: r = 0.06 m, omega = 3 rad/s, centre
    (0.02, -0.01) m, z = -0.66 m; with a smooth start (ramp 0.3 s), or with ``jump_start`` at full speed
    from t = 0 (a velocity jump of 0.18 m/s, like the paper circle's 0.2 m/s, but in another direction).

    Parameters
    ----------
    jump_start : bool
        Start at full speed (else the smooth start).

    Examples
    --------
    >>> tuning_trajectory().name, tuning_trajectory(jump_start=True).position(0.0)   # m
    ('tuning-circle', array([ 0.08, -0.01, -0.66]))
    """
    if jump_start:
        return CircleTrajectory(radius_m=0.06, omega_rad_s=3.0, height_m=-0.66, ramp_s=0.0,
                                center_xy_m=(0.02, -0.01), name="tuning-circle-jump")
    return CircleTrajectory(
        radius_m=0.06, omega_rad_s=3.0, height_m=-0.66, ramp_s=0.3, center_xy_m=(0.02, -0.01), name="tuning-circle"
    )


def paper_pid_gains(unit: str = "rad") -> dict:
    """The paper's gains as keyword arguments of :class:`PIDController`.

    Parameters
    ----------
    unit : {"rad", "deg"}
        "rad": the printed numbers are N m/rad, N m/(rad s), N m s/rad (the default reading).
        "deg": the printed numbers are per degree; they are converted to per radian (x 180/pi).

    Returns
    -------
    dict
        ``kp_Nm_rad``, ``ki_Nm_rad_s``, ``kd_Nm_s_rad`` (each a (3,) array).

    Examples
    --------
    >>> paper_pid_gains()["kp_Nm_rad"]   # N m/rad
    array([100., 150., 100.])
    >>> paper_pid_gains("deg")["kp_Nm_rad"].round(1)   # the printed numbers read per degree
    array([5729.6, 8594.4, 5729.6])
    """
    if unit not in ("rad", "deg"):
        raise FlexrobotError(f"paper PID gain unit '{unit}': expected 'rad' or 'deg'")
    scale = 1.0 if unit == "rad" else 180.0 / np.pi
    return {
        "kp_Nm_rad": scale * np.array(PAPER_PID["kp"]),
        "ki_Nm_rad_s": scale * np.array(PAPER_PID["ki"]),
        "kd_Nm_s_rad": scale * np.array(PAPER_PID["kd"]),
    }


@njit(cache=True)
def pid_kernel(e, e_dot, dt_s, kp, ki, kd, task, g, integral, out):
    """The PID law into ``out`` (3,), N m, its state the integral of e (rad s, updated in place by the rectangle
    rule over ``dt_s``): -K_P e - K_I int(e) - K_D e_dot per drive, or with ``task`` the same gains on the
    platform's errors g e, g = dP/dtheta_1 (m/rad), mapped back by -g^T (:class:`PIDController`)."""
    for i in range(3):
        integral[i] += e[i] * dt_s
    if not task:
        for i in range(3):
            out[i] = -kp[i] * e[i] - ki[i] * integral[i] - kd[i] * e_dot[i]
        return
    for r in range(3):  # out holds the task-space force F = K (g e, g int(e), g e_dot), then tau = -g^T F
        ge = g[r, 0] * e[0] + g[r, 1] * e[1] + g[r, 2] * e[2]
        gi = g[r, 0] * integral[0] + g[r, 1] * integral[1] + g[r, 2] * integral[2]
        gd = g[r, 0] * e_dot[0] + g[r, 1] * e_dot[1] + g[r, 2] * e_dot[2]
        out[r] = kp[r] * ge + ki[r] * gi + kd[r] * gd
    f0, f1, f2 = out[0], out[1], out[2]
    for r in range(3):
        out[r] = -(g[0, r] * f0 + g[1, r] * f1 + g[2, r] * f2)


class PIDController(Controller):
    """Decoupled PID per drive, optionally on top of the feedforward tau_0 (Eq. 12).

    Parameters
    ----------
    reference : Reference
        The desired motion.
    kp_Nm_rad, ki_Nm_rad_s, kd_Nm_s_rad : float or array (3,)
        Proportional (N m/rad), integral (N m/(rad s)) and derivative (N m s/rad) gains, >= 0.
        Defaults: the paper's gains read in SI per radian.
    model : NominalModel, optional
        Needed for the feedforward.
    feedforward : bool
        Add tau_0(t).
    tau0 : Tau0Table, optional
        A shared feedforward table.
    tau0_dt_s : float
        Grid step of a feedforward table built here (s).
    measurement : {"encoders", "platform", "fused"}
        Source of the error (see :mod:`flexrobot.control.base`).
    control_rate_hz : float
        Calls per second.
    gain_space : {"drive", "task"}
        "drive": the gains act per drive (units as above). "task": the gains are per platform axis X / Y / Z
        (N/m, N/(m s), N s/m) and act on the drives as G^T K G, G = dP/dtheta_1 (m/rad) the inverse of the
        drive Jacobian at the desired point (the force F = -K e_P of a task-space PID, e_P = G e_theta, mapped
        by tau = G^T F).

    Notes
    -----
    The derivative acts on e_dot = theta_1_dot - theta_1d_dot with the measured velocity (no derivative
    kick); the integral is a rectangle rule over the time between calls.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> nominal = RigidModel(default_config())
    >>> from flexrobot.sensors import Measurement
    >>> theta, theta_dot, _ = reference.joint(0.0)
    >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
    >>> pid = PIDController(reference)   # the paper's gains, no feedforward
    >>> late = Measurement(0.0, theta, theta_dot, error_rad=np.full(3, -0.01), error_dot_rad_s=np.zeros(3))
    >>> pid.torque(0.0, late)   # -K_P e (N m)
    array([1. , 1.5, 1. ])
    """

    name = "pid"

    def __init__(
        self,
        reference,
        kp_Nm_rad=PAPER_PID["kp"],
        ki_Nm_rad_s=PAPER_PID["ki"],
        kd_Nm_s_rad=PAPER_PID["kd"],
        model=None,
        feedforward: bool = False,
        tau0=None,
        tau0_dt_s: float = 1e-3,
        measurement: str = "encoders",
        control_rate_hz: float = 1000.0,
        gain_space: str = "drive",
    ):
        super().__init__(reference, control_rate_hz, measurement)
        if gain_space not in ("drive", "task"):
            raise FlexrobotError(f"PID gain_space '{gain_space}': expected 'drive' or 'task'")
        self.gain_space = gain_space
        self.kp = gain_vector("kp_Nm_rad", kp_Nm_rad)
        self.ki = gain_vector("ki_Nm_rad_s", ki_Nm_rad_s)
        self.kd = gain_vector("kd_Nm_s_rad", kd_Nm_s_rad)
        self._no_map = np.eye(3)  # the kernel's g in drive space (unused there)
        self.tau0 = make_tau0(reference, model, tau0, tau0_dt_s, "pid-ff") if feedforward else None
        self.reset()

    def reset(self) -> None:
        """Zero the integrator.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> pid = PIDController(reference)
        >>> late = Measurement(0.0, theta, theta_dot, error_rad=np.full(3, -0.01), error_dot_rad_s=np.zeros(3))
        >>> _ = pid.torque(0.0, late), pid.torque(0.5, late)
        >>> pid.integral_rad_s   # rad s
        array([-0.005, -0.005, -0.005])
        >>> pid.reset()
        >>> pid.integral_rad_s
        array([0., 0., 0.])
        """
        super().reset()
        self.integral_rad_s = np.zeros(3)

    def torque(self, t_s: float, measurement) -> np.ndarray:
        """Drive torques (3,), N m: -K_P e - K_I int e dt - K_D e_dot (+ tau_0).

        Parameters
        ----------
        t_s : float
            Time of the sample (s).
        measurement : Measurement
            The tracking error.

        Examples
        --------
        >>> import numpy as np
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> reference = Reference(Kinematics(default_config()), paper_circle())
        >>> from flexrobot.inverse_dynamics import RigidModel
        >>> nominal = RigidModel(default_config())
        >>> from flexrobot.sensors import Measurement
        >>> theta, theta_dot, _ = reference.joint(0.0)
        >>> on_track = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
        >>> pid_ff = PIDController(reference, model=nominal, feedforward=True)
        >>> pid_ff.torque(0.0, on_track).round(2)   # on track: tau_0 alone (N m)
        array([-13.6 , -11.57, -11.57])
        """
        dt = self._elapsed_s(t_s)
        e, e_dot = self.tracking_error(measurement)
        task = self.gain_space == "task"
        g = np.linalg.inv(self.reference.drive_jacobian(t_s)) if task else self._no_map  # dP/dtheta_1 (m/rad)
        tau = np.empty(3)
        pid_kernel(np.asarray(e, dtype=float), np.asarray(e_dot, dtype=float), float(dt), self.kp, self.ki, self.kd,
                   task, g, self.integral_rad_s, tau)
        return tau + self.tau0(t_s) if self.tau0 is not None else tau


    def compiled(self, times_s):
        """The compiled law (:mod:`flexrobot.control.compiled`) at the control instants ``times_s`` (s): the
        integral in :attr:`integral_rad_s`, the tau_0 table and, in task space, g = J^-1 at each instant; None
        for a subclass with another :meth:`torque`.

        Parameters
        ----------
        times_s : ndarray (n,)
            The control instants (s).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.control import Reference
        >>> from flexrobot.kinematics import Kinematics
        >>> from flexrobot.trajectories import paper_circle
        >>> law = PIDController(Reference(Kinematics(default_config()), paper_circle())).compiled(np.zeros(2))
        >>> law.params[0][0]   # K_P (N m/rad)
        array([100., 150., 100.])
        """
        from .compiled import F_FEEDFORWARD, F_TASK, LAW_PID, compiled_law, own_law

        if not own_law(self, PIDController, ("torque",)):
            return None
        times = np.asarray(times_s, dtype=float)
        task = self.gain_space == "task"
        g = np.linalg.inv(self._table(times)[6]) if task and len(times) else None
        flags = ([F_TASK] if task else []) + ([F_FEEDFORWARD] if self.tau0 is not None else [])
        return compiled_law(LAW_PID, len(times), self._finish_compiled,
                            tau0=None if self.tau0 is None else self.tau0.at(times)[0], g=g,
                            gains=(self.kp, self.ki, self.kd), flags=flags, vector=self.integral_rad_s)


def pid_gains_from_bandwidth(inertia_kg_m2, bandwidth_hz: float) -> dict:
    """PID gains that put the three closed-loop poles of each drive at -omega (omega = 2 pi f).

    For a drive of inertia m (kg m^2), m s^3 + K_D s^2 + K_P s + K_I = m (s + omega)^3 gives
    K_D = 3 m omega, K_P = 3 m omega^2, K_I = m omega^3 (critically damped, no overshoot on the nominal
    double integrator).

    Parameters
    ----------
    inertia_kg_m2 : array (3,)
        Nominal drive inertia per drive (diagonal of M0).
    bandwidth_hz : float
        f (> 0).

    Returns
    -------
    dict
        ``kp_Nm_rad``, ``ki_Nm_rad_s``, ``kd_Nm_s_rad``.

    Examples
    --------
    >>> gains = pid_gains_from_bandwidth([0.7, 0.7, 0.7], 3.0)   # kg m^2, Hz
    >>> gains["kd_Nm_s_rad"].round(2), gains["kp_Nm_rad"].round(1)   # 3 m omega, 3 m omega^2
    (array([39.58, 39.58, 39.58]), array([746.1, 746.1, 746.1]))
    """
    m = gain_vector("inertia_kg_m2", inertia_kg_m2, positive=True)
    if not (np.isfinite(bandwidth_hz) and bandwidth_hz > 0.0):
        raise FlexrobotError(f"bandwidth {bandwidth_hz!r} Hz: must be > 0")
    w = 2.0 * np.pi * bandwidth_hz
    return {"kp_Nm_rad": 3.0 * m * w**2, "ki_Nm_rad_s": m * w**3, "kd_Nm_s_rad": 3.0 * m * w}


def nominal_drive_inertia(model, reference, t_end_s: float, samples: int = 21) -> np.ndarray:
    """Mean over the reference of the diagonal of M0(theta_1d(t)) (kg m^2), t in [0, t_end_s].

    Parameters
    ----------
    model : NominalModel
        The nominal model.
    reference : Reference
        The desired motion.
    t_end_s : float
        End of the span (s).
    samples : int
        Instants, evenly spaced over it.

    Examples
    --------
    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> nominal = RigidModel(default_config())
    >>> nominal_drive_inertia(nominal, reference, 0.0, samples=1).round(3)   # kg m^2
    array([0.657, 0.701, 0.701])
    """
    diags = [np.diag(model.mass_matrix(reference.joint(t)[0])) for t in np.linspace(0.0, t_end_s, samples)]
    return np.mean(diags, axis=0)


#: The default candidates of :func:`tune_pid` share the collocated damping budget of the other tuned
#: controllers (K_D = 130 N m s/rad, a third of the measured discrete-time limit, docs/control.md) and
#: span K_P and K_I / K_P on a grid. (Pole placement on the nominal inertia, ``bandwidths_hz=``, is still
#: available; with the 5x payload the real inertia is 12x the nominal one and such gains are far off.)
DEFAULT_PID_KD_NM_S_RAD = 130.0
DEFAULT_PID_KP_NM_RAD = (3000.0, 6000.0, 10000.0, 15000.0)
DEFAULT_PID_KI_RATIOS_1_S = (2.0, 6.0)


def default_pid_candidates() -> list:
    """The default candidate gains of :func:`tune_pid` (a list of keyword dicts of :class:`PIDController`).

    Examples
    --------
    >>> [candidate_label(c) for c in default_pid_candidates()][:3]   # K_P/K_I/K_D of drive 1
    ['3000/6000/130', '3000/18000/130', '6000/12000/130']
    """
    return [{"kp_Nm_rad": np.full(3, kp), "ki_Nm_rad_s": np.full(3, r * kp), "kd_Nm_s_rad": np.full(3, DEFAULT_PID_KD_NM_S_RAD)}
            for kp in DEFAULT_PID_KP_NM_RAD for r in DEFAULT_PID_KI_RATIOS_1_S]


def candidate_label(gains: dict) -> str:
    """A short label of a candidate: 'K_P/K_I/K_D' of drive 1.

    Parameters
    ----------
    gains : dict
        Keyword arguments of :class:`PIDController`.

    Examples
    --------
    >>> candidate_label(paper_pid_gains())
    '100/0/50'
    """
    return f"{gains['kp_Nm_rad'][0]:.0f}/{gains['ki_Nm_rad_s'][0]:.0f}/{gains['kd_Nm_s_rad'][0]:.0f}"


@dataclass
class PIDTuning:
    """Outcome of :func:`tune_pid`.

    Attributes
    ----------
    kp_Nm_rad, ki_Nm_rad_s, kd_Nm_s_rad : ndarray (3,)
        The selected gains.
    bandwidth_hz : float or None
        The selected bandwidth (pole-placement candidates), None for a gain grid.
    inertia_kg_m2 : ndarray (3,) or None
        The nominal drive inertia the poles were placed on (pole-placement candidates).
    feedforward : bool
        Whether the gains were selected with tau_0 on.
    trajectory_name : str
        The tuning trajectory.
    candidates_hz : list of float
        Every bandwidth tried (pole-placement candidates; empty for a gain grid).
    costs : list of float
        The cost of every candidate (inf where the run failed).
    candidates : list of dict
        Every candidate's gains.

    Examples
    --------
    >>> tuning = select_tuning(default_pid_candidates()[:2], [2.0, 1.0])
    >>> candidate_label(tuning.gains), tuning.costs
    ('3000/18000/130', [2.0, 1.0])
    """

    kp_Nm_rad: np.ndarray
    ki_Nm_rad_s: np.ndarray
    kd_Nm_s_rad: np.ndarray
    bandwidth_hz: float | None
    inertia_kg_m2: np.ndarray | None
    feedforward: bool
    trajectory_name: str
    candidates_hz: list = field(default_factory=list)
    costs: list = field(default_factory=list)
    candidates: list = field(default_factory=list)

    @property
    def gains(self) -> dict:
        """The gains as keyword arguments of :class:`PIDController`.

        Examples
        --------
        >>> sorted(select_tuning(default_pid_candidates()[:1], [1.0]).gains)
        ['kd_Nm_s_rad', 'ki_Nm_rad_s', 'kp_Nm_rad']
        """
        return {"kp_Nm_rad": self.kp_Nm_rad, "ki_Nm_rad_s": self.ki_Nm_rad_s, "kd_Nm_s_rad": self.kd_Nm_s_rad}


def tune_pid(
    model,
    kinematics,
    simulate=None,
    trajectory=None,
    bandwidths_hz=None,
    t_end_s: float = 2.0,
    feedforward: bool = True,
    measurement: str = "encoders",
    control_rate_hz: float = 1000.0,
    candidates=None,
) -> PIDTuning:
    """Tune the PID fairly: candidate gains, the one with the lowest cost in simulation wins.

    Candidates: ``candidates`` (gain dicts), else pole placement at each of ``bandwidths_hz`` on the nominal
    inertia, else :func:`default_pid_candidates` (the damping budget of the other tuned controllers and a
    grid of K_P, K_I).

    Pole placement: m = mean over the tuning trajectory of diag(M0(theta_1d(t))) (:func:`nominal_drive_inertia`),
    gains of :func:`pid_gains_from_bandwidth` (triple pole at -2 pi f).

    Cost of each candidate = ``simulate(controller)`` on the tuning trajectory (a failed run, i.e. a
    FlexrobotError, costs inf); the cheapest wins, ties to the earlier candidate (the lower bandwidth).
    Without ``simulate`` the last candidate (the highest bandwidth) is taken.

    Deterministic: the same model, trajectory, candidates and simulator give the same gains.

    Parameters
    ----------
    model : NominalModel
        Nominal model (inertia and feedforward).
    kinematics : flexrobot.kinematics.Kinematics
        For the reference of the tuning trajectory.
    simulate : callable, optional
        ``simulate(controller) -> float``: runs the closed loop (plant of the caller's choice) on
        ``controller.reference.trajectory`` and returns a cost, e.g. :func:`flexrobot.simulation.tuning_cost`.
    trajectory : Trajectory, optional
        Tuning trajectory; default ``tuning_trajectory(jump_start=True)`` (not the test trajectory, but like
        the paper circle it starts at full speed).
    bandwidths_hz : sequence of float, optional
        Pole-placement candidates (Hz).
    t_end_s : float
        Time span over which the inertia is averaged (s).
    feedforward : bool
        Tune the PID with tau_0 (the ``pid-tuned`` controller uses it).
    measurement : {"encoders", "platform", "fused"}
        Error source of the tuned controller.
    control_rate_hz : float
        Control rate of the tuned controller.
    candidates : list of dict, optional
        Candidate gains (keyword dicts of :class:`PIDController`).

    Returns
    -------
    PIDTuning

    Examples
    --------
    A stand-in cost instead of closed-loop runs (a run, :func:`flexrobot.runs.tune_pid_gains`, simulates each):

    >>> import numpy as np
    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.trajectories import paper_circle
    >>> reference = Reference(Kinematics(default_config()), paper_circle())
    >>> from flexrobot.inverse_dynamics import RigidModel
    >>> nominal = RigidModel(default_config())
    >>> cost = lambda controller: abs(controller.kp[0] - 6000.0)   # any callable controller -> float
    >>> tuning = tune_pid(nominal, reference.kinematics, simulate=cost)
    >>> candidate_label(tuning.gains), tuning.trajectory_name   # the first of the two cheapest wins
    ('6000/12000/130', 'tuning-circle-jump')
    """
    trajectory = tuning_trajectory(jump_start=True) if trajectory is None else trajectory
    reference = Reference(kinematics, trajectory)
    inertia = None
    labels = []
    if candidates is None and bandwidths_hz is not None:
        labels = sorted(float(f) for f in bandwidths_hz)
        if not labels:
            raise FlexrobotError("tune_pid: no candidate bandwidths")
        inertia = nominal_drive_inertia(model, reference, t_end_s)
        candidates = [pid_gains_from_bandwidth(inertia, f) for f in labels]
    elif candidates is None:
        candidates = default_pid_candidates()
    if not candidates:
        raise FlexrobotError("tune_pid: no candidate gains")
    tau0 = make_tau0(reference, model, None, 1.0 / control_rate_hz, "pid-tuned") if feedforward else None
    costs = []
    for gains in candidates:
        if simulate is None:
            costs.append(float("nan"))
            continue
        controller = PIDController(reference, **gains, model=model, feedforward=feedforward, tau0=tau0,
                                   measurement=measurement, control_rate_hz=control_rate_hz)
        try:
            cost = float(simulate(controller))
        except FlexrobotError:
            cost = float("inf")
        costs.append(cost if np.isfinite(cost) else float("inf"))
    name = getattr(trajectory, "name", "trajectory")
    if simulate is None:
        best = len(candidates) - 1
        return PIDTuning(**{k: np.asarray(v, float) for k, v in candidates[best].items()},
                         bandwidth_hz=labels[best] if labels else None, inertia_kg_m2=inertia,
                         feedforward=feedforward, trajectory_name=name, candidates_hz=labels, costs=costs,
                         candidates=list(candidates))
    return select_tuning(candidates, costs, feedforward, name, bandwidths_hz=labels or None, inertia_kg_m2=inertia)


def select_tuning(candidates, costs, feedforward: bool = True, trajectory_name: str = "tuning-circle-jump",
                  bandwidths_hz=None, inertia_kg_m2=None) -> PIDTuning:
    """The selection of :func:`tune_pid` on costs computed elsewhere (e.g. in parallel): the cheapest
    candidate wins, ties go to the earlier one; inf or NaN costs (failed runs) never win.

    Parameters
    ----------
    candidates : list of dict
        Candidate gains.
    costs : sequence of float
        The cost of each.
    feedforward : bool
        Whether the costs were found with tau_0 on (recorded).
    trajectory_name : str
        The tuning trajectory (recorded, and named if every candidate failed).
    bandwidths_hz : sequence of float, optional
        The bandwidths the candidates were placed at (recorded in the result).
    inertia_kg_m2 : array_like (3,), optional
        The nominal drive inertia they were placed on (recorded).

    Examples
    --------
    >>> tuning = select_tuning(default_pid_candidates()[:3], [3.0, float("nan"), 1.0])   # NaN: a failed run
    >>> candidate_label(tuning.gains), tuning.costs
    ('6000/12000/130', [3.0, inf, 1.0])
    """
    costs = [float(c) if np.isfinite(c) else float("inf") for c in costs]
    if len(costs) != len(candidates) or not candidates:
        raise FlexrobotError("tune_pid: one cost per candidate is needed")
    best = int(np.argmin(costs))  # the first minimum
    if not np.isfinite(costs[best]):
        raise FlexrobotError(f"tune_pid: every candidate failed on '{trajectory_name}'")
    labels = [] if bandwidths_hz is None else [float(f) for f in bandwidths_hz]
    return PIDTuning(
        **{k: np.asarray(v, dtype=float) for k, v in candidates[best].items()},
        bandwidth_hz=labels[best] if labels else None,
        inertia_kg_m2=None if inertia_kg_m2 is None else np.asarray(inertia_kg_m2, dtype=float),
        feedforward=feedforward, trajectory_name=trajectory_name, candidates_hz=labels, costs=costs,
        candidates=list(candidates),
    )
