"""The closed loop: a plant, sensors and a digital controller, through small protocols (paper Fig. 20).

The loop knows nothing of the plant and the controller but what :class:`Plant` and
:class:`~flexrobot.control.base.ControllerProtocol` list: every control period T it reads the plant's true
state, passes it through the sensors (:class:`~flexrobot.sensors.Sensors`), calls the controller with the
measurement stamped t = k T, and holds the torque for exactly one period (zero-order hold) while the plant
advances to (k + 1) T. :mod:`flexrobot.runs` builds the plant, the nominal model, the sensors and the
controller of a run from its specification.

Two loops run this, with the same numbers:

* **compiled** (:func:`_loop_kernel`), when the plant, the sensors and the controller each offer a compiled
  form (a ``compiled`` method that does not return None: :meth:`RobotPlant.compiled
  <flexrobot.dynamics.RobotPlant.compiled>`, :meth:`Sensors.compiled <flexrobot.sensors.Sensors.compiled>`, the
  registry laws of :mod:`flexrobot.control.compiled`: pid, pid-ff, pid-tuned, feedforward, ctc, smc, smc-bl, the
  asmnn family). One numba function runs :data:`CHUNK_PERIODS` control periods per call: the plant's measurement,
  the sensors' kernel, the controller's kernel, the log into preallocated arrays, the envelope's check, the plant's
  compiled steps. Between calls the progress bar moves and a pending SIGINT / SIGTERM stops the run; a divergence
  (a non-finite torque, the envelope, a failed step) stops it at its period with the partial results, as below.
* **Python** (:func:`_loop`), for everything else: a user's own controller or plant (through the same
  protocols, at Python speed), the Exudyn plant, the vibration blocks (asmnn-plus, smc-id, ...), a controller
  that logs outputs of its own.

The results' ``info["loop"]`` says which one ran.
"""

from __future__ import annotations

import time
from itertools import chain
from operator import itemgetter
from typing import Callable, Protocol

import numpy as np
from numba import njit
from threadpoolctl import threadpool_limits

from . import interrupt
from .control.compiled import law_kernel, plus_reference_kernel
from .dynamics import _progress, plant_measure_kernel, plant_outputs_kernel
from .envelope import Envelope
from .errors import FlexrobotError, SimulationError
from .results import STATES_EVERY_S, Results
from .sensors import Measurement, Sensors, sensors_kernel
from .stepper import advance_held

#: control periods per call of the compiled loop: between calls the progress bar moves and a pending SIGINT /
#: SIGTERM stops the run
CHUNK_PERIODS = 250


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
    compiled = _compiled_parts(plant, controller, sensors, n, period)

    def results(status_text):
        if compiled is None:
            arrays = (np.array(log["t"]), np.array(log["tau"]).reshape(-1, 3), np.array(log["p"]).reshape(-1, 3),
                      np.array(log["pd"]).reshape(-1, 3), _columns(log["out"]), log["snap_t"], log["snap"])
        else:
            arrays = compiled.log.arrays()
            if compiled.law.outputs is not None:
                arrays[4].update(compiled.law.outputs(compiled.log.rows))
        t, tau, p, pd, columns, snap_t, snap = arrays
        res = Results(t, tau, p, pd,
                      info={**(info or {}), "controller": getattr(controller, "name", type(controller).__name__),
                            "measurement": controller.measurement, "control_rate_hz": float(controller.control_rate_hz),
                            "wall_s": time.perf_counter() - wall0, "status": status_text,
                            "loop": "python" if compiled is None else "compiled"})
        res.extra.update(columns)
        described = plant.description()
        if len(snap) and described is not None:
            res.states = {"t_s": np.array(snap_t), "q": np.array(snap), "rigid": described["rigid"]}
            res.config_toml = described["config_toml"]
        return res

    try:
        with threadpool_limits(limits=1, user_api="blas"):  # small matrices: BLAS threads only slow each step
            if compiled is None:
                _loop(plant, controller, sensors, trajectory, n, period, disturbance, envelope, log, bar)
            else:
                compiled.run(trajectory, disturbance, envelope, bar)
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


# -- the compiled loop -------------------------------------------------------------------------------------------

#: why the compiled loop stopped
_OK, _LAW_FAILED, _NONFINITE_TORQUE, _OUTSIDE, _STEP_FAILED = range(5)


def _compiled_parts(plant, controller, sensors, n, period):
    """The compiled loop of this run (:class:`_CompiledLoop`) if the plant, the sensors and the controller each
    offer a compiled form (``compiled``, not None) and the compiled law gives the controller's own time series
    (``outputs``) if it has them; else None (the Python loop)."""
    offers = [getattr(x, "compiled", None) for x in (plant, sensors, controller)]
    if any(offer is None for offer in offers):
        return None
    compiled_plant = offers[0](period)
    if compiled_plant is None:
        return None
    times = period * np.arange(n)
    law = offers[2](times)
    if law is None or (getattr(controller, "outputs", None) is not None and law.outputs is None):
        return None
    plant_times = (compiled_plant.steps_per_period * np.arange(n)) * compiled_plant.step_s
    n_strain = compiled_plant.measure[2].shape[0]
    sensor_args, sensors_finish = offers[1](plant_times, n_strain)
    reference = getattr(sensors, "reference", None)
    # the law's drive references move with it (a compensation at the estimated payload): sensors that read that
    # reference see them move, others (another reference) do not
    moves = law.reference is not None and reference is law.reference
    return _CompiledLoop(compiled_plant, sensor_args, sensors_finish, law, times, plant_times, period, reference, moves)


