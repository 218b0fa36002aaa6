"""The closed-loop cases of the control sections of the report, computed as sweeps (no globals, no relaunch).

:class:`ControlRuns` states every case the control sections read (controllers x loads, the ablations, the
mass-error sweep, the open-loop feedforward, ...) as named groups of :func:`flexrobot.sweep.cases` and
runs them with :func:`flexrobot.sweep.run_cases` into ``OUT/sweeps/<robot>/`` (cached there: a rerun of the
report computes nothing new): every distinct case once (specs made :func:`canonical`, duplicates across
groups run once), all in one pool (their shared pretraining and tuning runs first), then one dataset per
group (``controllers.nc``, ``robustness.nc``, ...). Each section gets the
:class:`~flexrobot.results.Results` it asks for; the pretraining recordings and PID tunings are read back
from the shared cache. :class:`Settings` fixes the experiments' sizes: :data:`FULL` (``make paper``) or
:data:`FAST` (every section in about a minute).
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

from joblib import Memory

from ..config import default_config
from ..dynamics import PrescribedDriveRun
from ..errors import SimulationError
from ..control.excitation import validation_trajectory
from ..control.asmnn import DEFAULT_HIDDEN_UNITS
from ..results import write_netcdf
from ..runs import T_PID_TUNE_S, T_RECORD_S, RunSpec, Scenario, record_training_run, tune_pid_gains
from ..sweep import cases, collect, run_cases
from ..trajectories import paper_circle
from ..control.registry import CONTROLLERS as REGISTRY
from ..control.registry import controller_spec

#: Test runs: one revolution of the paper circle (omega = 2 rad/s).
T_TEST_S = 3.141592653589793
#: Payloads k x the links' total mass (paper Figs. 14-16).
LOADS = (0, 3, 5)
#: The nominal model's mass error of every run but the robustness sweep.
MASS_ERROR = 0.10
#: Robustness sweep: nominal mass errors, at load ROBUST_LOAD, for ROBUST_CONTROLLERS.
MASS_ERRORS = (0.0, 0.10, 0.20, 0.30)
ROBUST_LOAD = 0
ROBUST_CONTROLLERS = ("pid-ff", "ctc", "smc-bl", "asmnn")
#: The comparison table (every closed-loop controller of the registry x every load).
CONTROLLERS = tuple(n for n, row in REGISTRY.items() if row.kind == "controller")
#: The ablation: the ASMNN and each of its ablations ("asmnn-no-network" is the sliding mode with the ASMNN's
#: gains, i.e. smc-bl, and is not run twice).
ABLATIONS = ("asmnn",) + tuple(n for n, row in REGISTRY.items() if row.kind == "ablation")
#: The controllers whose tau_0 is computed from both nominal models (rigid and flexible, Eq. 12).
FEEDFORWARD_CONTROLLERS = ("pid-ff", "smc-bl", "asmnn")
#: Hidden units of Table 3, closed loop (network trained once, load HIDDEN_LOAD).
HIDDEN_UNITS = (3, 5, 7, 9)
HIDDEN_LOAD = 0.0
#: The paper's PID in the task-space reading (per-axis gains through the drive Jacobian), without / with tau_0.
TASK_PID = ("pid", "pid-ff")
#: Disturbance-rejection runs: amplitude (N m) and frequency (Hz) of Scenario's drive disturbance, at load 0.
DISTURBANCE_NM, DISTURBANCE_HZ = 10.0, 2.0
DISTURBANCE_CONTROLLERS = ("pid-ff", "ctc", "asmnn")
#: Figs. 11-13 on three plants: the rigid model (the paper's numerical model), ours and Exudyn (flexible).
PLANTS = ("flexrobot-rigid", "flexrobot", "exudyn")
#: The controllers that Table 5 and its fair baselines read (all the table2-as-printed robot computes).
TABLE5_CONTROLLERS = ("pid", "pid-ff", "pid-tuned", "ctc", "asmnn")


@dataclass(frozen=True)
class Settings:
    """How long and how many: the sizes of the report's experiments (:data:`FULL`, or :data:`FAST` to
    exercise every section in seconds).

    Attributes
    ----------
    t_test_s : float
        Length of every closed-loop test run on the paper circle (s).
    loads : tuple of float
        Payloads k (x the links' total mass) of the per-load tables.
    mass_errors : tuple of float
        Nominal mass errors of the robustness sweep (-).
    hidden_units : tuple of int
        Hidden units of Table 3 in closed loop.
    controllers, ablations : tuple of str
        Registry names of the comparison table and of the ablation table.
    t_record_s, t_tune_s : float
        Lengths of the pretraining recording and of each PID tuning run (s).
    elements : int or None
        Beam elements per driven link of the closed-loop plants (None: the configuration's).
    t_model_s : float
        Length of the prescribed-drive runs of the model and cross-check sections (s).
    t_spinup_s : float
        Length of the spin-up benchmark of the stiffening section (s).
    cross_check_loads : tuple of float
        Payloads k of the Exudyn cross-check.
    cross_check_meshes, sag_meshes : tuple of int
        Beam elements of the cross-check's mesh study and of its static sag's mesh convergence.
    t_pick_and_place_s : float
        Length of the vibration-control section's pick-and-place run (s; the file's motion lasts 3 s).

    Examples
    --------
    >>> FULL.loads, FULL.t_test_s == T_TEST_S, FAST.t_test_s < FULL.t_test_s
    ((0, 3, 5), True, True)
    """

    t_test_s: float = T_TEST_S
    loads: tuple = LOADS
    mass_errors: tuple = MASS_ERRORS
    hidden_units: tuple = HIDDEN_UNITS
    controllers: tuple = CONTROLLERS
    ablations: tuple = ABLATIONS
    t_record_s: float = T_RECORD_S
    t_tune_s: float = T_PID_TUNE_S
    elements: int | None = None
    t_model_s: float = 3.5
    t_spinup_s: float = 20.0
    cross_check_loads: tuple = (0, 3, 5)
    cross_check_meshes: tuple = (4, 8, 16)
    sag_meshes: tuple = (2, 4, 8, 16)
    t_pick_and_place_s: float = 3.0


#: The paper's experiments (``make paper``).
FULL = Settings()
#: Short runs, one load, a few controllers, a coarse mesh: every section and code path of the report in
#: about a minute (the numbers mean nothing; ``flexrobot paper --fast``, the test suite).
FAST = Settings(t_test_s=0.03, loads=(0,), mass_errors=(MASS_ERROR,), hidden_units=(3, 5),
                controllers=tuple(dict.fromkeys(TABLE5_CONTROLLERS + ROBUST_CONTROLLERS)), ablations=ABLATIONS[:3],
                t_record_s=0.05, t_tune_s=0.02,
                elements=2, t_model_s=0.02, t_spinup_s=0.2, cross_check_loads=(3,), cross_check_meshes=(2,),
                sag_meshes=(1, 2), t_pick_and_place_s=0.03)


def canonical(spec: RunSpec) -> RunSpec:
    """The one spec of a case among the specs that differ only in fields the case does not depend on: the
    default number of hidden units given explicitly, ``pretraining_load`` None (the test load's own robot: that
    load) or set for a controller without pretraining, ``feedforward`` of a controller without tau_0.

    Parameters
    ----------
    spec : RunSpec
        A case.

    Examples
    --------
    >>> a = RunSpec(controller="asmnn", load=0.0, pretraining_load=None, gains={"n_hidden": 5})
    >>> canonical(a) == RunSpec(controller="asmnn", load=0.0)
    True
    >>> canonical(RunSpec(controller="ctc", feedforward="flexible")) == RunSpec(controller="ctc")
    True
    """
    row = controller_spec(spec.controller)
    gains = dict(spec.gains)
    if gains.get("n_hidden") == DEFAULT_HIDDEN_UNITS:
        gains.pop("n_hidden")
    fields = {"gains": tuple(gains.items())}
    if "pretraining" not in row.needs:
        fields["pretraining_load"] = RunSpec.pretraining_load
    elif spec.pretraining_load is None:
        fields["pretraining_load"] = float(spec.robot().payload.load_factor)
    if "tau0" not in row.needs:
        fields["feedforward"] = RunSpec.feedforward
    return replace(spec, **fields)


class ControlRuns:
    """Every closed-loop case of the control sections, for one robot.

    Parameters
    ----------
    out : path
        The report's directory; the sweeps go to ``out/sweeps/<variant>``.
    variant : str
        The robot (``paper-robot`` or ``table2-as-printed``).
    workers : int
        Worker processes of the sweeps (the machine's cores by default).
    progress : bool
        Progress bars over the cases.
    settings : Settings
        The experiments' sizes (:data:`FULL` or :data:`FAST`).
    groups : sequence of str, optional
        The case groups (:meth:`groups`) this robot computes; default all (the table2-as-printed robot
        computes only ``table5``).

    Examples
    --------
    >>> import tempfile
    >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST, groups=("table5",), progress=False)
    >>> sorted({c["controller"] for c, _ in runs.grid()})
    ['asmnn', 'ctc', 'pid', 'pid-ff', 'pid-tuned']
    """

    def __init__(self, out, variant: str = "paper-robot", workers: int | None = None, progress: bool = True,
                 settings: Settings = FULL, groups=None):
        self.variant, self.settings = variant, settings
        self.config = default_config(variant)
        self.dir = Path(out) / "sweeps" / variant
        self.workers = workers or os.cpu_count() or 1
        self.progress = progress
        self.names = None if groups is None else tuple(groups)
        self.base = RunSpec(controller="pid", trajectory="paper-circle", t_end_s=settings.t_test_s,
                            mass_error=MASS_ERROR, config=self.config, elements=settings.elements,
                            t_record_s=settings.t_record_s, t_tune_s=settings.t_tune_s)
        self.stats = {"wall_s": 0.0, "cases": 0}
        self._ensured = False
        self._prescribed = {}
        self._results = {}

    def groups(self) -> dict:
        """name -> the group's (coordinates, RunSpec) grid, every spec :func:`canonical`.

        Examples
        --------
        >>> import tempfile
        >>> groups = ControlRuns(tempfile.mkdtemp(), settings=FAST).groups()
        >>> len(groups["plants"]), sorted(groups)[:3]
        (3, ['controllers', 'disturbance', 'feedforward'])
        """
        s = self.settings
        open_loop = [n for n, row in REGISTRY.items() if row.kind == "open-loop"]
        loads, me = list(map(float, s.loads)), [MASS_ERROR]
        groups = {
            "controllers": cases(self.base, controller=sorted(set(s.controllers) | set(s.ablations)
                                                                 - {"asmnn-no-network"}), load=loads, mass_error=me),
            "table5": cases(self.base, controller=list(TABLE5_CONTROLLERS), load=loads, mass_error=me),
            "robustness": cases(self.base, controller=list(ROBUST_CONTROLLERS), load=[float(ROBUST_LOAD)],
                                mass_error=list(s.mass_errors)),
            "feedforward": cases(self.base, controller=open_loop, load=[0.0], mass_error=me),
            "feedforward-flexible": cases(replace(self.base, feedforward="flexible"),
                                          controller=list(FEEDFORWARD_CONTROLLERS) + open_loop, load=loads,
                                          mass_error=me),
            "per-load-pretraining": cases(replace(self.base, pretraining_load=None), controller=["asmnn"],
                                          load=loads, mass_error=me),
            "hidden-units": [({"n_hidden": n, "trajectory": name}, spec)
                             for name, trajectory in (("paper-circle", "paper-circle"),
                                                      ("validation-lissajous", validation_trajectory()))
                             for n, spec in self.hidden_units(trajectory)],
            "task-pid": cases(replace(self.base, gains=(("gain_space", "task"),)), controller=list(TASK_PID),
                              load=loads, mass_error=me),
            "disturbance": cases(replace(self.base, scenario=Scenario(disturbance_Nm=DISTURBANCE_NM,
                                                                      disturbance_hz=DISTURBANCE_HZ)),
                                 controller=list(DISTURBANCE_CONTROLLERS), load=[0.0], mass_error=me),
            "plants": [({"engine": e}, replace(self.base, controller="asmnn", load=0.0, engine=e)) for e in PLANTS],
        }
        return {name: [(c, canonical(spec)) for c, spec in grid] for name, grid in groups.items()}

    def grid(self) -> list:
        """(coordinates, RunSpec) of every case this robot computes (its groups, duplicates included).

        Examples
        --------
        >>> import tempfile
        >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
        >>> len(runs.grid()) > len({spec.key() for _, spec in runs.grid()})   # groups share cases
        True
        """
        return [case for name, grid in self.groups().items() if self.names is None or name in self.names
                for case in grid]

    def hidden_units(self, trajectory):
        """(n, RunSpec) of the ASMNN with n hidden units along ``trajectory`` at HIDDEN_LOAD (trained once).

        Parameters
        ----------
        trajectory : str or Trajectory
            The test trajectory (the paper circle, or the validation trajectory that chooses n).

        Examples
        --------
        >>> import tempfile
        >>> [n for n, _ in ControlRuns(tempfile.mkdtemp(), settings=FAST).hidden_units("paper-circle")]
        [3, 5]
        """
        return [(n, canonical(replace(self.base, controller="asmnn", load=HIDDEN_LOAD, trajectory=trajectory,
                                      gains=(("n_hidden", n),)))) for n in self.settings.hidden_units]

    def ensure(self) -> None:
        """Compute every case of this robot's groups that is not computed yet, in one pool, and write each
        group's dataset (``<group>.nc``).

        Examples
        --------
        >>> import tempfile
        >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST, groups=())
        >>> runs.ensure(); runs.stats["cases"]     # no groups: nothing to compute
        0
        """
        if self._ensured:
            return
        wall0 = time.perf_counter()
        groups = {k: v for k, v in self.groups().items() if self.names is None or k in self.names}
        specs = {spec.key(): spec for grid in groups.values() for _, spec in grid}
        run_cases(self.dir, specs.values(), self.workers, progress=self.progress)
        for name, grid in groups.items():
            write_netcdf(collect(self.dir, grid), self.dir / f"{name}.nc")
        self._ensured = True
        self.stats["wall_s"] += time.perf_counter() - wall0
        self.stats["cases"] += len(specs)

    def run(self, name: str, load: float, mass_error: float = MASS_ERROR, **fields):
        """The results of ``name`` at ``load`` and ``mass_error`` on the paper circle.

        Parameters
        ----------
        name : str
            A registry name, or "prescribed" (:meth:`prescribed`).
        load : float
            Payload k (x the links' total mass).
        mass_error : float
            The nominal model's mass error (-).
        **fields
            Other RunSpec fields of the case (``feedforward``, ``pretraining_load``, ``gains``, ...).

        Examples
        --------
        A case that no group holds is computed on demand (here 3 ms of the open-loop feedforward):

        >>> import tempfile
        >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST, groups=(), progress=False, workers=1)
        >>> runs.run("feedforward", 0, t_end_s=0.003).summary()["samples"]
        3
        """
        if name == "prescribed":
            return self.prescribed(load)
        name = "smc-bl" if name == "asmnn-no-network" else name  # the same controller
        (_, spec), = cases(replace(self.base, **fields), controller=[name], load=[float(load)],
                           mass_error=[float(mass_error)])
        return self.results(spec)

    def results(self, spec: RunSpec):
        """The results of the case ``spec`` (computed with the groups, or on demand if none holds it).

        Parameters
        ----------
        spec : RunSpec
            The case (made :func:`canonical` here).

        Examples
        --------
        >>> import tempfile
        >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST, groups=(), progress=False, workers=1)
        >>> runs.results(replace(runs.base, controller="pid", t_end_s=0.002)).info["controller"]
        'pid'
        """
        from ..results import Results

        spec = canonical(spec)
        key = spec.key()
        if key in self._results:
            return self._results[key]
        path = self.dir / "cases" / key / "results.nc"
        if not path.exists():
            self.ensure()
        if not path.exists():  # a case of no group
            run_cases(self.dir, [spec], self.workers, progress=False)
        self._results[key] = Results.read_netcdf(path)
        return self._results[key]

    def prescribed(self, load: float):
        """The drives prescribed on the rigid inverse kinematics (no feedback; the motion of an ideal servo),
        on the paper circle for the test runs' length, on the plant of the case at ``load``.

        Parameters
        ----------
        load : float
            Payload k (x the links' total mass).

        Examples
        --------
        >>> import tempfile
        >>> runs = ControlRuns(tempfile.mkdtemp(), settings=FAST)
        >>> bool(runs.prescribed(0).t_s[-1] == FAST.t_test_s)
        True
        """
        if load not in self._prescribed:
            spec = replace(self.base, load=float(load))
            cfg = spec.plant_scenario().plant_config(spec.robot())
            try:
                self._prescribed[load] = PrescribedDriveRun(cfg, paper_circle(), self.settings.t_test_s).run()
            except SimulationError as err:
                if err.partial is None:
                    raise
                self._prescribed[load] = err.partial
        return self._prescribed[load]

    def tau0(self, feedforward: str):
        """(t_s, tau_0 (K, 3) N m) along the paper circle from the nominal model ``feedforward`` ("rigid" or
        "flexible"; the flexible one read from the sweeps' cache).

        Parameters
        ----------
        feedforward : {"rigid", "flexible"}
            The nominal model of tau_0 (Eq. 12).

        Examples
        --------
        >>> import tempfile
        >>> t, tau = ControlRuns(tempfile.mkdtemp(), settings=FAST, groups=()).tau0("rigid")
        >>> tau.shape == (len(t), 3)
        True
        """
        import numpy as np

        from ..runs import Run

        self.ensure()
        spec = replace(self.base, controller="pid-ff", feedforward=feedforward)
        table = Run(spec).feedforward_table(Memory(str(self.dir / "cache"), verbose=0))
        t = np.arange(int(round(spec.t_end_s / spec.step_s)) + 1) * spec.step_s
        return t, table.at(t)[0]

    def recording(self, load: float, mass_error: float = MASS_ERROR, trajectory=None) -> dict:
        """The pretraining recording of the ASMNN on the robot with payload ``load`` (see
        :func:`flexrobot.runs.record_training_run`), the one the cases read from the shared cache.

        Parameters
        ----------
        load : float
            Payload k of the recorded robot.
        mass_error : float
            The nominal model's mass error (-).
        trajectory : Trajectory, optional
            Another trajectory than the training one (e.g. the validation run of Table 4).

        Examples
        --------
        A recording simulates ``settings.t_record_s`` of the robot; the samples it holds (1 kHz):

        >>> FULL.t_record_s * 1000
        6000.0
        """
        self.ensure()
        memory = Memory(str(self.dir / "cache"), verbose=0)
        measurement = controller_spec("asmnn").measurement
        spec = replace(self.base, controller="asmnn", load=float(load), mass_error=mass_error,
                       pretraining_load=None).pretraining_spec()
        if trajectory is None:
            return memory.cache(record_training_run)(spec, measurement)
        return memory.cache(record_training_run)(spec, measurement, trajectory)

    def tuning(self, load: float, mass_error: float = MASS_ERROR):
        """The ``pid-tuned`` selection at ``load`` (see :func:`flexrobot.runs.tune_pid_gains`), from the shared
        cache.

        Parameters
        ----------
        load : float
            Payload k of the tuned robot.
        mass_error : float
            The nominal model's mass error (-).

        Examples
        --------
        Each tuning runs every PID candidate for ``settings.t_tune_s``:

        >>> FULL.t_tune_s, FAST.t_tune_s
        (2.0, 0.02)
        """
        self.ensure()
        memory = Memory(str(self.dir / "cache"), verbose=0)
        spec = replace(self.base, controller="pid-tuned", load=float(load), mass_error=mass_error)
        return tune_pid_gains(spec, controller_spec("pid-tuned").measurement, memory)
