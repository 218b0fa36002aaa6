"""The compiled closed loop against the Python loop: the same run gives the same results (torques, platform,
the plant's outputs, the snapshots, the controllers' and sensors' state after it, the noise stream), the same
timing (controller and measurement at k T, the torque held one period), and the same stops (a non-finite
torque, the envelope, a failed step, a signal) with the same partial results. Each case runs twice, once on
each loop (``simulation._compiled_parts`` returning None forces the Python one)."""

import signal
import threading
import time

import numpy as np
import pytest

from flexrobot import interrupt, simulation
from flexrobot.config import EnvelopeConfig
from flexrobot.dynamics import RunOptions
from flexrobot.envelope import Envelope
from flexrobot.errors import Interrupted, SimulationError
from flexrobot.runs import Run, RunSpec, Scenario
from flexrobot.sensors import Sensors

T_END_S = 0.08
WEIGHTS = tuple(map(tuple, np.linspace(-2.0, 3.0, 15).reshape(5, 3)))  # a network that acts (N m)

# payload, the scenario's friction and sensor noise (its defaults) in every case; each controller on another
# measurement, a disturbance on one
CASES = {
    "ctc": dict(controller="ctc", load=3.0),
    "asmnn": dict(controller="asmnn", load=3.0, gains=(("weights", WEIGHTS),)),
    "pid-ff": dict(controller="pid-ff", load=3.0, scenario=Scenario(disturbance_Nm=2.0)),
    "asmnn-task": dict(controller="asmnn-no-pretrain", load=2.0, measurement="platform",
                       gains=(("trajectory_input", "task"), ("leakage_1_s", 0.1))),
    "smc": dict(controller="smc", load=1.0, measurement="encoders"),
    "feedforward": dict(controller="feedforward"),
    "ctc-rigid-plant": dict(controller="ctc", engine="flexrobot-rigid", load=2.0),
    "pid-task": dict(controller="pid", gains=(("gain_space", "task"), ("kp_Nm_rad", 2e4), ("kd_Nm_s_rad", 300.0),
                                              ("ki_Nm_rad_s", 100.0))),
}


def run_on(path, monkeypatch, spec, t_end_s=T_END_S, prepare=None):
    """(results or the SimulationError, the run) of ``spec`` on the ``path`` loop."""
    run = Run(spec)
    if prepare is not None:
        prepare(run)
    with monkeypatch.context() as m:
        if path == "python":
            m.setattr(simulation, "_compiled_parts", lambda *args: None)
        try:
            res = run.closed_loop(run.controller, run.reference, t_end_s)
        except SimulationError as err:
            res = err
    return res, run