class _Log:
    """The compiled loop's preallocated log and how much of it is written."""

    def __init__(self, n, n_out, n_snap, n_q):
        self.t, self.tau, self.p, self.pd = np.zeros(n), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3))
        self.out, self.snap = np.zeros((n, n_out)), np.zeros((n_snap, n_q))
        self.rows, self.snaps, self.names, self.snap_t = 0, 0, (), np.zeros(0)

    def arrays(self):
        r = self.rows
        columns = {name: self.out[:r, j].copy() for j, name in enumerate(self.names)} if r else {}  # as _columns
        return (self.t[:r].copy(), self.tau[:r].copy(), self.p[:r].copy(), self.pd[:r].copy(), columns,
                self.snap_t[:self.snaps], self.snap[:self.snaps])


class _CompiledLoop:
    """One run of :func:`_loop_kernel` in chunks of :data:`CHUNK_PERIODS`, and what it leaves behind."""

    def __init__(self, plant, sensor_args, sensors_finish, law, times, plant_times, period, reference, moves):
        self.plant, self.sensor_args, self.sensors_finish, self.law = plant, sensor_args, sensors_finish, law
        self.moves = bool(moves)
        self.times, self.plant_times, self.period, self.reference = times, plant_times, period, reference
        n = len(times)
        self.snapshot_every = max(1, int(round(STATES_EVERY_S / period)))
        self.log = _Log(n, len(plant.output_names), (n + self.snapshot_every - 1) // self.snapshot_every,
                        plant.n_coordinates)
        self.log.names = plant.output_names
        self.log.snap_t = plant_times[::self.snapshot_every]

    def desired_positions(self, trajectory):
        """P_d (n, 3) at the plant's times: the reference's table if it follows this very trajectory (the same
        function of time), else the trajectory's positions (its ``states``)."""
        reference = self.reference
        if getattr(reference, "trajectory", None) is trajectory and hasattr(reference, "table"):
            return reference.table(self.plant_times)[3]
        return np.asarray(trajectory.states(self.plant_times)[0], dtype=float).reshape(-1, 3)

    def run(self, trajectory, disturbance, envelope, bar):
        """All periods, chunk by chunk; raises what the Python loop raises, the log kept up to there."""
        n, log, plant, law = len(self.times), self.log, self.plant, self.law
        log.pd[:] = self.desired_positions(trajectory)
        dist = (np.zeros((0, 3)) if disturbance is None else
                np.array([np.asarray(disturbance(t), dtype=float) for t in self.times]).reshape(-1, 3))
        names = plant.output_names
        tips = np.array([names.index(f"tip_deflection{i}_m") for i in (1, 2, 3)] if "tip_deflection1_m" in names
                        else [], dtype=np.int64)
        strain = names.index("strain_energy_J") if "strain_energy_J" in names else -1
        c = envelope.config
        limits = np.array([c.max_drive_torque_Nm, c.max_platform_error_m, c.max_tip_deflection_m,
                           c.max_strain_energy_J], dtype=float)
        steps, h = plant.steps_per_period, plant.step_s
        result = np.zeros(len(_RESULT), dtype=np.int64)
        result[_R_LAST_ADVANCE] = -1
        theta = np.zeros(3)  # the measured drive angles where the law failed
        k = 0
        try:
            while k < n:
                interrupt.poll()
                stop = min(n, k + CHUNK_PERIODS)
                _loop_kernel(k, stop, self.period, steps, h, plant.step, plant.measure, plant.outputs,
                             self.sensor_args, self.moves, law.code, law.tables, law.params, law.state, law.nominal,
                             law.plus, dist,
                             log.pd, limits, int(envelope.every), int(envelope._calls), tips, strain,
                             self.snapshot_every, log.t, log.tau, log.p, log.out, log.snap, theta, result)
                status, reached = int(result[_R_STATUS]), int(result[_R_PERIOD])
                log.rows, log.snaps = int(result[_R_ROWS]), int(result[_R_SNAPS])
                envelope._calls += (reached - k) + (status in (_OUTSIDE, _STEP_FAILED))
                bar.update(reached - k)
                if status == _LAW_FAILED:
                    law.refuse(theta)
                if status == _NONFINITE_TORQUE:
                    raise SimulationError(f"t = {self.times[reached]:.6g} s: the controller returned a non-finite "
                                          f"torque {log.tau[reached]}")
                if status == _OUTSIDE:
                    row = log.out[reached]
                    envelope._check(self.times[reached], log.tau[reached], log.p[reached], log.pd[reached],
                                    row[tips] if len(tips) else None, row[strain] if strain >= 0 else None)
                    raise SimulationError(f"t = {self.times[reached]:.6g} s: outside the envelope")
                if status == _STEP_FAILED:
                    break  # the plant's finish raises the stepper's error
                k = stop
        finally:
            calls = int(result[_R_CALLS])
            self.sensors_finish(calls)
            law.finish(calls, self.times)
            last = int(result[_R_LAST_ADVANCE])
            plant.finish(None if last < 0 else last * steps, int(result[_R_STEP_STATUS]))


