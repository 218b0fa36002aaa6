"""Position PID in drive coordinates, with optional feedforward, and a reproducible tuning procedure.

tau = [tau_0(t)] - K_P e - K_I integral(e dt) - K_D e_dot, e = theta_1 - theta_1d (rad).

Interpretation of the paper's gains (Section 5.3: K_P = diag(100, 150, 100), K_I = diag(0.2, 0.1, 0.1),
K_D = diag(50, 50, 48), no units or space given): joint (drive) space on the drive encoders, SI units,
K_P in N m/rad, K_I in N m/(rad s), K_D in N m s/rad, one decoupled loop per drive. The paper's Fig. 20
("position PID") shows no feedforward, so ``pid`` has none; ``pid-ff`` adds tau_0 (Eq. 12). The per-degree
reading (gains x 180/pi) is available as ``paper_pid_gains("deg")``. See docs/control.md.

Tuning (:func:`tune_pid`): pole placement on the nominal drive inertia plus a selection by simulation on
a tuning trajectory that differs from the test trajectories.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import FlexrobotError
from ..trajectories import CircleTrajectory
from .base import Controller, Reference, gain_vector
from .feedforward import make_tau0

#: The paper's PID gains (Section 5.3), as printed.
PAPER_PID = {"kp": (100.0, 150.0, 100.0), "ki": (0.2, 0.1, 0.1), "kd": (50.0, 50.0, 48.0)}

#: Candidate closed-loop bandwidths of :func:`tune_pid` (Hz), below a third of the first elastic mode
#: at 5x payload (about 12 Hz, SPEC section 4) at the top end.
DEFAULT_BANDWIDTHS_HZ = (1.0, 1.5, 2.0, 3.0, 4.0)

#: Bandwidth used when ``pid-tuned`` is built without a simulation to select one (Hz).
DEFAULT_RULE_BANDWIDTH_HZ = 3.0


def tuning_trajectory() -> CircleTrajectory:
    """The trajectory on which :func:`tune_pid` selects the gains (not the paper's circle).

    A smaller, faster, off-centre circle at another height, with a smooth start: r = 0.06 m,
    omega = 3 rad/s, centre (0.02, -0.01) m, z = -0.66 m, ramp 0.3 s.
    """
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
    """
    if unit not in ("rad", "deg"):
        raise FlexrobotError(f"paper PID gain unit '{unit}': expected 'rad' or 'deg'")
    scale = 1.0 if unit == "rad" else 180.0 / np.pi
    return {
        "kp_Nm_rad": scale * np.array(PAPER_PID["kp"]),
        "ki_Nm_rad_s": scale * np.array(PAPER_PID["ki"]),
        "kd_Nm_s_rad": scale * np.array(PAPER_PID["kd"]),
    }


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
    measurement : {"encoders", "platform"}
        Source of the error (see :mod:`flexrobot.control.base`).
    control_rate_hz : float
        Calls per second.

    Notes
    -----
    The derivative acts on e_dot = theta_1_dot - theta_1d_dot with the measured velocity (no derivative
    kick); the integral is a rectangle rule over the time between calls.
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
    ):
        super().__init__(reference, control_rate_hz, measurement)
        self.kp = gain_vector("kp_Nm_rad", kp_Nm_rad)
        self.ki = gain_vector("ki_Nm_rad_s", ki_Nm_rad_s)
        self.kd = gain_vector("kd_Nm_s_rad", kd_Nm_s_rad)
        self.tau0 = make_tau0(reference, model, tau0, tau0_dt_s, "pid-ff") if feedforward else None
        self.reset()

    def reset(self) -> None:
        """Zero the integrator."""
        super().reset()
        self.integral_rad_s = np.zeros(3)

    def torque(self, t_s: float, measurement: dict) -> np.ndarray:
        """Drive torques (3,), N m."""
        dt = self._elapsed_s(t_s)
        e, e_dot = self.tracking_error(t_s, measurement)
        self.integral_rad_s += e * dt
        tau = -self.kp * e - self.ki * self.integral_rad_s - self.kd * e_dot
        return tau + self.tau0(t_s) if self.tau0 is not None else tau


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
    """
    m = gain_vector("inertia_kg_m2", inertia_kg_m2, positive=True)
    if not (np.isfinite(bandwidth_hz) and bandwidth_hz > 0.0):
        raise FlexrobotError(f"bandwidth {bandwidth_hz!r} Hz: must be > 0")
    w = 2.0 * np.pi * bandwidth_hz
    return {"kp_Nm_rad": 3.0 * m * w**2, "ki_Nm_rad_s": m * w**3, "kd_Nm_s_rad": 3.0 * m * w}


def nominal_drive_inertia(model, reference, t_end_s: float, samples: int = 21) -> np.ndarray:
    """Mean over the reference of the diagonal of M0(theta_1d(t)) (kg m^2), t in [0, t_end_s]."""
    diags = [np.diag(model.mass_matrix(reference.joint(t)[0])) for t in np.linspace(0.0, t_end_s, samples)]
    return np.mean(diags, axis=0)


@dataclass
class PIDTuning:
    """Outcome of :func:`tune_pid`.

    Attributes
    ----------
    kp_Nm_rad, ki_Nm_rad_s, kd_Nm_s_rad : ndarray (3,)
        The selected gains.
    bandwidth_hz : float
        The selected bandwidth.
    inertia_kg_m2 : ndarray (3,)
        The nominal drive inertia the gains were placed on.
    feedforward : bool
        Whether the gains were selected with tau_0 on.
    trajectory_name : str
        The tuning trajectory.
    candidates_hz, costs : list of float
        Every bandwidth tried and its cost (inf where the run failed).
    """

    kp_Nm_rad: np.ndarray
    ki_Nm_rad_s: np.ndarray
    kd_Nm_s_rad: np.ndarray
    bandwidth_hz: float
    inertia_kg_m2: np.ndarray
    feedforward: bool
    trajectory_name: str
    candidates_hz: list = field(default_factory=list)
    costs: list = field(default_factory=list)

    @property
    def gains(self) -> dict:
        """The gains as keyword arguments of :class:`PIDController`."""
        return {"kp_Nm_rad": self.kp_Nm_rad, "ki_Nm_rad_s": self.ki_Nm_rad_s, "kd_Nm_s_rad": self.kd_Nm_s_rad}


def tune_pid(
    model,
    kinematics,
    simulate=None,
    trajectory=None,
    bandwidths_hz=DEFAULT_BANDWIDTHS_HZ,
    t_end_s: float = 2.0,
    feedforward: bool = True,
    measurement: str = "encoders",
    control_rate_hz: float = 1000.0,
) -> PIDTuning:
    """Tune the PID fairly: pole placement on the nominal inertia, bandwidth selected by simulation.

    1. m = mean over the tuning trajectory of diag(M0(theta_1d(t))) (:func:`nominal_drive_inertia`).
    2. For each candidate f: gains of :func:`pid_gains_from_bandwidth` (triple pole at -2 pi f).
    3. Cost of each candidate = ``simulate(controller)`` on the tuning trajectory (a failed run, i.e. a
       FlexrobotError, costs inf); the cheapest wins, ties to the lower bandwidth. Without ``simulate``
       the rule alone is used at the highest candidate.

    Deterministic: the same model, trajectory, candidates and simulator give the same gains.

    Parameters
    ----------
    model : NominalModel
        Nominal model (inertia and feedforward).
    kinematics : flexrobot.kinematics.Kinematics
        For the reference of the tuning trajectory.
    simulate : callable, optional
        ``simulate(controller) -> float``: runs the closed loop (plant of the caller's choice) on
        ``controller.reference.trajectory`` and returns a cost, e.g. the max platform error (mm).
    trajectory : Trajectory, optional
        Tuning trajectory; default :func:`tuning_trajectory` (use one that is not the test trajectory).
    bandwidths_hz : sequence of float
        Candidate bandwidths (Hz).
    t_end_s : float
        Time span over which the inertia is averaged (s).
    feedforward : bool
        Tune the PID with tau_0 (the ``pid-tuned`` controller uses it).
    measurement : {"encoders", "platform"}
        Error source of the tuned controller.
    control_rate_hz : float
        Control rate of the tuned controller.

    Returns
    -------
    PIDTuning
    """
    trajectory = tuning_trajectory() if trajectory is None else trajectory
    candidates = sorted(float(f) for f in bandwidths_hz)
    if not candidates:
        raise FlexrobotError("tune_pid: no candidate bandwidths")
    reference = Reference(kinematics, trajectory)
    inertia = nominal_drive_inertia(model, reference, t_end_s)
    tau0 = make_tau0(reference, model, None, 1.0 / control_rate_hz, "pid-tuned") if feedforward else None
    costs = []
    for f in candidates:
        if simulate is None:
            costs.append(float("nan"))
            continue
        controller = PIDController(
            reference, **pid_gains_from_bandwidth(inertia, f), model=model, feedforward=feedforward, tau0=tau0,
            measurement=measurement, control_rate_hz=control_rate_hz,
        )
        try:
            cost = float(simulate(controller))
        except FlexrobotError:
            cost = float("inf")
        costs.append(cost if np.isfinite(cost) else float("inf"))
    best = len(candidates) - 1 if simulate is None else int(np.argmin(costs))
    if simulate is not None and not np.isfinite(costs[best]):
        raise FlexrobotError(f"tune_pid: every candidate bandwidth failed on '{trajectory.name}': {candidates} Hz")
    gains = pid_gains_from_bandwidth(inertia, candidates[best])
    return PIDTuning(
        **gains, bandwidth_hz=candidates[best], inertia_kg_m2=inertia, feedforward=feedforward,
        trajectory_name=getattr(trajectory, "name", "trajectory"), candidates_hz=candidates, costs=costs,
    )
