"""The closed loop on the real (flexible) plant: every registry controller, an unknown payload, the loop's
timing contract, bad inputs. Short runs (0.2 s of the paper circle, which starts with a velocity jump of
0.2 m/s along Y)."""

import numpy as np
import pytest

from flexrobot.control import CONTROLLER_NAMES
from flexrobot.control.pid import PIDTuning
from flexrobot.control.registry import CONTROLLERS, make_controller
from flexrobot.errors import FlexrobotError
from flexrobot.runs import Run, RunSpec, Scenario
from flexrobot.simulation import closed_loop

T_END_S = 0.2

# observed over the first 0.2 s (mm): the peak platform error, and the peak over the last 50 ms. The paper-gain
# PID sags under gravity and the feedforward alone drifts (their errors still grow at 0.2 s); every other law
# is within the velocity jump's transient (0.84 mm) and has removed it by 0.15 s. The bounds are twice these.
OBSERVED_MM = {"feedforward": (36.1, 36.1), "pid": (18.4, 18.4), "pid-ff": (2.96, 2.90), "ctc": (0.843, 0.052),
               "smc": (0.847, 0.029), "smc-bl": (0.847, 0.057), "asmnn": (0.845, 0.037),
               "asmnn-no-network": (0.847, 0.057), "asmnn-no-pretrain": (0.845, 0.037),
               "asmnn-no-sliding": (0.875, 0.057), "asmnn-pure": (0.845, 0.021), "smc-id": (0.847, 0.057)}


class Spy:
    """Wraps a controller and records what the closed loop hands it (only the protocol's attributes)."""

    def __init__(self, inner):
        self.inner = inner
        self.name = inner.name
        self.control_rate_hz = inner.control_rate_hz
        self.measurement = inner.measurement
        self.seen = []

    def reset(self):
        self.inner.reset()

    def torque(self, t, measurement):
        self.seen.append((t, measurement))
        return self.inner.torque(t, measurement)


def case(name, **kw):
    needs = CONTROLLERS[name].needs
    gains = {"weights": np.zeros((5, 3)).tolist()} if "pretraining" in needs else {}
    if name == "pid-tuned":
        kw.setdefault("gains", ())
    return RunSpec(controller=name, t_end_s=T_END_S, gains=tuple(gains.items()), **kw)


# the rows with the compensation or the damping design cost seconds to build: one of them runs here
# (smc-id is the identification alone), asmnn-plus-no-network in tests/control/test_asmnn_plus.py
@pytest.mark.parametrize("name", [n for n in CONTROLLER_NAMES if n != "pid-tuned"
                                  and not {"deflection", "damping"} & set(CONTROLLERS[n].needs)])
def test_every_controller_closes_the_loop_on_the_flexible_plant(name):
    run = Run(case(name, measurement="encoders"))
    spy = Spy(run.controller)
    res = run.closed_loop(spy, run.reference, T_END_S)
    assert res.info["status"] == "ok" and len(res.t_s) == int(round(T_END_S * 1000))
    dev = np.abs(res.deviation_mm)
    assert np.all(np.isfinite(dev)) and np.all(np.isfinite(res.tau_Nm))
    peak, late = OBSERVED_MM[name]
    assert dev.max() < 2.0 * peak, dev.max(axis=0)
    assert dev[-50:].max() < 2.0 * late
    assert np.abs(res.tau_Nm).max() < 135.0  # N m; observed 14.7 (feedforward) to 66.1
    # an encoder controller is handed no platform measurement
    assert all(m.platform_m is None and m.error_rad is not None for _, m in spy.seen)


def test_the_loop_timing_contract():
    """Controller time = measurement time = k T, and the torque is held for exactly one period."""
    run = Run(RunSpec(controller="pid", t_end_s=0.02, control_rate_hz=500.0))
    spy = Spy(run.controller)
    res = run.closed_loop(spy, run.reference, 0.02)
    times = np.array([t for t, _ in spy.seen])
    np.testing.assert_allclose(times, 2e-3 * np.arange(10), atol=1e-12)
    np.testing.assert_allclose([m.t_s for _, m in spy.seen], times, atol=1e-12)
    np.testing.assert_allclose(res.t_s, times, atol=1e-12)

    class Step:
        name, control_rate_hz, measurement = "step", 500.0, "encoders"

        def reset(self):
            pass

        def torque(self, t, m):
            return np.full(3, 1.0 if t < 4e-3 - 1e-12 else 0.0)

    class Recorder:
        """A plant stub that records which torque it is advanced with, over which interval."""

        def __init__(self, plant):
            self.plant, self.calls = plant, []

        @property
        def t(self):
            return self.plant.t

        def reset(self, p0):
            self.plant.reset(p0)

        def advance(self, t_end_s, tau):
            self.calls.append((self.plant.t, t_end_s, np.array(tau)))
            self.plant.advance(t_end_s, tau)

        def measure(self):
            return self.plant.measure()

        def outputs(self):
            return {}

        def snapshot(self):
            return None

        def description(self):
            return None

    plant = Recorder(run.plant)
    plant.reset(run.trajectory.position(0.0))
    from flexrobot.sensors import Sensors

    closed_loop(plant, Step(), Sensors(run.scenario.sensors, 2e-3, run.reference), run.trajectory, 0.01)
    starts = np.array([c[0] for c in plant.calls])
    ends = np.array([c[1] for c in plant.calls])
    np.testing.assert_allclose(starts, 2e-3 * np.arange(5), atol=1e-12)
    np.testing.assert_allclose(ends - starts, 2e-3, atol=1e-12)
    assert [c[2][0] for c in plant.calls] == [1.0, 1.0, 0.0, 0.0, 0.0]


