"""The closed loop: a plant, sensors and a digital controller, through small protocols (paper Fig. 20).

The loop knows nothing of the plant and the controller but what :class:`Plant` and
:class:`~flexrobot.control.base.ControllerProtocol` list: every control period T it reads the plant's true
state, passes it through the sensors (:class:`~flexrobot.sensors.Sensors`), calls the controller with the
measurement stamped t = k T, and holds the torque for exactly one period (zero-order hold) while the plant
advances to (k + 1) T. :mod:`flexrobot.runs` builds the plant, the nominal model, the sensors and the
controller of a run from its specification.
"""

from __future__ import annotations

import time
from itertools import chain
from operator import itemgetter
from typing import Callable, Protocol

import numpy as np
from threadpoolctl import threadpool_limits

from .dynamics import _progress
from .envelope import Envelope
from .errors import FlexrobotError, SimulationError
from .results import STATES_EVERY_S, Results
from .sensors import Measurement, Sensors


class Plant(Protocol):
    """What the closed loop asks of a plant (our flexible robot, the Exudyn robot, a user's own).

    Attributes
    ----------
    t : float
        Current time (s).

    Examples
    --------
    Our flexible robot is one (the methods' examples use it):

    >>> from flexrobot.config import default_config
    >>> from flexrobot.dynamics import RobotPlant
    >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
    >>> all(callable(getattr(plant, name)) for name in
    ...     ("reset", "advance", "measure", "outputs", "snapshot", "description"))
    True
    """

    t: float

    def reset(self, p0_m) -> None:
        """Start at rest in static equilibrium at platform centre ``p0_m`` (m), t = 0.

        Parameters
        ----------
        p0_m : array_like (3,)
            Platform centre at the start (m).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> plant.advance(0.002, plant.holding_torques)
        >>> plant.reset(np.array([0.1, 0.0, -0.7]))
        >>> plant.t
        0.0
        """

    def advance(self, t_end_s: float, tau_Nm) -> None:
        """Integrate to ``t_end_s`` with the drive torques ``tau_Nm`` (3,), N m, held constant.

        Parameters
        ----------
        t_end_s : float
            Time to integrate to (s).
        tau_Nm : array_like (3,)
            Drive torques over the interval (N m).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]))
        >>> plant.advance(0.002, plant.holding_torques)   # the static torques hold the robot still
        >>> plant.t, float(np.abs(plant.measure().platform_dot_m_s).max()) < 1e-9
        (0.002, True)
        """

    def measure(self) -> Measurement:
        """The true drive angles and rates and the platform centre and velocity at ``t``.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> m = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7])).measure()
        >>> m.t_s, m.platform_m.round(4) + 0.0   # m: sagged 14 um under gravity
        (0.0, array([ 0.1,  0. , -0.7]))
        """

    def outputs(self) -> dict:
        """Further quantities to log at ``t`` (name with unit suffix -> float), e.g. tip deflections.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> out = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7])).outputs()
        >>> [k for k in sorted(out) if not k.endswith(("_x_m", "_y_m", "_z_m"))]  # and each tip along X, Y, Z
        ['platform_alpha1_rad', 'platform_alpha2_rad', 'platform_alpha3_rad', 'strain_energy_J', 'tip_deflection1_m', 'tip_deflection2_m', 'tip_deflection3_m']
        """

    def snapshot(self):
        """The plant's coordinates at ``t`` for a drawing of the run (``flexrobot animate``), or None.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> RobotPlant(default_config(), np.array([0.1, 0.0, -0.7])).snapshot().shape   # q of the 4-element mesh
        (87,)
        """

    def description(self):
        """What a drawing needs besides the coordinates (``{"rigid": bool, "config_toml": str}``), or None.

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> from flexrobot.dynamics import RobotPlant
        >>> d = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7])).description()
        >>> d["rigid"], d["config_toml"].splitlines()[0]
        (False, 'name = "paper-robot"')
        """


def control_period(control_rate_hz: float, step_s: float) -> float:
    """The control period (s), checked to be a whole multiple of the integrator step ``step_s``.

    Parameters
    ----------
    control_rate_hz : float
        Control rate (Hz).
    step_s : float
        Integrator step (s).

    Examples
    --------
    >>> control_period(500.0, 1e-3)
    0.002
    >>> control_period(300.0, 1e-3)
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: the control period 0.00333333 s must be a whole multiple of the step 0.001 s
    """
    rate = float(control_rate_hz)
    if not (np.isfinite(rate) and rate > 0):
        raise FlexrobotError(f"control rate {control_rate_hz!r} Hz must be > 0")
    period = 1.0 / rate
    ratio = period / step_s
    if ratio < 1.0 - 1e-9:
        raise FlexrobotError(f"control rate {rate:g} Hz is above the simulation rate {1.0 / step_s:g} Hz")
    if abs(ratio - round(ratio)) > 1e-9:
        raise FlexrobotError(f"the control period {period:g} s must be a whole multiple of the step {step_s:g} s")
    return period