def assert_same_results(a, b):
    assert a.info["loop"] == "python" and b.info["loop"] == "compiled"
    assert a.info["status"] == b.info["status"]
    np.testing.assert_array_equal(a.t_s, b.t_s)
    scale = max(1.0, float(np.abs(a.tau_Nm).max())) if len(a.tau_Nm) else 1.0
    np.testing.assert_allclose(b.tau_Nm, a.tau_Nm, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(b.p_m, a.p_m, rtol=0, atol=1e-12)
    np.testing.assert_allclose(b.pd_m, a.pd_m, rtol=0, atol=1e-15)
    assert list(a.extra) == list(b.extra)
    for key in a.extra:
        np.testing.assert_allclose(b.extra[key], a.extra[key], rtol=1e-12, atol=1e-15, err_msg=key)
    assert bool(a.states) == bool(b.states)
    if a.states:
        np.testing.assert_array_equal(a.states["t_s"], b.states["t_s"])
        np.testing.assert_allclose(b.states["q"], a.states["q"], rtol=0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("case", list(CASES))
def test_the_compiled_loop_gives_the_python_loops_results(case, monkeypatch):
    spec = RunSpec(t_end_s=T_END_S, **CASES[case])
    a, run_a = run_on("python", monkeypatch, spec)
    b, run_b = run_on("compiled", monkeypatch, spec)
    assert_same_results(a, b)
    assert len(b.t_s) == 80 and b.info["status"] == "ok"
    # what the run leaves behind: the plant's state and time, the controller's state
    assert run_a.plant.t == run_b.plant.t == pytest.approx(T_END_S)
    np.testing.assert_allclose(run_b.plant.state.q, run_a.plant.state.q, rtol=0, atol=1e-12)
    for name in ("weights", "_w_dot", "integral_rad_s", "last_s", "_t_prev_s", "_have_w_dot"):
        assert (getattr(run_a.controller, name, None) is None) == (getattr(run_b.controller, name, None) is None)
        if getattr(run_a.controller, name, None) is not None:
            np.testing.assert_allclose(getattr(run_b.controller, name), getattr(run_a.controller, name), rtol=0,
                                       atol=1e-12, err_msg=name)


def test_a_controller_of_ones_own_and_a_compiled_one_on_the_same_plant(monkeypatch):
    """A user's controller (no ``compiled``) runs on the Python loop; the registry's on the compiled one."""
    run = Run(RunSpec(controller="pid", t_end_s=0.01))

    class Mine:
        name, control_rate_hz, measurement = "mine", 1000.0, "encoders"

        def reset(self):
            pass

        def torque(self, t, m):
            return run.plant.holding_torques

    assert run.closed_loop(Mine(), run.reference, 0.01).info["loop"] == "python"
    assert run.closed_loop(run.controller, run.reference, 0.01).info["loop"] == "compiled"
    # a subclass with a law of its own is not the compiled law
    from flexrobot.control import PIDController

    class Doubled(PIDController):
        def torque(self, t, m):
            return 2.0 * super().torque(t, m)

    doubled = Doubled(run.reference)
    assert doubled.compiled(np.zeros(2)) is None
    assert run.closed_loop(doubled, run.reference, 0.01).info["loop"] == "python"


@pytest.mark.slow
def test_the_noise_stream_and_the_filters_continue_the_same(monkeypatch):
    """After the same run, both loops leave the sensors' generator and filters in the same place."""
    out = {}
    for path in ("python", "compiled"):
        run = Run(RunSpec(controller="ctc", t_end_s=0.05, load=3.0))
        sensors = Sensors(run.scenario.sensors, run.period_s, run.reference, "fused")
        run.plant.reset(run.trajectory.position(0.0))
        with monkeypatch.context() as m:
            if path == "python":
                m.setattr(simulation, "_compiled_parts", lambda *args: None)
            res = simulation.closed_loop(run.plant, run.controller, sensors, run.trajectory, 0.05)
        out[path] = (res, sensors._draw(5).copy(), sensors._state.copy())
    assert_same_results(out["python"][0], out["compiled"][0])
    np.testing.assert_array_equal(out["python"][1], out["compiled"][1])
    np.testing.assert_allclose(out["compiled"][2], out["python"][2], rtol=0, atol=1e-12)


@pytest.mark.slow
def test_the_pretraining_record_is_the_same(monkeypatch):
    """An ASMNN with ``record`` (the pretraining run) logs the same samples on both loops."""
    logs = []
    for path in ("python", "compiled"):
        def prepare(run):
            run.controller.record = True
        res, run = run_on(path, monkeypatch, RunSpec(controller="asmnn-no-pretrain", t_end_s=0.03), 0.03, prepare)
        assert res.info["loop"] == path
        logs.append(run.controller.log)
    assert len(logs[0]) == len(logs[1]) == 30
    for a, b in zip(*logs):
        assert a["t_s"] == b["t_s"]
        for key in ("x", "tau_Nm", "theta1_rad", "theta1_dot_rad_s"):
            np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-12)


@pytest.mark.slow
def test_the_timing_contract_on_the_compiled_loop(monkeypatch):
    """At 500 Hz on a 1 ms step: samples at k T, the torque held over [k T, (k + 1) T] (two plant steps), the
    plant at n T at the end; the same as the Python loop, whose timing tests/test_simulation.py checks
    through a recording plant."""
    spec = RunSpec(controller="pid", t_end_s=0.02, control_rate_hz=500.0)
    a, _ = run_on("python", monkeypatch, spec, 0.02)
    b, run = run_on("compiled", monkeypatch, spec, 0.02)
    np.testing.assert_allclose(b.t_s, 2e-3 * np.arange(10), atol=1e-12)
    assert run.plant.t == pytest.approx(0.02, abs=1e-12)
    assert_same_results(a, b)


def _stopped(res):
    assert isinstance(res, SimulationError), res
    return str(res), res.partial


def _same_stop(a, b):
    (msg_a, part_a), (msg_b, part_b) = _stopped(a), _stopped(b)
    assert msg_a == msg_b
    assert_same_results(part_a, part_b)
    return msg_b, part_b


@pytest.mark.slow
def test_a_non_finite_torque_stops_both_loops_at_the_same_period(monkeypatch):
    def prepare(run):  # tau_0 NaN at the 31st instant
        run.controller.tau0._values[30] = np.full(3, np.nan)
    spec = RunSpec(controller="pid-ff", t_end_s=0.05)
    msg, partial = _same_stop(run_on("python", monkeypatch, spec, 0.05, prepare)[0],
                              run_on("compiled", monkeypatch, spec, 0.05, prepare)[0])
    assert "non-finite torque" in msg and msg.startswith("t = 0.03 s") and len(partial.t_s) == 30


@pytest.mark.slow
def test_the_envelope_stops_both_loops_at_the_same_period(monkeypatch):
    # pushed off the path (tests/test_envelope.py's case): the platform error
    spec = RunSpec(controller="pid", trajectory="smooth-circle", t_end_s=0.3, scenario=Scenario(disturbance_Nm=500.0))
    msg, partial = _same_stop(run_on("python", monkeypatch, spec, 0.3)[0], run_on("compiled", monkeypatch, spec, 0.3)[0])
    assert "platform error" in msg and partial.summary()["status"] == "diverged" and len(partial.t_s) < 300
    # the elastic limits: strain energy and tip deflection, each a little above the start's
    run = Run(RunSpec(controller="ctc", t_end_s=0.1))
    out0 = run.plant.outputs()
    for limits, what in (({"max_strain_energy_J": 1.02 * out0["strain_energy_J"]}, "strain energy"),
                         ({"max_tip_deflection_m": 1.2 * out0["tip_deflection1_m"]}, "tip deflection")):
        stops = []
        for path in ("python", "compiled"):
            run = Run(RunSpec(controller="ctc", t_end_s=0.1))
            run.plant.reset(run.trajectory.position(0.0))
            sensors = Sensors(run.scenario.sensors, run.period_s, run.reference, run.controller.measurement)
            with monkeypatch.context() as m:
                if path == "python":
                    m.setattr(simulation, "_compiled_parts", lambda *args: None)
                with pytest.raises(SimulationError) as err:
                    simulation.closed_loop(run.plant, run.controller, sensors, run.trajectory, 0.1,
                                           envelope=Envelope(EnvelopeConfig(**limits)))
            stops.append(err.value)
        msg, partial = _same_stop(*stops)
        assert what in msg and 0 < len(partial.t_s) < 100, msg


@pytest.mark.slow
def test_a_failed_plant_step_stops_both_loops_with_the_steppers_message(monkeypatch):
    def prepare(run):  # one Newton iteration per step cannot converge
        run.plant.options = RunOptions(step_s=run.plant.options.step_s, newton_max_iter=1)
    spec = RunSpec(controller="ctc", t_end_s=0.01)
    msg, partial = _same_stop(run_on("python", monkeypatch, spec, 0.01, prepare)[0],
                              run_on("compiled", monkeypatch, spec, 0.01, prepare)[0])
    assert msg.startswith("t = 0.001 s: Newton did not converge") and len(partial.t_s) == 1


@pytest.mark.slow
def test_a_signal_stops_the_compiled_loop_with_its_results():
    run = Run(RunSpec(controller="ctc", t_end_s=30.0))
    with interrupt.handling_signals():
        def send():
            while interrupt._State.last_poll == 0.0:
                time.sleep(0.01)
            time.sleep(0.3)
            signal.raise_signal(signal.SIGINT)
        threading.Thread(target=send, daemon=True).start()
        with pytest.raises(Interrupted) as err:
            run.closed_loop(run.controller, run.reference, 30.0)
    res = err.value.partial
    assert res.info["loop"] == "compiled" and res.summary()["status"] == "interrupted"
    assert 0 < len(res.t_s) < 30000 and len(res.t_s) % simulation.CHUNK_PERIODS == 0
    assert run.plant.t == pytest.approx(res.t_s[-1] + 1e-3)


SPLIT = (("rate_split_hz", 30.0), ("rate_split_high", 0.5), ("payload_boost_max", 1.5))
# asmnn-plus and its relatives (LAW_PLUS): every block in one case or another
PLUS_CASES = {
    # identification started from the sag (fused: the platform measured), compensation, strain-rate damping, network
    "asmnn-plus": dict(controller="asmnn-plus", load=3.0, gains=(("weights", WEIGHTS),)),
    # the error rate split with the payload boost, the encoders' error (no sag: the estimate starts at 0)
    "split-encoders": dict(controller="asmnn-plus-no-damping", load=2.0, measurement="encoders",
                           gains=(("weights", WEIGHTS),) + SPLIT),
    # identification alone, no network, the platform's error
    "smc-id": dict(controller="smc-id", load=3.0, measurement="platform"),
    # a known payload (no estimator) for the feedforward and the compensation
    "known-payload": dict(controller="asmnn-plus-no-id", load=3.0, gains=(("weights", WEIGHTS), ("payload_kg", 32.4))),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(PLUS_CASES))
@pytest.mark.parametrize("own_reference", [True, False], ids=["controller-reference", "base-reference"])
def test_the_plus_law_gives_the_python_loops_results(case, own_reference, monkeypatch, plus):
    """asmnn-plus's compiled law on both loops: the same results, payload estimate and state after the run; the sensors
    reading the controller's compensated reference (as ``Run.run``) or the run's own (its drive angles do not move)."""
    run = Run(RunSpec(t_end_s=T_END_S, **PLUS_CASES[case]))
    reference = run.controller.reference if own_reference else run.reference
    out = {}
    for path in ("python", "compiled"):
        with monkeypatch.context() as m:
            if path == "python":
                m.setattr(simulation, "_compiled_parts", lambda *args: None)
            res = run.closed_loop(run.controller, reference, T_END_S)
        out[path] = (res, plus.state(run.controller), run.plant.state.q.copy())
    (a, state_a, q_a), (b, state_b, q_b) = out["python"], out["compiled"]
    assert_same_results(a, b)
    assert len(b.t_s) == 80 and b.info["status"] == "ok"
    np.testing.assert_array_equal(q_b, q_a)
    assert list(state_a) == list(state_b)
    for name, value in state_a.items():
        np.testing.assert_array_equal(state_b[name], value, err_msg=name)
    if run.controller.estimator is not None:  # the estimate moved, and is in the results
        assert "payload_estimate_kg" in b.extra and np.ptp(b.extra["payload_estimate_kg"]) > 0.0
    if case == "asmnn-plus" and own_reference:  # the drive references that move with the estimate matter
        other = run.closed_loop(run.controller, run.reference, T_END_S)
        # 0.079 N m apart at 80 ms (the offsets ramp in over 0.5 s)
        assert other.info["loop"] == "compiled" and np.abs(other.tau_Nm - b.tau_Nm).max() > 0.04  # N m
