"""One closed-loop run, from its specification to its results: the configuration enters here, once.

A :class:`RunSpec` (frozen, hashable) says everything that makes a case: the robot, the payload, how the
plant differs from the controller's nominal model (:class:`Scenario`), the trajectory, the controller and
its parameters, the engine and the steps. :class:`Run` builds from it, once, the kinematics, the reference,
the nominal model, the feedforward table, the plant, the sensors and the controller (with its pretraining or
tuning, on trajectories that are not the test trajectory), and passes them down; :func:`simulate` runs it.

The payload has one route: it is the robot configuration's ``payload.load_factor`` (``RunSpec.load``
overrides it), the plant carries it, and the nominal model knows it only if ``nominal_knows_payload``.

Examples
--------
>>> spec = RunSpec(controller="pid-ff", load=3.0, t_end_s=0.01)
>>> spec.robot().payload.load_factor
3.0
>>> res = simulate(spec)
>>> res.info["status"], res.info["load_factor"]
('ok', 3.0)
"""

from __future__ import annotations

import hashlib
import json
import math
import pickle
from dataclasses import asdict, dataclass, field, is_dataclass, replace

import numpy as np

from . import __version__
from .config import RobotConfig, default_config
from .control import Reference, Tau0Table, tuning_trajectory
from .control.asmnn import DEFAULT_TRAINING_SAMPLES, asmnn_centers, fit_network, record_pretraining
from .control.excitation import training_trajectory
from .control.pid import PIDController, default_pid_candidates, select_tuning
from .control.rbf import N_INPUTS, PAPER_WIDTH, RBFNetwork
from .control.registry import controller_spec, make_controller
from .envelope import Envelope
from .errors import FlexrobotError, SimulationError
from .inverse_dynamics import RigidModel
from .kinematics import Kinematics
from .metrics import TAIL_FROM_S, closed_loop_figures, tuning_cost
from .sensors import SensorModel, Sensors
from .simulation import closed_loop, control_period
from .trajectories import trajectory_from

#: Length of the recording run of the offline training on the training trajectory (s): 6000 samples at
#: 1 kHz, of which NS = 5000 are drawn for training and the rest are held out (Table 4).
T_RECORD_S = 6.0
#: Length of each candidate run of the PID tuning on the jump-start tuning circle (s).
T_PID_TUNE_S = 2.0
#: Offline training of the network (Eq. 25): learning rate, momentum, steps.
TRAINING = {"eta": 0.2, "alpha": 0.8, "max_steps": 5000}
#: The nominal models the feedforward tau_0 (Eq. 12) can come from (see :mod:`flexrobot.control.feedforward`).
FEEDFORWARDS = ("rigid", "flexible")


@dataclass(frozen=True)
class Scenario:
    """How the plant differs from what the controller knows, and what the sensors add (SPEC section 4).

    Attributes
    ----------
    mass_error : float
        Relative error of the nominal masses and inertias: the nominal driving link, driven link and platform
        are ``1 + mass_error`` times the true ones, the intermediate link ``1 - mass_error``; in (-1, 1).
    nominal_knows_payload : bool
        Whether the nominal model includes the payload.
    drive_viscous_Nm_s_rad, drive_coulomb_Nm, passive_viscous_Nm_s_rad : float
        Joint friction of the plant (the nominal model has none).
    disturbance_Nm, disturbance_hz : float
        A disturbance torque on every drive, d_i(t) = A sin(2 pi f t + 2 pi i / 3) (N m, Hz).
    sensors : SensorModel
        Noise and filters of the sensors.

    Examples
    --------
    >>> Scenario(mass_error=0.2, nominal_knows_payload=True).drive_coulomb_Nm
    0.3
    >>> Scenario(mass_error=1.5)
    Traceback (most recent call last):
    ...
    flexrobot.errors.FlexrobotError: mass_error = 1.5: must be in (-1, 1)
    """

    mass_error: float = 0.10
    nominal_knows_payload: bool = False
    drive_viscous_Nm_s_rad: float = 0.5
    drive_coulomb_Nm: float = 0.3
    passive_viscous_Nm_s_rad: float = 0.01
    disturbance_Nm: float = 0.0
    disturbance_hz: float = 1.0
    sensors: SensorModel = field(default_factory=SensorModel)

    def __post_init__(self):
        if not -1.0 < self.mass_error < 1.0:
            raise FlexrobotError(f"mass_error = {self.mass_error!r}: must be in (-1, 1)")
        for key in ("drive_viscous_Nm_s_rad", "drive_coulomb_Nm", "passive_viscous_Nm_s_rad", "disturbance_Nm"):
            value = getattr(self, key)
            if not (math.isfinite(value) and value >= 0.0):
                raise FlexrobotError(f"{key} = {value!r}: must be finite and >= 0")

    def plant_config(self, config: RobotConfig) -> RobotConfig:
        """The true robot: the configuration (with its payload) and the scenario's joint friction.

        Parameters
        ----------
        config : RobotConfig
            The robot of the case.

        Examples
        --------
        >>> Scenario().plant_config(default_config()).friction.drive_viscous_Nm_s_rad
        0.5
        """
        friction = replace(config.friction, drive_viscous_Nm_s_rad=self.drive_viscous_Nm_s_rad,
                           drive_coulomb_Nm=self.drive_coulomb_Nm, passive_viscous_Nm_s_rad=self.passive_viscous_Nm_s_rad)
        return replace(config, friction=friction)

    def nominal_config(self, config: RobotConfig) -> RobotConfig:
        """What the controller believes: perturbed masses, the payload only if known, no friction.

        Parameters
        ----------
        config : RobotConfig
            The robot of the case (the true one).

        Examples
        --------
        >>> nominal = Scenario(mass_error=0.1).nominal_config(default_config().with_load(3.0))
        >>> nominal.platform.mass_kg, nominal.payload.load_factor   # 10 % heavier, payload unknown
        (1.1, 0.0)
        """
        e = self.mass_error

        def link(cfg, factor):
            return replace(cfg, mass_kg=cfg.mass_kg * factor, density_kg_m3=cfg.density_kg_m3 * factor)

        cfg = replace(
            config,
            driving_link=link(config.driving_link, 1 + e),
            intermediate_link=link(config.intermediate_link, 1 - e),
            driven_link=link(config.driven_link, 1 + e),
            platform=replace(config.platform, mass_kg=config.platform.mass_kg * (1 + e)),
        )
        # the payload is a multiple of the links' mass: keep the nominal payload mass equal to the true one
        load = config.payload.load_factor * config.total_link_mass_kg / cfg.total_link_mass_kg
        return cfg.with_load(load if self.nominal_knows_payload else 0.0)

    def disturbance(self, t_s: float) -> np.ndarray:
        """The disturbance torque (3,), N m, at ``t_s``.

        Parameters
        ----------
        t_s : float
            Time (s).

        Examples
        --------
        >>> Scenario(disturbance_Nm=1.0).disturbance(0.0).round(4) + 0.0
        array([ 0.   ,  0.866, -0.866])
        """
        phase = 2 * np.pi * self.disturbance_hz * t_s + 2 * np.pi * np.arange(3) / 3
        return self.disturbance_Nm * np.sin(phase)

    def describe(self, config: RobotConfig) -> str:
        """One paragraph saying how the plant differs from the nominal model (for every report).

        Parameters
        ----------
        config : RobotConfig
            The robot of the case (the true one).

        Examples
        --------
        >>> Scenario().describe(default_config())[:85]
        'Plant: flexible model (4 beam elements per driven link, full FE), payload 0 x 10.8 kg'
        """
        s = self.sensors
        return (
            f"Plant: flexible model ({config.fem.elements} beam elements per driven link, "
            f"{'full FE' if not config.fem.modes else f'{config.fem.modes} Craig-Bampton modes'}), payload "
            f"{config.payload.load_factor:g} x {config.total_link_mass_kg:g} kg, Rayleigh damping, drive friction "
            f"{self.drive_viscous_Nm_s_rad:g} N m s/rad + {self.drive_coulomb_Nm:g} N m Coulomb, passive joints "
            f"{self.passive_viscous_Nm_s_rad:g} N m s/rad"
            + (f", disturbance {self.disturbance_Nm:g} N m at {self.disturbance_hz:g} Hz" if self.disturbance_Nm else "")
            + f"; encoder noise {s.encoder_noise_rad:g} rad, platform measurement noise {s.platform_noise_m:g} m, "
            f"rates through a {s.velocity_filter_hz:g} Hz filter. "
            f"Nominal model (the controller's): rigid, masses off by ±{100 * self.mass_error:g} % "
            f"(driving, driven link and platform +, intermediate link -), "
            + ("payload known" if self.nominal_knows_payload else "payload unknown") + ", no friction."
        )


