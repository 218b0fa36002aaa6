"""``flexrobot/FlexRobot-v0``: the closed loop of the flexible robot as a Gymnasium environment.

One step is one control period (``control_rate_hz``, 1 kHz by default) times ``frame_skip``: the action
is held over it (zero-order hold), as a digital controller's torque is. The plant is the closed-loop
plant of ``flexrobot simulate`` (flexible links, payload, joint friction, the scenario's disturbance),
observed through the same sensors (noisy encoders, filtered rates, optionally the platform position).
The spaces, the reward and the termination rules are written out in docs/gym.md.

Everything this module needs from the simulation is in :class:`ClosedLoopAdapter`, so that a change of
the simulation's API changes that class only.
"""

from __future__ import annotations

from dataclasses import fields

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..config import default_config
from ..errors import FlexrobotError, SimulationError, WorkspaceError
from ..kinematics import Kinematics
from ..trajectories import CircleTrajectory, HoldTrajectory, trajectory_from

#: Named trajectories of ``trajectory=`` besides :data:`flexrobot.trajectories.TRAJECTORIES`.
RANDOM_TRAJECTORY = "random-circle"

#: The distribution of ``trajectory="random-circle"``, drawn per reset: a smooth-start horizontal circle
#: about the Z axis with radius, angular rate and height uniform in these ranges (m, rad/s, m).
RANDOM_CIRCLE = {"radius_m": (0.02, 0.10), "omega_rad_s": (1.0, 3.0), "height_m": (-0.75, -0.65), "ramp_s": 0.5}

#: Physical bounds of the observation (a sensor's range; readings are clipped to it).
DRIVE_ANGLE_LIMIT_RAD = np.pi
DRIVE_RATE_LIMIT_RAD_S = 20.0
PLATFORM_RATE_LIMIT_M_S = 5.0
#: Default workspace box of the platform centre (m): leaving it ends the episode.
WORKSPACE_BOX_M = ((-0.4, 0.4), (-0.4, 0.4), (-1.1, -0.3))

#: Default weights of the reward terms (see :meth:`FlexRobotEnv.reward_terms`).
REWARD_WEIGHTS = {"tracking": 1.0, "vibration": 0.01, "torque": 0.01}

#: Default torque scale (N m) of a normalised action of 1: direct drive torques (the holding torque at 5x
#: payload is about 125 N m), or a residual on top of a base controller.
TORQUE_SCALE_NM = {"direct": 200.0, "residual": 10.0}


def _no_controller(run):
    """A controller factory for :class:`~flexrobot.runs.RunSpec` that builds none (the agent is the controller)."""
    return None