def closed_loop(plant: Plant, controller, sensors: Sensors, trajectory, t_end_s: float,
                disturbance: Callable[[float], np.ndarray] | None = None, progress: bool = False,
                info: dict | None = None, envelope: Envelope | None = None) -> Results:
    """Run ``controller`` on ``plant`` along ``trajectory`` for ``t_end_s`` (s).

    Parameters
    ----------
    plant : Plant
        Already reset at the trajectory's first point.
    controller : ControllerProtocol
        Called every 1 / ``controller.control_rate_hz`` s.
    sensors : Sensors
        Between plant and controller (reset here).
    trajectory : Trajectory
        The desired platform trajectory (logged beside the actual one).
    t_end_s : float
        Simulated time (s).
    disturbance : callable, optional
        ``disturbance(t_s) -> (3,)`` N m added to the controller's torque over each period.
    progress : bool
        A progress bar over the control periods.
    info : dict, optional
        What produced the run, copied into the results' info.
    envelope : Envelope, optional
        The physical envelope (default: the limits of :class:`~flexrobot.config.EnvelopeConfig`); a state
        outside it stops the run as diverged, and a pending SIGINT / SIGTERM stops it as interrupted.

    Returns
    -------
    Results
        Sampled at the control rate; extra columns: the plant's :meth:`Plant.outputs`. On divergence or
        interruption the SimulationError (or Interrupted) carries the partial results (status "diverged: ..."
        or "interrupted: ...").

    Examples
    --------
    A controller of one's own that only holds the static torques, on the flexible plant:

    >>> from flexrobot.config import default_config
    >>> from flexrobot.control import Reference
    >>> from flexrobot.dynamics import RobotPlant
    >>> from flexrobot.kinematics import Kinematics
    >>> from flexrobot.sensors import SensorModel
    >>> from flexrobot.trajectories import HoldTrajectory
    >>> cfg, hold = default_config(), HoldTrajectory()
    >>> plant = RobotPlant(cfg, np.array(hold.point_m))
    >>> class Holding:
    ...     name, measurement, control_rate_hz = "holding", "encoders", 1000.0
    ...     def reset(self):
    ...         pass
    ...     def torque(self, t_s, measurement):
    ...         return plant.holding_torques
    >>> sensors = Sensors(SensorModel(), 1e-3, Reference(Kinematics(cfg), hold))
    >>> res = closed_loop(plant, Holding(), sensors, hold, 0.003)
    >>> res.info["status"], res.t_s, bool(np.abs(res.deviation_mm).max() < 0.1)
    ('ok', array([0.   , 0.001, 0.002]), True)
    """
    period = 1.0 / float(controller.control_rate_hz)
    wall0 = time.perf_counter()
    if envelope is None:
        from .config import EnvelopeConfig

        envelope = Envelope(EnvelopeConfig())
    sensors.reset()
    controller.reset()
    n = int(round(t_end_s / period))
    log = {"t": [], "tau": [], "p": [], "pd": [], "out": [], "snap_t": [], "snap": []}
    bar = _progress(n, progress, getattr(controller, "name", "closed loop"))

    def results(status_text):
        tau = np.array(log["tau"]).reshape(-1, 3)
        res = Results(np.array(log["t"]), tau, np.array(log["p"]).reshape(-1, 3), np.array(log["pd"]).reshape(-1, 3),
                      info={**(info or {}), "controller": getattr(controller, "name", type(controller).__name__),
                            "measurement": controller.measurement, "control_rate_hz": float(controller.control_rate_hz),
                            "wall_s": time.perf_counter() - wall0, "status": status_text})
        res.extra.update(_columns(log["out"]))
        described = plant.description()
        if log["snap"] and described is not None:
            res.states = {"t_s": np.array(log["snap_t"]), "q": np.array(log["snap"]), "rigid": described["rigid"]}
            res.config_toml = described["config_toml"]
        return res

    try:
        with threadpool_limits(limits=1, user_api="blas"):  # small matrices: BLAS threads only slow each step
            _loop(plant, controller, sensors, trajectory, n, period, disturbance, envelope, log, bar)
    except SimulationError as err:
        err.partial = results(f"{err.status}: {err}")
        raise
    finally:
        bar.close()
    return results("ok")


def _columns(rows: list) -> dict:
    """The per-period dicts of the outputs as one array per key (the keys of the first row), in one pass."""
    if not rows:
        return {}
    keys = list(rows[0])
    get = itemgetter(*keys) if len(keys) > 1 else (lambda row: (row[keys[0]],))
    table = np.fromiter(chain.from_iterable(map(get, rows)), float, len(rows) * len(keys))
    return dict(zip(keys, table.reshape(len(rows), len(keys)).T.copy()))


def _loop(plant, controller, sensors, trajectory, n, period, disturbance, envelope, log, bar):
    """The control periods k = 0 .. n-1: measure at k T, torque held over [k T, (k + 1) T]."""
    snapshot_every = max(1, int(round(STATES_EVERY_S / period)))
    controller_outputs = getattr(controller, "outputs", None)  # optional: a controller's own time series
    tip_keys = [f"tip_deflection{i}_m" for i in (1, 2, 3)]
    for k in range(n):
        t = k * period
        true = plant.measure()
        tau = np.asarray(controller.torque(t, sensors.read(true)), dtype=float)
        if not np.isfinite(tau).all():
            raise SimulationError(f"t = {t:.6g} s: the controller returned a non-finite torque {tau}")
        p, p_d = true.platform_m, trajectory.position(true.t_s)
        log["t"].append(true.t_s)
        log["tau"].append(tau)
        log["p"].append(p)
        log["pd"].append(p_d)
        out = plant.outputs()
        log["out"].append(out if controller_outputs is None else {**out, **controller_outputs()})
        tips = [out[key] for key in tip_keys] if tip_keys[0] in out else None
        envelope.check(t, tau, p, p_d, tips, out.get("strain_energy_J"))
        if k % snapshot_every == 0:
            q = plant.snapshot()
            if q is not None:
                log["snap_t"].append(true.t_s)
                log["snap"].append(q)
        plant.advance((k + 1) * period, tau if disturbance is None else tau + disturbance(t))
        bar.update(1)