def _make_flexrobot_plant(config, p0_m, step_s, kinematics=None):
    from .dynamics import RobotPlant, RunOptions

    return RobotPlant(config, p0_m, options=RunOptions(step_s=step_s), kinematics=kinematics)


def _make_rigid_plant(config, p0_m, step_s, kinematics=None):
    from .dynamics import RobotPlant, RunOptions

    return RobotPlant(config, p0_m, rigid=True, options=RunOptions(step_s=step_s), kinematics=kinematics)


def _make_exudyn_plant(config, p0_m, step_s, kinematics=None):
    from .engines.exudyn_engine import ExudynPlant

    return ExudynPlant(config, step_s=step_s, p0=p0_m, kinematics=kinematics)


#: Engine name -> plant(config, p0_m, step_s, kinematics): the only list of engines ("flexrobot-rigid": our
#: model with rigid driven links, the paper's numerical model of Figs. 11-13). ``kinematics`` is the run's
#: one :class:`~flexrobot.kinematics.Kinematics` (None: the plant builds its own).
ENGINES = {"flexrobot": _make_flexrobot_plant, "flexrobot-rigid": _make_rigid_plant, "exudyn": _make_exudyn_plant}


@dataclass(frozen=True)
class RunSpec:
    """Everything that makes one closed-loop case (frozen and hashable: the key of the sweep's cache).

    Attributes
    ----------
    controller : str or callable
        A registry name (:data:`flexrobot.control.registry.CONTROLLERS`), or a user's controller factory
        ``factory(run) -> controller`` that receives the built :class:`Run` (its ``reference``, ``nominal``
        model, ``kinematics``, ``config``) and returns any object of the
        :class:`~flexrobot.control.base.ControllerProtocol`.
    trajectory : str or Trajectory
        A registry name, a trajectory file (.csv, .toml) or a Trajectory object.
    t_end_s : float
        Simulated time (s); default one revolution of the paper circle.
    load : float or None
        Payload on the plant, x the links' total mass; None: the configuration's.
    mass_error : float
        The nominal model's mass error (:class:`Scenario`).
    elements : int or None
        Beam elements per driven link of the plant; None: the configuration's.
    seed : int
        Seed of the measurement noise.
    gains : tuple of (str, value)
        The controller's own parameters, overriding the registry's defaults.
    measurement : str or None
        "encoders", "platform" or "fused"; None: the registry's default for the controller.
    engine : str
        Plant engine, one of :data:`ENGINES`.
    step_s, control_rate_hz : float
        Integrator step (s) and control rate (Hz); the period must be a whole number of steps.
    scenario : Scenario
        Friction, disturbance, sensors, and whether the nominal model knows the payload (``mass_error`` and
        ``seed`` above override its fields).
    config : RobotConfig or None
        The robot; None: the default (``paper-robot``).
    feedforward : {"rigid", "flexible"}
        The nominal model of tau_0 (Eq. 12) of every controller that uses it: the rigid model's inverse
        dynamics, or the drive torques of the nominal *flexible* robot along the desired drive angles
        (:func:`flexible_tau0_samples`; the paper's M0, C0, K0, G0). Pretraining and tuning runs use the rigid one.
    pretraining_load : float or None
        Payload (x the links' total mass) of the robot on which the network's pretraining run is recorded;
        default 0: the network is trained once, on the unloaded robot, without knowledge of the test load (the
        paper's experiment). None: on the test load's own robot (a variant that knows the load).
    t_record_s : float
        Length of the network's pretraining recording (s, :func:`record_training_run`); default
        :data:`T_RECORD_S`.
    t_tune_s : float
        Length of each candidate run of the PID tuning (s, :func:`pid_candidate_cost`); default
        :data:`T_PID_TUNE_S`.

    Examples
    --------
    >>> spec = RunSpec(controller="pid-ff", load=3.0, gains=[("kp", 100.0)])
    >>> spec.gains, spec == RunSpec(controller="pid-ff", load=3.0, gains={"kp": 100.0})
    ((('kp', 100.0),), True)
    """

    controller: str
    trajectory: object = "paper-circle"
    t_end_s: float = math.pi
    load: float | None = None
    mass_error: float = 0.10
    elements: int | None = None
    seed: int = 0
    gains: tuple = ()
    measurement: str | None = None
    engine: str = "flexrobot"
    step_s: float = 1e-3
    control_rate_hz: float = 1000.0
    scenario: Scenario = field(default_factory=Scenario)
    config: RobotConfig | None = None
    feedforward: str = "rigid"
    pretraining_load: float | None = 0.0
    t_record_s: float = T_RECORD_S
    t_tune_s: float = T_PID_TUNE_S

    def __post_init__(self):
        if self.feedforward not in FEEDFORWARDS:
            raise FlexrobotError(f"feedforward '{self.feedforward}': expected one of {', '.join(FEEDFORWARDS)}")
        if self.pretraining_load is not None and not (math.isfinite(self.pretraining_load)
                                                      and self.pretraining_load >= 0.0):
            raise FlexrobotError(f"pretraining_load = {self.pretraining_load!r}: must be finite and >= 0 (or None)")
        if isinstance(self.controller, str):
            controller_spec(self.controller)
        elif not callable(self.controller):
            raise FlexrobotError(f"controller {self.controller!r}: expected a registry name or a factory(run)")
        if self.engine not in ENGINES:
            raise FlexrobotError(f"unknown engine '{self.engine}' (known: {', '.join(ENGINES)})")
        for name in ("t_end_s", "t_record_s", "t_tune_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise FlexrobotError(f"{name} = {value!r}: must be finite and > 0")
        object.__setattr__(self, "gains", tuple(sorted(dict(self.gains).items())))

    def robot(self) -> RobotConfig:
        """The robot of this case (payload and mesh applied).

        Examples
        --------
        >>> RunSpec(controller="pid-ff", elements=2).robot().fem.elements
        2
        """
        cfg = self.config if self.config is not None else default_config()
        if self.load is not None:
            cfg = cfg.with_load(self.load)
        if self.elements is not None:
            cfg = cfg.with_fem(elements=self.elements)
        return cfg

    def plant_scenario(self) -> Scenario:
        """The scenario with this case's mass error and seed.

        Examples
        --------
        >>> s = RunSpec(controller="pid-ff", mass_error=0.2, seed=7).plant_scenario()
        >>> s.mass_error, s.sensors.seed
        (0.2, 7)
        """
        return replace(self.scenario, mass_error=self.mass_error, sensors=replace(self.scenario.sensors, seed=self.seed))

    def nominal_config(self) -> RobotConfig:
        """The controller's nominal robot of this case (:meth:`Scenario.nominal_config`).

        Examples
        --------
        >>> RunSpec(controller="pid", load=3.0).nominal_config().payload.load_factor  # the payload is unknown
        0.0
        """
        return self.plant_scenario().nominal_config(self.robot())

    def key(self) -> str:
        """A stable hash of the case (robot, scenario, trajectory, controller, numerics, flexrobot's version).

        Examples
        --------
        >>> a, b = RunSpec(controller="pid-ff"), RunSpec(controller="pid-ff", load=3.0)
        >>> len(a.key()), a.key() == RunSpec(controller="pid-ff").key(), a.key() == b.key()
        (16, True, False)
        """
        return _hash(self.describe())

    def training_spec(self) -> "RunSpec":
        """This case without what its pretraining or tuning does not depend on (test trajectory, duration, the
        controller and its parameters): the key under which the recording or the tuning is cached.

        Examples
        --------
        >>> a = RunSpec(controller="asmnn", trajectory="smooth-circle", t_end_s=3.5)
        >>> a.training_spec() == RunSpec(controller="pid-tuned").training_spec()
        True
        """
        return replace(self, controller="asmnn-no-pretrain", trajectory="paper-circle", t_end_s=1.0, gains=(),
                       measurement=None, feedforward="rigid", pretraining_load=None)

    def pretraining_spec(self) -> "RunSpec":
        """The key of the network's pretraining recording: :meth:`training_spec` on the robot with the
        pretraining load (``pretraining_load``; None: this case's load).

        Examples
        --------
        >>> RunSpec(controller="asmnn", load=5.0).pretraining_spec().load        # trained once, unloaded
        0.0
        >>> RunSpec(controller="asmnn", load=5.0, pretraining_load=None).pretraining_spec().load
        5.0
        """
        load = self.robot().payload.load_factor if self.pretraining_load is None else self.pretraining_load
        return replace(self.training_spec(), load=float(load))

    def describe(self) -> dict:
        """The case as plain data (for results' attributes and the cache key).

        Examples
        --------
        >>> d = RunSpec(controller="pid-ff", load=3.0).describe()
        >>> d["controller"], d["load_factor"], d["measurement"], d["engine"]
        ('pid-ff', 3.0, 'encoders', 'flexrobot')
        """
        return {
            "controller": _controller_label(self.controller), "trajectory": _trajectory_label(self.trajectory), "t_end_s": self.t_end_s,
            "load_factor": self.robot().payload.load_factor, "mass_error": self.mass_error, "seed": self.seed,
            "elements": self.robot().fem.elements, "modes": self.robot().fem.modes,
            "geometric_stiffening": self.robot().fem.geometric_stiffening, "gains": {k: _plain(v) for k, v in self.gains},
            "measurement": self.measurement or (controller_spec(self.controller).measurement
                                                if isinstance(self.controller, str) else None), "engine": self.engine,
            "step_s": self.step_s, "control_rate_hz": self.control_rate_hz, "feedforward": self.feedforward,
            "pretraining_load": self.pretraining_load, "t_record_s": self.t_record_s, "t_tune_s": self.t_tune_s,
            "scenario": _plain(asdict(self.scenario)), "robot_toml": self.robot().to_toml(),
            "flexrobot": __version__,
        }


def _versions() -> dict:
    """The versions of flexrobot and of the libraries its numbers come from."""
    from importlib.metadata import PackageNotFoundError, version

    out = {}
    for name in ("flexrobot", "numpy", "scipy", "numba", "exudyn"):
        try:
            out[name] = version(name)
        except PackageNotFoundError:
            out[name] = None
    return out


def _plain(value):
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, np.ndarray)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.floating, np.integer)):
        return value.item()
    return value