#: the compiled loop's result array: status, the period reached (stopped at), rows and snapshots logged,
#: controller calls, the last period whose plant step was started, that step's status
_RESULT = ("status", "period", "rows", "snaps", "calls", "last_advance", "step_status")
_R_STATUS, _R_PERIOD, _R_ROWS, _R_SNAPS, _R_CALLS, _R_LAST_ADVANCE, _R_STEP_STATUS = range(len(_RESULT))


@njit(cache=True)
def _loop_kernel(k_start, k_stop, period, steps, h, step, measure, outputs, sensor_args, moves, code, tables, params,
                 state, nominal, plus, disturbance, pd, limits, envelope_every, envelope_calls, tips, strain_col, snapshot_every,
                 log_t, log_tau, log_p, log_out, log_snap, theta_failed, result):
    """Control periods k_start .. k_stop - 1 of the closed loop, in the order of :func:`_loop`: the plant's
    measurement at t_k (plant time k steps h), the sensors' read (against drive references that the law moves if
    ``moves``, ``plus_reference_kernel``), the controller's law at k T (``law_kernel``),
    the log (t, tau, P, the plant's outputs; P_d given), the envelope's check every ``envelope_every`` calls,
    the snapshot every ``snapshot_every`` periods, the plant's steps over the period with the torque (plus the
    disturbance's row k) held. ``result`` (:data:`_RESULT`) tells where and why it stopped."""
    drive_index, platform_start, strain_rows = measure
    mode, parameters, filters, noise, theta_d, theta_dot_d, p_d, p_dot_d, jac = sensor_args
    q, v = step[6], step[7]
    n_strain = strain_rows.shape[0]
    true = np.empty(12 + n_strain)
    tau = np.empty(3)
    held = np.empty((1, 3))
    result[_R_STATUS] = _OK
    for k in range(k_start, k_stop):
        result[_R_PERIOD] = k
        t_plant = (k * steps) * h
        t = k * period
        dt = 0.0 if k == 0 else t - (k - 1) * period
        plant_measure_kernel(q, v, drive_index, platform_start, strain_rows, true)
        if moves:  # the sensors read a reference that moves with the law
            plus_reference_kernel(code, k, t_plant, plus, theta_d[k], theta_dot_d[k])
        meas = sensors_kernel(mode, t_plant, true[0:3], true[3:6], true[6:9], true[9:12], true[12:], noise[k],
                              theta_d[k], theta_dot_d[k], p_d[k], p_dot_d[k], jac[k], parameters, filters)
        status = law_kernel(code, k, t, dt, meas, tables, params, state, nominal, plus, tau)
        result[_R_CALLS] = k + 1
        if status != 0:
            theta_failed[:] = meas[0:3]
            result[_R_STATUS] = _LAW_FAILED
            return
        if not (np.isfinite(tau[0]) and np.isfinite(tau[1]) and np.isfinite(tau[2])):
            log_tau[k] = tau
            result[_R_STATUS] = _NONFINITE_TORQUE
            return
        log_t[k] = t_plant
        log_tau[k] = tau
        log_p[k] = true[6:9]
        plant_outputs_kernel(q, outputs, log_out[k])
        result[_R_ROWS] = k + 1
        if (envelope_calls + k - k_start) % envelope_every == 0:
            outside = not max(abs(tau[0]), abs(tau[1]), abs(tau[2])) <= limits[0]
            e2 = 0.0
            for i in range(3):
                e2 += (true[6 + i] - pd[k, i]) ** 2
            outside = outside or not np.sqrt(e2) <= limits[1]
            for col in tips:
                outside = outside or not log_out[k, col] <= limits[2]
            if strain_col >= 0:
                outside = outside or not log_out[k, strain_col] <= limits[3]
            if outside:
                result[_R_STATUS] = _OUTSIDE
                return
        if k % snapshot_every == 0:
            log_snap[k // snapshot_every] = q
            result[_R_SNAPS] = k // snapshot_every + 1
        for i in range(3):
            held[0, i] = tau[i] + disturbance[k, i] if disturbance.shape[0] > 0 else tau[i]
        result[_R_LAST_ADVANCE] = k
        step_status = advance_held(step, k * steps, held, steps)
        if step_status != 0:
            result[_R_STEP_STATUS] = step_status
            result[_R_STATUS] = _STEP_FAILED
            return
    result[_R_PERIOD] = k_stop
