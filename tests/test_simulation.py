"""The closed loop on the real (flexible) plant: every registry controller, an unknown payload, bad inputs.

Short runs (0.2 s of the paper circle, which starts with a velocity jump of 0.2 m/s along Y).
"""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control import CONTROLLER_NAMES, Reference, make_controller
from flexrobot.control.pid import PIDTuning
from flexrobot.errors import FlexrobotError
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.kinematics import Kinematics
from flexrobot.simulation import Scenario, build_controller, simulate_closed_loop, tuning_cost
from flexrobot.trajectories import paper_circle

T_END_S = 0.2


@pytest.fixture(scope="module")
def setup():
    cfg = default_config()
    traj = paper_circle()
    ref = Reference(Kinematics(cfg), traj)
    model = RigidModel(Scenario().nominal_config(cfg))
    return cfg, traj, ref, model


def kwargs_for(name, ref, model):
    kw = {"reference": ref}
    if name != "pid":
        kw["model"] = model
    if name in ("asmnn", "asmnn-no-sliding"):
        kw["weights"] = np.zeros((5, 3))
    if name == "pid-tuned":
        kw["bandwidth_hz"] = 6.0  # the rule alone, no tuning runs
    return kw


# the error bound of each controller over the first 0.2 s (mm): the paper-gain PID sags under gravity,
# the feedforward alone drifts; the others stay within the velocity jump's transient
BOUND_MM = {"feedforward": 60.0, "pid": 40.0, "pid-ff": 15.0}


class Spy:
    """Wraps a controller and records what the closed loop hands it."""

    def __init__(self, inner):
        self.inner = inner
        self.name = inner.name
        self.control_rate_hz = inner.control_rate_hz
        self.uses_platform_measurement = inner.uses_platform_measurement
        self.seen = []

    def reset(self):
        self.inner.reset()

    def torque(self, t, measurement):
        self.seen.append(measurement)
        return self.inner.torque(t, measurement)


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_every_controller_closes_the_loop_on_the_flexible_plant(name, setup):
    cfg, traj, ref, model = setup
    ctrl = Spy(make_controller(name, **kwargs_for(name, ref, model)))
    res = simulate_closed_loop(cfg, ctrl, traj, T_END_S, Scenario())
    assert res.info["status"] == "ok" and len(res.t_s) == int(round(T_END_S * 1000))
    dev = np.abs(res.deviation_mm)
    assert np.all(np.isfinite(dev)) and np.all(np.isfinite(res.tau_Nm))
    assert dev.max() < BOUND_MM.get(name, 5.0), dev.max(axis=0)
    assert np.abs(res.tau_Nm).max() < 500.0
    # the controller sees the encoders only (no platform: the registry defaults are encoder controllers)
    assert all(set(m) == {"t_s", "theta1_rad", "theta1_dot_rad_s"} for m in ctrl.seen)
    if name not in ("feedforward", "pid", "pid-ff"):
        assert dev[-50:].max() < 3.0  # the jump's transient is over


@pytest.mark.parametrize("name", ["asmnn-no-pretrain", "ctc", "pid-tuned"])
def test_an_unknown_payload_and_the_platform_measurement(name, setup):
    """Payload 3 x 10.8 kg on the plant, not in the nominal model; fused encoder + platform measurement."""
    cfg, traj, ref, model = setup
    inner = make_controller(name, **kwargs_for(name, ref, model), measurement="fused")
    ctrl = Spy(inner)
    res = simulate_closed_loop(cfg, ctrl, traj, T_END_S, Scenario(load_factor=3.0))
    assert res.info["status"] == "ok" and res.info["uses_platform_measurement"]
    assert set(ctrl.seen[0]) == {"t_s", "theta1_rad", "theta1_dot_rad_s", "platform_m", "platform_dot_m_s"}
    assert all(isinstance(v, (float, np.ndarray)) for v in ctrl.seen[0].values())  # numbers, no plant objects
    dev = np.abs(res.deviation_mm)
    assert np.all(np.isfinite(dev)) and dev.max() < 25.0
    assert np.abs(res.tau_Nm).mean() > 40.0  # the payload's weight is carried


def test_bad_inputs_raise(setup):
    cfg, traj, ref, model = setup
    with pytest.raises(FlexrobotError, match="unknown controller"):
        build_controller("lqr", cfg, Scenario(), traj)
    with pytest.raises(FlexrobotError, match="must be >= 0"):
        make_controller("pid-ff", reference=ref, model=model, kp_Nm_rad=-1.0)
    with pytest.raises(FlexrobotError, match="gamma"):
        make_controller("asmnn-no-pretrain", reference=ref, model=model, gamma_Nm_rad=-5.0)
    with pytest.raises(FlexrobotError, match="hidden units"):
        make_controller("asmnn-no-pretrain", reference=ref, model=model, n_hidden=0)
    with pytest.raises(FlexrobotError, match="measurement"):
        make_controller("smc", reference=ref, model=model, measurement="gps")
    fast = make_controller("smc", reference=ref, model=model, control_rate_hz=2000.0)
    with pytest.raises(FlexrobotError, match="above the simulation rate"):
        simulate_closed_loop(cfg, fast, traj, 0.01, Scenario(), step_s=1e-3)
    odd = make_controller("smc", reference=ref, model=model, control_rate_hz=300.0)
    with pytest.raises(FlexrobotError, match="whole multiple"):
        simulate_closed_loop(cfg, odd, traj, 0.01, Scenario(), step_s=1e-3)
    with pytest.raises(FlexrobotError, match="mass_error"):
        Scenario(mass_error=1.5).nominal_config(cfg)


def test_slower_control_rate_and_the_tuning_cost(setup):
    cfg, traj, ref, model = setup
    ctrl = make_controller("smc-bl", reference=ref, model=model, control_rate_hz=500.0, c_1_s=40.0, k2_1_s=60.0)
    res = simulate_closed_loop(cfg, ctrl, traj, 0.1, Scenario())
    assert len(res.t_s) == 50 and np.allclose(np.diff(res.t_s), 2e-3)
    assert res.info["control_rate_hz"] == 500.0
    cost = tuning_cost(res, tail_from_s=0.05)
    dev = res.deviation_mm
    expected = np.abs(dev).max() + 10.0 * np.sqrt(np.mean(dev[res.t_s >= 0.05] ** 2, axis=0)).max()
    assert cost == pytest.approx(expected)
    res.info["status"] = "diverged: test"
    assert tuning_cost(res) == float("inf")


def test_pid_tuned_accepts_a_tuning(setup):
    cfg, traj, ref, model = setup
    tuning = PIDTuning(np.full(3, 900.0), np.full(3, 3000.0), np.full(3, 40.0), 4.0, np.ones(3), True, "t")
    ctrl = make_controller("pid-tuned", reference=ref, model=model, tuning=tuning)
    np.testing.assert_array_equal(ctrl.kd, 40.0)


def test_settling_time_into_the_band():
    from flexrobot.simulation import settling_time

    t = np.linspace(0.0, 1.0, 11)
    assert settling_time(t, np.array([3, 2, 1, 0.6, 0.4, 0.3, 0.6, 0.2, 0.1, 0.1, 0.1])) == pytest.approx(0.7)
    assert settling_time(t, np.full(11, 0.1)) == 0.0
    assert settling_time(t, np.full(11, 2.0)) is None  # never settles