def _controller_label(controller) -> str:
    if isinstance(controller, str):
        return controller
    return f"{getattr(controller, '__module__', '')}.{getattr(controller, '__qualname__', repr(controller))}"


def _trajectory_label(trajectory) -> str:
    if isinstance(trajectory, str):
        return trajectory
    return repr(trajectory) if is_dataclass(trajectory) else hashlib.sha1(pickle.dumps(trajectory)).hexdigest()


def _hash(data: dict) -> str:
    return hashlib.sha1(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()[:16]


def network(n_hidden: int = 5) -> RBFNetwork:
    """The units of the ASMNN's network (default centres and width) with ``n_hidden`` hidden units.

    Parameters
    ----------
    n_hidden : int
        Hidden units per drive (-).

    Examples
    --------
    >>> network(7).n_hidden
    7
    """
    return RBFNetwork(N_INPUTS, n_hidden, PAPER_WIDTH, asmnn_centers(n_hidden))


def training_split(n: int):
    """Indices of the NS training samples (drawn with seed 0) and of the held-out rest, of ``n`` samples.

    Parameters
    ----------
    n : int
        Samples of the recording (-).

    Examples
    --------
    >>> train, held_out = training_split(6000)
    >>> len(train), len(held_out)
    (5000, 1000)
    """
    rng = np.random.default_rng(0)
    ns = min(DEFAULT_TRAINING_SAMPLES, n)
    train = np.sort(rng.choice(n, ns, replace=False))
    return train, np.setdiff1d(np.arange(n), train)


def fit_recording(recording: dict, n_hidden: int = 5, **train):
    """Offline training of a 5-n-1 network per drive on the NS training samples of a recording (Eqs. 24-25).

    Parameters
    ----------
    recording : dict
        ``x`` (N, 3, 5) inputs and ``targets`` (N, 3) in N m, as :func:`record_training_run` returns.
    n_hidden : int
        Hidden units per drive (-).
    **train
        Overrides of :data:`TRAINING` (``eta``, ``alpha``, ``max_steps``).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> recording = {"x": rng.uniform(-1, 1, (50, 3, 5)), "targets": np.zeros((50, 3))}
    >>> fit = fit_recording(recording, max_steps=10)
    >>> float(abs(fit.weights).max())   # nothing to learn: the weights stay zero
    0.0
    """
    train_idx, _ = training_split(len(recording["targets"]))
    return fit_network(network(n_hidden), recording["x"][train_idx], recording["targets"][train_idx],
                       n_samples=DEFAULT_TRAINING_SAMPLES, seed=0, **{**TRAINING, **train})


def pretrained_weights(spec: "RunSpec", measurement: str, n_hidden: int = 5, memory=None) -> np.ndarray:
    """The network's offline-trained weights (``n_hidden``, 3): :func:`fit_recording` of the pretraining
    recording of ``spec`` (:func:`record_training_run`, from ``memory`` if it holds it).

    Parameters
    ----------
    spec : RunSpec
        The pretraining case (:meth:`RunSpec.pretraining_spec`).
    measurement : str
        The measurement of the controller that uses the weights.
    n_hidden : int
        Hidden units per drive (-).
    memory : joblib.Memory, optional
        The cache of the recordings.

    Examples
    --------
    >>> spec = RunSpec(controller="asmnn", t_record_s=0.02, elements=2).pretraining_spec()
    >>> pretrained_weights(spec, "encoders", 3).shape     # (n_hidden, drives), from a 20 ms recording
    (3, 3)
    """
    recording = _cached(memory, record_training_run)(spec, measurement)
    return fit_recording(recording, n_hidden).weights


def cached_pretrained_weights(memory, spec: "RunSpec", measurement: str, n_hidden: int = 5) -> np.ndarray:
    """:func:`pretrained_weights`, computed once per (recording, ``n_hidden``) in ``memory`` (a sweep's cache:
    every case on the same recording reads the same fit instead of training the network again).

    Parameters
    ----------
    memory : joblib.Memory or None
        The cache (None: computed here).
    spec, measurement, n_hidden
        As :func:`pretrained_weights`.

    Examples
    --------
    >>> import tempfile, joblib
    >>> spec = RunSpec(controller="asmnn", t_record_s=0.02, elements=2).pretraining_spec()
    >>> memory = joblib.Memory(tempfile.mkdtemp(), verbose=0)
    >>> w = cached_pretrained_weights(memory, spec, "encoders", 3)
    >>> w.shape, bool((w == cached_pretrained_weights(memory, spec, "encoders", 3)).all())  # the second: read
    ((3, 3), True)
    """
    if memory is None:
        return pretrained_weights(spec, measurement, n_hidden)
    return memory.cache(pretrained_weights, ignore=["memory"])(spec, measurement, n_hidden, memory=memory)


class Run:
    """The built objects of one case: made once from a :class:`RunSpec`, passed down, never rebuilt.

    Parameters
    ----------
    spec : RunSpec
        The case.
    memory : joblib.Memory, optional
        Where the recordings of the pretraining and the PID tunings are cached (a sweep's cache).

    Attributes
    ----------
    config : RobotConfig
        The robot of the case (with its payload).
    scenario : Scenario
    kinematics, reference, nominal, plant, controller, sensors
        The built objects.

    Examples
    --------
    >>> run = Run(RunSpec(controller="pid-ff", load=3.0, t_end_s=0.005))
    >>> type(run.plant).__name__, run.controller.name, run.config.payload.load_factor
    ('RobotPlant', 'pid-ff', 3.0)
    """

    def __init__(self, spec: RunSpec, memory=None):
        self.spec = spec
        self.config = spec.robot()
        self.scenario = spec.plant_scenario()
        self.period_s = control_period(spec.control_rate_hz, spec.step_s)
        # one Kinematics for the reference, the nominal model and the plant: the nominal robot differs from the
        # true one in masses, payload and friction only (Scenario), never in geometry
        self.kinematics = Kinematics(self.config)
        self.trajectory = trajectory_from(spec.trajectory)
        self.kinematics.check_trajectory(self.trajectory, spec.t_end_s, self.period_s)
        self.reference = Reference(self.kinematics, self.trajectory)
        self.nominal = RigidModel(self.scenario.nominal_config(self.config), self.kinematics)
        self.plant = ENGINES[spec.engine](self.scenario.plant_config(self.config), self.trajectory.position(0.0),
                                          spec.step_s, self.kinematics)
        if not isinstance(spec.controller, str):  # a user's controller
            self.controller = spec.controller(self)
            return
        row = controller_spec(spec.controller)
        params = dict(spec.gains)
        params["control_rate_hz"] = spec.control_rate_hz
        params["measurement"] = spec.measurement or params.get("measurement", row.measurement)
        measurement = params["measurement"]
        shaper = params.pop("input_shaper", row.fixed.get("input_shaper"))
        if shaper is not None:  # the controller and the sensors follow the shaped reference; results keep P_d
            self.reference = Reference(self.kinematics, shaped_trajectory(self.trajectory, shaper, self.config))
        tau0 = self.feedforward_table(memory) if "tau0" in row.needs else None
        weights, tuning = params.pop("weights", None), None
        params.update(vibration_blocks(self, row.needs, memory, {**row.fixed, **params,
                                                                 **{k: row.fixed[k] for k in row.locked}}))
        if "pretraining" in row.needs and weights is None:
            weights = cached_pretrained_weights(memory, spec.pretraining_spec(), measurement,
                                                int(params.get("n_hidden", network().n_hidden)))
        if "tuning" in row.needs:
            tuning = tune_pid_gains(spec, measurement, memory)
        if weights is not None and "pretraining" not in row.needs:
            params["weights"] = weights  # an ablation's own initial weights
        self.controller = make_controller(spec.controller, self.reference, self.nominal, tau0,
                                          None if weights is None else np.asarray(weights, dtype=float), tuning, **params)

    def feedforward_table(self, memory=None) -> Tau0Table:
        """tau_0 (Eq. 12) along the case's trajectory from the nominal model ``spec.feedforward`` names.

        Parameters
        ----------
        memory : joblib.Memory, optional
            Cache of the nominal flexible run (``feedforward="flexible"``).

        Examples
        --------
        >>> run = Run(RunSpec(controller="pid-ff", t_end_s=0.01))
        >>> run.feedforward_table().source
        'rigid'
        """
        if self.spec.feedforward == "rigid":
            table = Tau0Table(self.reference, self.nominal)
            table.precompute(self.spec.t_end_s)
            return table
        tau = _cached(memory, flexible_tau0_samples)(self.spec.nominal_config(), self.spec.trajectory,
                                                     self.spec.t_end_s, self.spec.step_s)
        return Tau0Table.from_samples(self.reference, self.nominal, self.spec.step_s, tau)

    def closed_loop(self, controller, reference, t_end_s: float, progress: bool = False, desired=None):
        """Run ``controller`` along ``reference.trajectory`` on this case's plant (reset at its first point).

        Parameters
        ----------
        controller : ControllerProtocol
            Any controller (the case's own, or another one on the same plant).
        reference : flexrobot.control.Reference
            The desired motion.
        t_end_s : float
            Simulated time (s).
        progress : bool
            A progress bar over the control periods.
        desired : Trajectory, optional
            The trajectory logged as P_d (default the reference's; a deflection-compensating or shaped
            reference still reports the platform's error against the user's trajectory).

        Examples
        --------
        >>> run = Run(RunSpec(controller="pid-ff", t_end_s=0.005))
        >>> res = run.closed_loop(run.controller, run.reference, 0.003)
        >>> res.t_s
        array([0.   , 0.001, 0.002])
        """
        trajectory = reference.trajectory if desired is None else desired
        period = 1.0 / float(controller.control_rate_hz)
        instants = period * np.arange(int(round(t_end_s / period)) + 1)
        # the desired motion at the control instants, at once: a Reference's table, or the table of the Reference
        # that a wrapping one reads (the deflection-compensated reference's ``base``)
        tabulate = getattr(reference, "tabulate", None) or getattr(getattr(reference, "base", None), "tabulate", None)
        if tabulate is not None:
            tabulate(instants)
        self.plant.reset(trajectory.position(0.0))
        sensors = Sensors(self.scenario.sensors, self.period_s, reference, controller.measurement)
        disturbance = self.scenario.disturbance if self.scenario.disturbance_Nm else None
        info = {**self.info(), "trajectory": _trajectory_label(getattr(trajectory, "name", None) or trajectory)}
        return closed_loop(self.plant, controller, sensors, trajectory, t_end_s, disturbance, progress, info,
                           Envelope.of(self.config))

    def info(self) -> dict:
        """What produced the run (for the results' info).

        Examples
        --------
        >>> info = Run(RunSpec(controller="pid-ff", t_end_s=0.005)).info()
        >>> info["config"], info["controller"], info["scenario"][:22]
        ('paper-robot', 'pid-ff', 'Plant: flexible model ')
        """
        d = self.spec.describe()
        d.pop("robot_toml")
        d["config"] = self.config.name
        d["scenario"] = self.scenario.describe(self.config)
        d["versions"] = _versions()
        return d

    def run(self, progress: bool = False):
        """The test run: the controller along the case's trajectory (SimulationError keeps partial results).

        Parameters
        ----------
        progress : bool
            A progress bar over the control periods.

        Examples
        --------
        >>> res = Run(RunSpec(controller="pid-ff", t_end_s=0.005)).run()
        >>> res.info["status"], len(res.t_s), "strain_energy_J" in res.extra
        ('ok', 5, True)
        """
        try:
            # the controller's own reference (it may carry a deflection compensation), the case's P_d in the results
            res = self.closed_loop(self.controller, getattr(self.controller, "reference", self.reference),
                                   self.spec.t_end_s, progress, desired=self.trajectory)
        except SimulationError as err:
            if err.partial is not None:
                err.partial.info.update(closed_loop_figures(err.partial))
            raise
        res.info.update(closed_loop_figures(res))
        weights = getattr(self.controller, "weights", None)
        if weights is not None:
            res.info["weight_norms_Nm"] = [float(x) for x in np.linalg.norm(weights, axis=0)]
        return res


def vibration_blocks(run: "Run", needs, memory=None, params=None) -> dict:
    """The vibration and payload blocks a registry row needs (:mod:`flexrobot.control.asmnn_plus`), built from the
    nominal robot: ``regressor`` (the payload regressor along the reference), ``compensation`` (the quasi-static
    deflection compensation along the trajectory, cached), ``damping_gain`` (the strain-rate feedback designed
    on the nominal robot linearised at the trajectory's start, cached), ``friction`` (the drives' friction identified
    on the network's pretraining recording, :func:`identified_friction`, cached).

    Parameters
    ----------
    run : Run
        The built case (its reference, scenario and configuration).
    needs : tuple of str
        The registry row's needs ("payload", "deflection", "damping", "friction").
    memory : joblib.Memory, optional
        Cache of the compensation and the damping design.
    params : dict, optional
        The controller's parameters (the row's and the case's): the damping is designed on the servo as it runs
        (its rate split, :func:`~flexrobot.control.asmnn_plus.servo_rate_split`).

    Examples
    --------
    >>> sorted(vibration_blocks(Run(RunSpec(controller="pid-ff", t_end_s=0.01)), ("payload",)))
    ['regressor']
    """
    from .control.asmnn_plus import servo_rate_split
    from .control.payload_id import PayloadRegressor

    nominal = run.scenario.nominal_config(run.config)
    out = {}
    if "payload" in needs:
        out["regressor"] = Tau0Table(run.reference, PayloadRegressor(nominal, run.kinematics))
        out["regressor"].precompute(run.spec.t_end_s)
    if "deflection" in needs:
        out["compensation"] = _cached(memory, deflection_compensation)(nominal, run.reference.trajectory, run.spec.t_end_s)
    if "friction" in needs:
        measurement = (params or {}).get("measurement", "fused")
        identify = identified_friction if memory is None else memory.cache(identified_friction, ignore=["memory"])
        out["friction"] = identify(run.spec.pretraining_spec(), measurement, memory=memory)
    if "damping" in needs:
        sensors = run.scenario.sensors
        out["damping_gain"] = _cached(memory, strain_damping_gain)(nominal, tuple(run.trajectory.position(0.0)),
                                                                   run.period_s, sensors.velocity_filter_hz,
                                                                   sensors.strain_filter_hz,
                                                                   servo_rate_split(params or {}))
    return out


def identified_friction(spec: "RunSpec", measurement: str, memory=None):
    """The drives' friction identified on the pretraining recording of ``spec`` (:func:`record_training_run`, read
    from ``memory`` if the network's pretraining recorded it): the recording's targets (the torque the nominal model
    misses over each hold interval) against the training trajectory's drive rates and accelerations at the
    intervals' middles (:func:`~flexrobot.control.friction.identify_drive_friction`).

    Parameters
    ----------
    spec : RunSpec
        The pretraining case (:meth:`RunSpec.pretraining_spec`: the unloaded robot, the training trajectory).
    measurement : str
        The measurement of the controller (the recording's key, as the network's).
    memory : joblib.Memory, optional
        The cache of the recordings.

    Examples
    --------
    A call records :data:`T_RECORD_S` of the robot if the cache does not hold it (too long for an example):

    >>> identified_friction  # doctest: +ELLIPSIS
    <function identified_friction at ...>
    """
    from .control.friction import identify_drive_friction

    recording = _cached(memory, record_training_run)(spec, measurement)
    t_s = np.asarray(recording["t_s"], dtype=float)
    reference = Reference(Kinematics(spec.robot()), training_trajectory())
    middle = t_s + 0.5 / spec.control_rate_hz
    reference.tabulate(middle)
    motion = np.array([reference.joint(t)[1:] for t in middle])  # (N, 2, 3): rates, accelerations
    return identify_drive_friction(motion[:, 0], motion[:, 1], recording["targets"])


def deflection_compensation(nominal_config, trajectory, t_end_s: float):
    """:class:`~flexrobot.control.deflection.DeflectionCompensation` of the nominal robot along ``trajectory``.

    Parameters
    ----------
    nominal_config : RobotConfig
        The robot the controller knows (the payload it knows or has identified included).
    trajectory : Trajectory
        The desired platform trajectory.
    t_end_s : float
        How far along it (s).

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> from flexrobot.trajectories import smooth_circle
    >>> comp = deflection_compensation(default_config(), smooth_circle(), 0.05)
    >>> type(comp).__name__
    'DeflectionCompensation'
    """
    from .control.deflection import DeflectionCompensation

    return DeflectionCompensation(nominal_config, trajectory, t_end_s)


#: The sliding loop's equivalent drive stiffness and damping (N m/rad, N m s/rad: M0 c k2, M0 (c + k2) with the
#: defaults, docs/control.md) for the design of the strain-rate damping.
SERVO_EQUIVALENT = (6000.0, 130.0)


def strain_damping_gain(nominal_config, point_m, period_s: float = 1e-3, velocity_filter_hz: float = 200.0,
                        strain_filter_hz: float = 500.0, rate_split=None) -> np.ndarray:
    """K (3, 6) of the strain-rate damping, designed on the nominal robot without payload linearised at
    ``point_m`` under the sampled servo (the sliding loop's equivalent PD, the control period and the sensors'
    filters: :class:`~flexrobot.control.active_damping.SampledServoLoop`,
    :func:`~flexrobot.control.active_damping.design_strain_damping`).

    Parameters
    ----------
    nominal_config : RobotConfig
        The robot the controller knows (its payload is left out of the design).
    point_m : array_like (3,)
        Platform centre (m) of the linearisation.
    period_s : float
        The control period (s).
    velocity_filter_hz, strain_filter_hz : float
        The sensors' rate filter and the gauges' amplifier (Hz; :class:`~flexrobot.sensors.SensorModel`).
    rate_split : tuple, optional
        The servo's error-rate split (f_s Hz, beta, alpha) as the controller runs it
        (:func:`~flexrobot.control.asmnn_plus.servo_rate_split`); None: the sensors' rate.

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> strain_damping_gain(default_config().with_fem(elements=2), [0.1, 0.0, -0.7]).shape
    (3, 6)
    """
    from .control.active_damping import SampledServoLoop, design_strain_damping
    from .linearization import linearize
    from .system import RobotModel

    cfg = nominal_config.with_load(0.0)
    lin = linearize(cfg, np.asarray(point_m, dtype=float))
    loop = SampledServoLoop(lin, RobotModel.from_config(cfg).link, *SERVO_EQUIVALENT, period_s, velocity_filter_hz,
                            strain_filter_hz, rate_split=rate_split)
    return design_strain_damping(loop)[0]


def shaped_trajectory(trajectory, kind: str, config):
    """``trajectory`` through a ZV/ZVD shaper tuned to the robot's first elastic mode at its start point with the
    configuration's payload (the payload identified at rest, before the motion).

    Parameters
    ----------
    trajectory : Trajectory
        The desired platform trajectory.
    kind : {"zv", "zvd"}
        The shaper.
    config : RobotConfig
        The robot whose first mode the shaper cancels.

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> from flexrobot.trajectories import smooth_circle
    >>> shaped = shaped_trajectory(smooth_circle(), "zv", default_config().with_fem(elements=2))
    >>> bool(np.allclose(shaped.position(0.0), smooth_circle().position(0.0)))
    True
    """
    from .control.input_shaping import ShapedTrajectory, first_mode_hz, zero_vibration_shaper

    return ShapedTrajectory(trajectory, zero_vibration_shaper(first_mode_hz(config, trajectory.position(0.0)), kind=kind))


def _cached(memory, func):
    return func if memory is None else memory.cache(func)


def flexible_tau0_samples(nominal_config: RobotConfig, trajectory, t_end_s: float, step_s: float) -> np.ndarray:
    """tau_0 of the rigid-flexible coupled nominal model (paper Eq. 12 with K0): the drive torques (N m,
    (K, 3), at t_k = k ``step_s`` up to ``t_end_s``) of the nominal flexible robot whose drives are prescribed
    on theta_d(t), the rigid inverse kinematics of ``trajectory`` (a name, file or Trajectory): the
    multipliers of a :class:`~flexrobot.dynamics.PrescribedDriveRun` from its static equilibrium.

    Parameters
    ----------
    nominal_config : RobotConfig
        The controller's nominal robot.
    trajectory : str or Trajectory
        The desired platform trajectory.
    t_end_s, step_s : float
        Its length and the integrator step (s).

    Examples
    --------
    >>> from flexrobot.config import default_config
    >>> flexible_tau0_samples(default_config().with_fem(elements=2), "smooth-circle", 0.004, 1e-3).shape
    (5, 3)
    """
    from .dynamics import PrescribedDriveRun, RunOptions

    run = PrescribedDriveRun(nominal_config, trajectory_from(trajectory), t_end_s, options=RunOptions(step_s=step_s))
    return run.run().tau_Nm


def record_training_run(spec: RunSpec, measurement: str, trajectory=None) -> dict:
    """The untrained ASMNN on the training trajectory, recorded: the samples of the offline training.

    The run is on the case's plant (robot, payload, scenario) along
    :func:`~flexrobot.control.excitation.training_trajectory` (or ``trajectory``, e.g. the validation
    trajectory for held-out samples) for ``spec.t_record_s`` (default :data:`T_RECORD_S`), never the test
    trajectory.

    Parameters
    ----------
    spec : RunSpec
        The case (its robot, payload, scenario and numerics; not its trajectory or controller).
    measurement : str
        The measurement of the controller that will use the training ("encoders", "platform", "fused").
    trajectory : Trajectory, optional
        Another trajectory than the training one (e.g. the validation run of Table 4).

    Returns
    -------
    dict
        ``x`` (N, 3, 5) network inputs, ``targets`` (N, 3) the torque the nominal model misses (N m), ``t_s``
        (N,), and ``info`` (the run's summary).

    Examples
    --------
    A call simulates :data:`T_RECORD_S` of the robot (seconds of computing, too long for an example);
    what it runs:

    >>> from flexrobot.control.excitation import training_trajectory
    >>> T_RECORD_S, training_trajectory().name
    (6.0, 'training-lissajous')
    """
    trajectory = training_trajectory() if trajectory is None else trajectory
    case = Run(replace(spec.training_spec(), trajectory=trajectory, t_end_s=spec.t_record_s))
    done = {}

    def simulate(controller):
        try:
            done["results"] = case.closed_loop(controller, controller.reference, spec.t_record_s)
        except SimulationError as err:
            if err.partial is None:
                raise
            done["results"] = err.partial

    tau0 = Tau0Table(case.reference, case.nominal)
    tau0.precompute(spec.t_record_s)
    x, targets, t_s = record_pretraining(simulate, case.reference, case.nominal, measurement=measurement,
                                         control_rate_hz=spec.control_rate_hz, tau0=tau0)
    return {"x": x, "targets": targets, "t_s": t_s, "info": done["results"].summary()}


def pid_candidate_cost(spec: RunSpec, measurement: str, index: int) -> float:
    """The tuning cost (mm, :func:`~flexrobot.metrics.tuning_cost`) of candidate ``index`` of
    :func:`~flexrobot.control.pid.default_pid_candidates` on this case's plant along the jump-start tuning
    circle (inf if the run diverges).

    Parameters
    ----------
    spec : RunSpec
        The case (its robot, payload, scenario and numerics).
    measurement : str
        The PID's measurement ("encoders", "platform", "fused").
    index : int
        Index of the candidate in :func:`~flexrobot.control.pid.default_pid_candidates`.

    Examples
    --------
    A call simulates :data:`T_PID_TUNE_S` of the robot (seconds of computing, too long for an example);
    what it tries:

    >>> T_PID_TUNE_S, tuning_trajectory(jump_start=True).position(0.0)
    (2.0, array([ 0.08, -0.01, -0.66]))
    """
    trajectory = tuning_trajectory(jump_start=True)
    case = Run(replace(spec.training_spec(), trajectory=trajectory, t_end_s=spec.t_tune_s))
    gains = default_pid_candidates()[index]
    tau0 = Tau0Table(case.reference, case.nominal)
    tau0.precompute(T_PID_TUNE_S)
    ctrl = PIDController(case.reference, **gains, model=case.nominal, feedforward=True, tau0=tau0, measurement=measurement,
                         control_rate_hz=spec.control_rate_hz)
    try:
        res = case.closed_loop(ctrl, case.reference, spec.t_tune_s)
    except SimulationError as err:
        res = err.partial
    return float("inf") if res is None else tuning_cost(res, tail_from_s=TAIL_FROM_S)


def tune_pid_gains(spec: RunSpec, measurement: str, memory=None):
    """The ``pid-tuned`` gains of this case's plant: every candidate of
    :func:`~flexrobot.control.pid.default_pid_candidates` on the jump-start tuning circle (each run cached in
    ``memory``), the cheapest by :func:`~flexrobot.metrics.tuning_cost` wins.

    Parameters
    ----------
    spec : RunSpec
        The case.
    measurement : str
        The PID's measurement ("encoders", "platform", "fused").
    memory : joblib.Memory, optional
        Cache of the candidates' runs.

    Examples
    --------
    A call runs every candidate for :data:`T_PID_TUNE_S` (too long for an example); how many:

    >>> len(default_pid_candidates())
    8
    """
    cost = _cached(memory, pid_candidate_cost)
    costs = [cost(spec.training_spec(), measurement, j) for j in range(len(default_pid_candidates()))]
    return select_tuning(default_pid_candidates(), costs, trajectory_name=tuning_trajectory(jump_start=True).name)


def simulate(spec: RunSpec, memory=None, progress: bool = False):
    """Build and run one case (see :class:`Run`).

    Parameters
    ----------
    spec : RunSpec
        The case.
    memory : joblib.Memory, optional
        Cache of pretraining recordings and PID tunings.
    progress : bool
        A progress bar over the control periods.

    Returns
    -------
    Results
        With ``info["status"]`` "ok"; a diverged run raises SimulationError with the partial results.

    Examples
    --------
    >>> res = simulate(RunSpec(controller="pid-ff", trajectory="smooth-circle", t_end_s=0.004))
    >>> res.info["controller"], res.summary()["samples"]
    ('pid-ff', 4)
    """
    return Run(spec, memory).run(progress)


__all__ = ["ENGINES", "FEEDFORWARDS", "Run", "flexible_tau0_samples", "RunSpec", "Scenario", "cached_pretrained_weights", "fit_recording", "network", "pretrained_weights", "pid_candidate_cost", "record_training_run", "simulate",
           "training_split", "tune_pid_gains"]