class ClosedLoopAdapter:
    """The closed-loop simulation as the environment uses it: plant, sensors, base controller.

    The only place that touches the simulation's API: a :class:`~flexrobot.runs.Run` built once per episode
    from a :class:`~flexrobot.runs.RunSpec` (the plant, the nominal model, the base controller and its
    pretraining), and :class:`~flexrobot.sensors.Sensors` between the plant and both the observation and the
    base controller (the same noise: one seed).

    Parameters
    ----------
    spec : flexrobot.runs.RunSpec
        The episode: robot, payload, scenario, trajectory, rates; its ``controller`` is the base controller
        (a registry name) or :func:`_no_controller`.

    Examples
    --------
    >>> from flexrobot.runs import RunSpec
    >>> loop = ClosedLoopAdapter(RunSpec(controller="ctc", trajectory="smooth-circle", t_end_s=0.01))
    >>> loop.t, type(loop.controller).__name__
    (0.0, 'ComputedTorqueController')
    """

    def __init__(self, spec):
        from ..runs import Run
        from ..sensors import Sensors

        self.run = Run(spec)
        self.scenario = self.run.scenario
        self.plant = self.run.plant
        self.controller = self.run.controller
        period = self.run.period_s
        # the desired motion at the episode's control instants in one pass (as Run.closed_loop does), for the
        # sensors' error: the same observations bit for bit, several times faster steps (docs/performance.md,
        # "Batched runs"). Not with a base controller: its
        # torques read the reference too, and from the table they differ in the last bits (an episode's reward by
        # ~6e-11), which would change the residual environment's episodes
        if self.controller is None:
            self.run.reference.tabulate(period * np.arange(int(round(spec.t_end_s / period)) + 1))
        # the observation's sensors read the platform too; the base controller gets its own error from the
        # same noisy readings (same seed, same draws)
        self.sensors = Sensors(self.scenario.sensors, period, self.run.reference, "platform")
        self.controller_sensors = None
        if self.controller is not None:
            self.controller.reset()
            self.controller_sensors = Sensors(self.scenario.sensors, period, self.run.reference,
                                              self.controller.measurement)

    @property
    def t(self) -> float:
        """The plant's time (s).

        Examples
        --------
        >>> from flexrobot.runs import RunSpec
        >>> loop = ClosedLoopAdapter(RunSpec(controller=_no_controller, trajectory="smooth-circle", t_end_s=0.01))
        >>> loop.advance(0.002, np.zeros(3))
        >>> loop.t
        0.002
        """
        return self.plant.t

    @property
    def model(self):
        """The plant's :class:`~flexrobot.system.RobotModel` (for the reward and the drawing only).

        Examples
        --------
        >>> from flexrobot.runs import RunSpec
        >>> loop = ClosedLoopAdapter(RunSpec(controller=_no_controller, trajectory="smooth-circle", t_end_s=0.01))
        >>> loop.model.n_coordinates
        87
        """
        return self.plant.model

    @property
    def q(self) -> np.ndarray:
        """The plant's generalized coordinates now (true state; for the reward and the drawing).

        Examples
        --------
        >>> from flexrobot.runs import RunSpec
        >>> loop = ClosedLoopAdapter(RunSpec(controller=_no_controller, trajectory="smooth-circle", t_end_s=0.01))
        >>> loop.q[loop.model.platform_slice].round(4) + 0.0   # platform centre (m)
        array([ 0.1,  0. , -0.7])
        """
        return self.plant.state.q

    @property
    def v(self) -> np.ndarray:
        """The plant's generalized velocities now (true state).

        Examples
        --------
        >>> from flexrobot.runs import RunSpec
        >>> loop = ClosedLoopAdapter(RunSpec(controller=_no_controller, trajectory="smooth-circle", t_end_s=0.01))
        >>> float(np.abs(loop.v).max())   # at rest at the start
        0.0
        """
        return self.plant.state.v

    def measure(self):
        """The sensors' reading (a :class:`~flexrobot.sensors.Measurement`): noisy encoders and platform
        centre, filtered rates; the base controller's sensors read the same sample.

        Examples
        --------
        >>> from flexrobot.runs import RunSpec
        >>> loop = ClosedLoopAdapter(RunSpec(controller=_no_controller, trajectory="smooth-circle", t_end_s=0.01))
        >>> loop.measure().platform_m.round(3) + 0.0
        array([ 0.1,  0. , -0.7])
        """
        true = self.plant.measure()
        self._true = true
        return self.sensors.read(true)

    def base_torque(self, t_s: float, measurement) -> np.ndarray:
        """The base controller's drive torques (N m); zeros without one.

        Parameters
        ----------
        t_s : float
            Time of the sample (s).
        measurement : Measurement
            The observation's reading (:meth:`measure`), re-read by the controller's own sensors.

        Examples
        --------
        >>> from flexrobot.runs import RunSpec
        >>> loop = ClosedLoopAdapter(RunSpec(controller=_no_controller, trajectory="smooth-circle", t_end_s=0.01))
        >>> loop.base_torque(0.0, loop.measure())
        array([0., 0., 0.])
        """
        if self.controller is None:
            return np.zeros(3)
        return np.asarray(self.controller.torque(t_s, self.controller_sensors.read(self._true)), dtype=float)

    def pretrained_params(self) -> dict:
        """What rebuilding the same base controller needs without its training run again.

        Examples
        --------
        >>> from flexrobot.runs import RunSpec
        >>> ClosedLoopAdapter(RunSpec(controller="ctc", trajectory="smooth-circle", t_end_s=0.01)).pretrained_params()
        {}
        """
        weights = getattr(self.controller, "initial_weights", None)
        return {} if weights is None else {"weights": np.array(weights).tolist()}

    def advance(self, t_end_s: float, tau_Nm) -> None:
        """Hold ``tau_Nm`` (plus the scenario's disturbance) until ``t_end_s``.

        Parameters
        ----------
        t_end_s : float
            Time to integrate to (s).
        tau_Nm : array_like (3,)
            Drive torques (N m).

        Examples
        --------
        >>> from flexrobot.runs import RunSpec
        >>> loop = ClosedLoopAdapter(RunSpec(controller=_no_controller, trajectory="smooth-circle", t_end_s=0.01))
        >>> loop.advance(0.001, np.zeros(3))   # no torque: the robot starts to fall
        >>> bool(loop.measure().platform_dot_m_s[2] < 0.0)
        True
        """
        self.plant.advance(t_end_s, self.held_torque(tau_Nm))

    def held_torque(self, tau_Nm) -> np.ndarray:
        """The torques (N m) the plant gets over the next interval: ``tau_Nm`` plus the scenario's disturbance now.

        Parameters
        ----------
        tau_Nm : array_like (3,)
            Drive torques (N m).

        Examples
        --------
        >>> from flexrobot.runs import RunSpec
        >>> loop = ClosedLoopAdapter(RunSpec(controller=_no_controller, trajectory="smooth-circle", t_end_s=0.01))
        >>> loop.held_torque([1.0, 2.0, 3.0])   # no disturbance in the default scenario
        array([1., 2., 3.])
        """
        return np.asarray(tau_Nm, dtype=float) + self.scenario.disturbance(self.plant.t)

    def attach(self, batch, index: int) -> None:
        """Hand the plant over to plant ``index`` of a :class:`~flexrobot.batch.PlantBatch` (loaded with its state):
        from now on the batch advances it (:class:`~flexrobot.envs.flexrobot_vector_env.FlexRobotVectorEnv`) and
        this adapter reads it there.

        Parameters
        ----------
        batch : PlantBatch
            Of this plant's model.
        index : int
            The plant's place in it.

        Examples
        --------
        >>> from flexrobot.batch import PlantBatch
        >>> from flexrobot.runs import RunSpec
        >>> loop = ClosedLoopAdapter(RunSpec(controller=_no_controller, trajectory="smooth-circle", t_end_s=0.01))
        >>> batch = PlantBatch([loop.plant])
        >>> loop.attach(batch, 0)
        >>> batch.advance(0.002, np.zeros((1, 3)))
        >>> loop.t   # s
        0.002
        """
        batch.load(index, self.plant)
        self.plant = batch.member(index)