@pytest.mark.parametrize("name,observed_mm", [("asmnn-no-pretrain", 5.73), ("ctc", 4.07)])
def test_an_unknown_payload_and_the_fused_measurement(name, observed_mm):
    """Payload 3 x the links' mass on the plant, not in the nominal model; fused encoder + platform measurement."""
    run = Run(case(name, load=3.0, measurement="fused"))
    spy = Spy(run.controller)
    res = run.closed_loop(spy, run.reference, T_END_S)
    assert res.info["status"] == "ok" and res.info["measurement"] == "fused" and res.info["load_factor"] == 3.0
    assert run.nominal.config.payload.load_factor == 0.0 and run.plant.config.payload.load_factor == 3.0
    m = spy.seen[0][1]
    assert m.platform_m is not None and m.error_rad is not None
    dev = np.abs(res.deviation_mm)
    assert np.all(np.isfinite(dev)) and dev.max() < 2.0 * observed_mm
    assert 40.0 < np.abs(res.tau_Nm).mean() < 130.0  # the payload's weight is carried (observed 65 N m)


def test_the_payload_of_a_config_file_reaches_the_plant(tmp_path):
    from flexrobot.config import default_config

    spec = RunSpec(controller="pid", config=default_config().with_load(3.0))
    assert spec.robot().payload.load_factor == 3.0
    assert RunSpec(controller="pid", config=default_config().with_load(3.0), load=1.0).robot().payload.load_factor == 1.0


def test_bad_inputs_raise():
    with pytest.raises(FlexrobotError, match="unknown controller"):
        RunSpec(controller="lqr")
    with pytest.raises(FlexrobotError, match="unknown engine"):
        RunSpec(controller="pid", engine="adams")
    run = Run(RunSpec(controller="pid-ff", t_end_s=0.01))
    ref, model = run.reference, run.nominal
    with pytest.raises(FlexrobotError, match="must be >= 0"):
        make_controller("pid-ff", ref, model, kp_Nm_rad=-1.0)
    with pytest.raises(FlexrobotError, match="gamma"):
        make_controller("asmnn-no-pretrain", ref, model, gamma_Nm_rad=-5.0)
    with pytest.raises(FlexrobotError, match="hidden units"):
        make_controller("asmnn-no-pretrain", ref, model, n_hidden=0)
    with pytest.raises(FlexrobotError, match="measurement"):
        make_controller("smc", ref, model, measurement="gps")
    with pytest.raises(FlexrobotError, match="fixed by the name"):
        make_controller("asmnn-no-sliding", ref, model, k1_rad_s2=3.0)
    with pytest.raises(FlexrobotError, match="needs pretrained weights"):
        make_controller("asmnn", ref, model)
    with pytest.raises(FlexrobotError, match="above the simulation rate"):
        Run(RunSpec(controller="smc", control_rate_hz=2000.0, t_end_s=0.01))
    with pytest.raises(FlexrobotError, match="whole multiple"):
        Run(RunSpec(controller="smc", control_rate_hz=300.0, t_end_s=0.01))
    with pytest.raises(FlexrobotError, match="mass_error"):
        Scenario(mass_error=1.5)


def test_slower_control_rate():
    res = Run(RunSpec(controller="smc-bl", control_rate_hz=500.0, t_end_s=0.1,
                      gains=(("c_1_s", 40.0), ("k2_1_s", 60.0)))).run()
    assert len(res.t_s) == 50 and np.allclose(np.diff(res.t_s), 2e-3)
    assert res.info["control_rate_hz"] == 500.0


def test_pid_tuned_accepts_a_tuning():
    run = Run(RunSpec(controller="pid-ff", t_end_s=0.01))
    tuning = PIDTuning(np.full(3, 900.0), np.full(3, 3000.0), np.full(3, 40.0), 4.0, np.ones(3), True, "t")
    ctrl = make_controller("pid-tuned", run.reference, run.nominal, tuning=tuning)
    np.testing.assert_array_equal(ctrl.kd, 40.0)


def test_the_registry_is_the_only_list_of_controller_names():
    """No module but the registry spells out the controller names (the CLI, the sweep, the report read it)."""
    import pathlib
    import re

    import flexrobot

    root = pathlib.Path(flexrobot.__file__).parent
    names = [n for n in CONTROLLER_NAMES if "-" in n]  # the distinctive ones (8)
    offenders = []
    for path in root.rglob("*.py"):
        if path.name == "registry.py":
            continue
        text = path.read_text()
        listing = [n for n in names if re.search(rf'"{re.escape(n)}"', text)]
        if len(listing) > 4:  # a study may pick a few by name; a list of them is the registry's job
            offenders.append((path.name, listing))
    assert not offenders, offenders