def _uniform(rng, value):
    """``value`` itself, or a uniform sample if it is a (low, high) pair."""
    if np.ndim(value) == 0:
        return float(value)
    low, high = (float(x) for x in value)
    if not low <= high:
        raise FlexrobotError(f"range ({low}, {high}): low must be <= high")
    return float(rng.uniform(low, high))


class FlexRobotEnv(gym.Env):
    """The flexible parallel robot along a desired trajectory, controlled through its drive torques.

    Parameters
    ----------
    trajectory : str or Trajectory
        ``"smooth-circle"`` (default), ``"paper-circle"``, ``"hold"`` (stay at the circle's first point),
        ``"random-circle"`` (a new circle per reset from :data:`RANDOM_CIRCLE`), or a Trajectory object.
    payload : float or (float, float)
        Payload factor (x 10.8 kg), fixed or sampled uniformly per reset.
    episode_s : float
        Episode length (s): ``truncated`` when it is reached.
    control_rate_hz : float
        Control rate (Hz); one control period is ``frame_skip`` times shorter than one env step.
    frame_skip : int
        Control periods per step (the action is held over all of them).
    step_s : float
        Integrator step (s); the control period must be a whole multiple of it.
    base_controller : str or None
        Registry name (e.g. ``"ctc"``, ``"asmnn"``): the action is a residual added to its torque. An
        ``asmnn`` pretrains once, at the first reset (a closed-loop run of several seconds).
    torque_scale_Nm : float or None
        Torque of a normalised action of 1 (N m); default :data:`TORQUE_SCALE_NM`.
    platform_measurement : bool
        Whether the observation includes the measured platform position and velocity (a laser tracker).
    reward_weights : dict
        Weights of ``tracking``, ``vibration`` and ``torque`` (see :meth:`reward_terms`).
    workspace_box_m : ((x0, x1), (y0, y1), (z0, z1))
        Leaving this box (m) ends the episode.
    scenario : dict
        Further :class:`~flexrobot.runs.Scenario` or :class:`~flexrobot.sensors.SensorModel` fields (``mass_error``, ``disturbance_Nm``,
        ``encoder_noise_rad``, ...); ``load_factor`` and ``seed`` are the environment's.
    config : RobotConfig or None
        The robot (default: the SPEC's).
    render_mode : {"rgb_array", None}
        ``"rgb_array"``: :meth:`render` returns an image.

    Examples
    --------
    >>> env = FlexRobotEnv(episode_s=0.01)
    >>> obs, info = env.reset(seed=0)
    >>> obs.shape, env.action_space.shape
    ((24,), (3,))
    >>> obs, reward, terminated, truncated, info = env.step(np.zeros(3))
    >>> terminated, truncated, sorted(info)
    (False, False, ['reward_terms', 't_s', 'tau_Nm'])
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, trajectory="smooth-circle", payload=0.0, episode_s: float = 3.5,
                 control_rate_hz: float = 1000.0, frame_skip: int = 1, step_s: float = 1e-3,
                 base_controller: str | None = None, torque_scale_Nm: float | None = None,
                 platform_measurement: bool = True, reward_weights: dict | None = None,
                 workspace_box_m=WORKSPACE_BOX_M, scenario: dict | None = None, config=None,
                 render_mode: str | None = None):
        from ..runs import Scenario
        from ..sensors import SensorModel

        if render_mode not in (None, "rgb_array"):
            raise FlexrobotError(f"render_mode {render_mode!r}: expected 'rgb_array' or None")
        if int(frame_skip) < 1:
            raise FlexrobotError(f"frame_skip = {frame_skip}: must be >= 1")
        if not (episode_s > 0 and control_rate_hz > 0 and step_s > 0):
            raise FlexrobotError("episode_s, control_rate_hz and step_s must be > 0")
        ratio = 1.0 / (control_rate_hz * step_s)
        if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9:
            raise FlexrobotError(f"the control period 1/{control_rate_hz:g} Hz must be a whole multiple of the "
                                 f"step {step_s:g} s")
        known = ({f.name for f in fields(Scenario)} | {f.name for f in fields(SensorModel)} | {"elements"}) - {"sensors", "seed"}
        unknown = set(scenario or {}) - known
        if unknown:
            raise FlexrobotError(f"scenario: keys {sorted(unknown)} are unknown or set by the environment "
                                 f"(payload=, reset(seed=))")
        self.weights = {**REWARD_WEIGHTS, **(reward_weights or {})}
        if set(self.weights) != set(REWARD_WEIGHTS):
            raise FlexrobotError(f"reward_weights: known terms are {', '.join(REWARD_WEIGHTS)}")
        self.config = config if config is not None else default_config()
        self.kin = Kinematics(self.config)
        self.trajectory_option = trajectory
        self.payload_option = payload
        self.episode_s = float(episode_s)
        self.period_s = 1.0 / float(control_rate_hz)
        self.control_rate_hz = float(control_rate_hz)
        self.frame_skip = int(frame_skip)
        self.step_s = float(step_s)
        self.base_controller = base_controller
        self.torque_scale_Nm = float(torque_scale_Nm if torque_scale_Nm is not None else
                                     TORQUE_SCALE_NM["direct" if base_controller is None else "residual"])
        self.platform_measurement = bool(platform_measurement)
        self.box = np.array(workspace_box_m, dtype=float)
        self.scenario_fields = dict(scenario or {})
        self.render_mode = render_mode
        self._controller_params = {}
        self._loop = None
        self._trajectory = None

        names, low, high = [], [], []

        def add(prefix, unit, lo, hi):
            for i, axis in enumerate("123" if prefix.startswith(("theta", "tau")) else "xyz"):
                names.append(f"{prefix}{axis}_{unit}")
                low.append(lo[i] if np.ndim(lo) else lo)
                high.append(hi[i] if np.ndim(hi) else hi)

        add("theta1_", "rad", -DRIVE_ANGLE_LIMIT_RAD, DRIVE_ANGLE_LIMIT_RAD)
        add("theta1_dot_", "rad_s", -DRIVE_RATE_LIMIT_RAD_S, DRIVE_RATE_LIMIT_RAD_S)
        if self.platform_measurement:
            add("p", "m", self.box[:, 0], self.box[:, 1])
            add("p_dot", "m_s", -PLATFORM_RATE_LIMIT_M_S, PLATFORM_RATE_LIMIT_M_S)
        add("theta1_d_", "rad", -DRIVE_ANGLE_LIMIT_RAD, DRIVE_ANGLE_LIMIT_RAD)
        add("theta1_d_dot_", "rad_s", -DRIVE_RATE_LIMIT_RAD_S, DRIVE_RATE_LIMIT_RAD_S)
        add("pd", "m", self.box[:, 0], self.box[:, 1])
        add("pd_dot", "m_s", -PLATFORM_RATE_LIMIT_M_S, PLATFORM_RATE_LIMIT_M_S)
        if base_controller is not None:
            add("tau_base", "Nm", -TORQUE_SCALE_NM["direct"], TORQUE_SCALE_NM["direct"])
        #: Name (with unit) of each observation entry.
        self.observation_names = tuple(names)
        self.observation_space = spaces.Box(np.array(low, dtype=np.float32), np.array(high, dtype=np.float32),
                                            dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(3,), dtype=np.float32)

    # -- episode ----------------------------------------------------------------------------------
    def _draw_trajectory(self, option):
        if option is None:
            option = self.trajectory_option
        if not isinstance(option, str):
            return option
        if option == RANDOM_TRAJECTORY:
            d = RANDOM_CIRCLE
            return CircleTrajectory(radius_m=_uniform(self.np_random, d["radius_m"]),
                                    omega_rad_s=_uniform(self.np_random, d["omega_rad_s"]),
                                    height_m=_uniform(self.np_random, d["height_m"]), ramp_s=d["ramp_s"],
                                    name=RANDOM_TRAJECTORY)
        if option == "hold":
            return HoldTrajectory(point_m=tuple(trajectory_from("smooth-circle").position(0.0)))
        return trajectory_from(option)

    def reset(self, *, seed=None, options=None):
        """Start an episode at rest in static equilibrium at the trajectory's first point.

        ``options`` may set ``trajectory`` and ``payload`` (as the constructor's) for this episode. ``info``
        has ``payload`` (this episode's factor), ``trajectory`` (its name) and ``privileged``: the plant's
        truth that no real controller has (the drive torques that hold the start), for diagnostics.

        Parameters
        ----------
        seed : int, optional
            Seed of the episode's draws (trajectory, payload, noise).
        options : dict, optional
            ``trajectory`` and ``payload`` for this episode.

        Examples
        --------
        >>> env = FlexRobotEnv(episode_s=0.01, payload=(0.0, 3.0))
        >>> obs, info = env.reset(seed=1, options={"payload": 5.0})
        >>> info["payload"], info["trajectory"]
        (5.0, 'smooth-circle')
        """
        from ..runs import RunSpec, Scenario
        from ..sensors import SensorModel

        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - {"trajectory", "payload"}
        if unknown:
            raise FlexrobotError(f"reset options {sorted(unknown)}: known are trajectory, payload")
        self._trajectory = self._draw_trajectory(options.get("trajectory"))
        self._desired = self._tabulate(self._trajectory)
        load = _uniform(self.np_random, options.get("payload", self.payload_option))
        if load < 0:
            raise FlexrobotError(f"payload {load}: must be >= 0")
        noise_seed = int(self.np_random.integers(2**31))
        fields_ = dict(self.scenario_fields)
        sensor_keys = {f.name for f in fields(SensorModel)}
        sensors = SensorModel(**{k: v for k, v in fields_.items() if k in sensor_keys})
        scenario = Scenario(**{k: v for k, v in fields_.items() if k not in sensor_keys | {"elements", "mass_error"}},
                            sensors=sensors)
        spec = RunSpec(controller=self.base_controller or _no_controller, trajectory=self._trajectory,
                       t_end_s=self.episode_s, load=load, mass_error=fields_.get("mass_error", 0.10),
                       elements=fields_.get("elements"), seed=noise_seed, control_rate_hz=self.control_rate_hz,
                       step_s=self.step_s, gains=tuple(self._controller_params.items()), scenario=scenario,
                       config=self.config)
        self._loop = ClosedLoopAdapter(spec)
        self._controller_params = self._loop.pretrained_params()
        self._k = 0  # control periods done
        self._path = [self._loop.q[self._loop.model.platform_slice].copy()]
        self._meas = self._loop.measure()
        self._base = self._loop.base_torque(0.0, self._meas)
        info = {"t_s": 0.0, "payload": load, "trajectory": getattr(self._trajectory, "name", "custom"),
                "privileged": {"holding_torque_Nm": self._loop.plant.holding_torques.copy()}}
        return self._observation(), info

    def _tabulate(self, trajectory):
        """Desired drive angles, rates and platform centre, velocity on the control grid (the whole episode
        checked against the workspace and the singularities first; a bad one is refused, naming the instant)."""
        times, theta, theta_dot, _ = self.kin.joint_trajectories(trajectory, self.episode_s, self.period_s)
        p, p_dot, _ = (np.asarray(s, dtype=float).reshape(len(times), 3) for s in trajectory.states(times))
        return theta[:, :, 0], theta_dot[:, :, 0], p, p_dot

    #: The platform is checked against the workspace box every control period, and against the mechanism's
    #: reach and singularities (the inverse kinematics) every this many periods.
    CHECK_EVERY = 10

    def step(self, action):
        """Hold the drive torques of ``action`` for ``frame_skip`` control periods; the Gymnasium 5-tuple.

        Parameters
        ----------
        action : array_like (3,)
            Normalised drive torques in [-1, 1] (x ``torque_scale_Nm``), clipped; a residual on the base
            controller's torque if there is one.

        Examples
        --------
        >>> env = FlexRobotEnv(episode_s=0.002)
        >>> _ = env.reset(seed=0)
        >>> _ = env.step(np.zeros(3))
        >>> obs, reward, terminated, truncated, info = env.step(np.zeros(3))
        >>> truncated, info["t_s"]   # the episode's end
        (True, 0.002)
        """
        a = self._begin_step(action)
        for _ in range(self.frame_skip):
            tau = self._period_torque(a)
            try:
                self._loop.advance((self._k + 1) * self.period_s, tau)
            except SimulationError as err:
                self._reason = f"diverged: {err}"
                break
            if self._end_period():
                break
        return self._step_result(a)

    # A step in its phases, in this order (FlexRobotVectorEnv advances its plants between them, in one batch):
    # _begin_step, then per control period _period_torque, the plant's advance, _end_period (until it says stop
    # or frame_skip periods are done; a failed advance sets _reason instead), then _step_result.
    def _begin_step(self, action) -> np.ndarray:
        """The step's normalised action, clipped to [-1, 1]."""
        if self._loop is None:
            raise FlexrobotError("call reset() before step()")
        self._reason = None
        self._tau = self._base
        return np.clip(np.asarray(action, dtype=float).reshape(3), -1.0, 1.0)

    def _period_torque(self, a) -> np.ndarray:
        """The drive torques (N m) of the next control period: the base controller's plus the scaled action."""
        self._tau = self._base + self.torque_scale_Nm * a
        return self._tau

    def _end_period(self) -> bool:
        """After the plant has advanced one control period: the path, the failure checks, the next measurement
        and base torque; True if the step must end now (a failure, in ``_reason``, or the episode's end)."""
        self._k += 1
        self._path.append(self._loop.q[self._loop.model.platform_slice].copy())
        self._reason = self._failure()
        if self._reason is not None:
            return True
        self._meas = self._loop.measure()
        self._base = self._loop.base_torque(self._k * self.period_s, self._meas)
        return self._k * self.period_s >= self.episode_s - 1e-9

    def _step_result(self, a):
        """The Gymnasium 5-tuple of the step that has ended."""
        reason = self._reason
        terms = self.reward_terms(a) if reason is None else None
        reward = -sum(self.weights[k] * v for k, v in terms.items()) if terms else -self.TERMINAL_PENALTY
        truncated = reason is None and self._k * self.period_s >= self.episode_s - 1e-9
        info = {"t_s": self._k * self.period_s, "tau_Nm": np.array(self._tau), "reward_terms": terms}
        if reason is not None:
            info["termination_reason"] = reason
        return self._observation(), float(reward), reason is not None, truncated, info

    #: Reward of the step that ends an episode by divergence or a workspace exit.
    TERMINAL_PENALTY = 100.0

    def _failure(self):
        """Why the episode must end now (a workspace exit or a divergence), or None."""
        q, model = self._loop.q, self._loop.model
        p = q[model.platform_slice]
        if not np.all(np.isfinite(q)):
            return "diverged: non-finite state"
        outside = (p < self.box[:, 0]) | (p > self.box[:, 1])
        if outside.any():
            return f"workspace exit: platform at ({', '.join(f'{x:.4g}' for x in p)}) m left the workspace box"
        if self._k % self.CHECK_EVERY == 0:
            try:
                self.kin.inverse(p)
            except WorkspaceError as err:
                return f"workspace exit: {err}"
        rates = np.abs(self._loop.v[model.drive_indices])
        if np.any(rates > DRIVE_RATE_LIMIT_RAD_S):
            return f"diverged: a drive turns at {rates.max():.3g} rad/s (limit {DRIVE_RATE_LIMIT_RAD_S:g})"
        return None

    def reward_terms(self, action) -> dict:
        """The reward's terms (each >= 0; reward = -sum of weight x term), from the plant's true state.

        tracking : |P - P_d| of the platform centre (mm)
        vibration : RMS over the three driven links of the elastic tip deflection rate (mm/s)
        torque : mean of the squared normalised action (dimensionless, in [0, 1])

        Parameters
        ----------
        action : array_like (3,)
            The normalised action.

        Examples
        --------
        >>> env = FlexRobotEnv(episode_s=0.01)
        >>> _ = env.reset(seed=0)
        >>> env.reward_terms(np.array([1.0, 0.0, -1.0]))["torque"]
        0.6666666666666666
        """
        q, v, model = self._loop.q, self._loop.v, self._loop.model
        p = q[model.platform_slice]
        pd = self._desired[2][self._k]
        tip_rate = model.tip_deflection(v)
        return {"tracking": 1e3 * float(np.linalg.norm(p - pd)),
                "vibration": 1e3 * float(np.sqrt(np.mean(np.sum(tip_rate**2, axis=1)))),
                "torque": float(np.mean(np.asarray(action, dtype=float) ** 2))}

    def _observation(self) -> np.ndarray:
        m, k = self._meas, self._k
        parts = [m.theta1_rad, m.theta1_dot_rad_s]
        if self.platform_measurement:
            parts += [m.platform_m, m.platform_dot_m_s]
        parts += [table[k] for table in self._desired]
        if self.base_controller is not None:
            parts.append(self._base)
        obs = np.concatenate(parts).astype(np.float32)
        return np.clip(obs, self.observation_space.low, self.observation_space.high)

    # -- rendering --------------------------------------------------------------------------------
    def render(self):
        """An RGB image (H x W x 3, uint8) of the robot now, with the desired and actual path.

        Examples
        --------
        >>> env = FlexRobotEnv(episode_s=0.01, render_mode="rgb_array")
        >>> _ = env.reset(seed=0)
        >>> image = env.render()
        >>> image.ndim, image.shape[2], image.dtype
        (3, 3, dtype('uint8'))
        """
        if self.render_mode != "rgb_array" or self._loop is None:
            return None
        from ..animation import render_rgb

        return render_rgb(self._loop.model, self._loop.q, self._desired[2], np.array(self._path),
                          time_s=self._k * self.period_s)

    def close(self):
        """End the episode and drop the simulation (``reset`` starts a new one).

        Examples
        --------
        >>> env = FlexRobotEnv(episode_s=0.01)
        >>> _ = env.reset(seed=0)
        >>> env.close()
        >>> env.step(np.zeros(3))
        Traceback (most recent call last):
        ...
        flexrobot.errors.FlexrobotError: call reset() before step()
        """
        self._loop = None
