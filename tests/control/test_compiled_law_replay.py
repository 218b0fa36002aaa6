"""The compiled PID, CTC and sliding-mode (ASMNN) laws (``law_kernel``) against the controllers' Python ``torque``,
without a plant: two identical controllers, the same synthetic measurements at t = k 1 ms, one through ``torque``,
the other through ``law_kernel`` with the compiled loop's measurement vector; the same torques bit for bit and the
same state after ``finish``. Fast with NUMBA_DISABLE_JIT=1 (tools/mutation.toml lists it for control/compiled.py;
tests/control/test_compiled_laws.py checks the Python laws on a recorded closed loop).
"""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control import Reference
from flexrobot.control.asmnn import ASMNN
from flexrobot.control.compiled import (BOUNDARY_LAYER, K1, K2, LAW_CTC, LAW_PID, LAW_SLIDING, compiled_law,
                                        law_kernel)
from flexrobot.control.ctc import ComputedTorqueController
from flexrobot.control.pid import PIDController
from flexrobot.control.sliding_mode import SlidingModeController
from flexrobot.errors import WorkspaceError
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.kinematics import Kinematics
from flexrobot.sensors import Measurement
from flexrobot.trajectories import paper_circle

N_CALLS = 30
WEIGHTS = np.linspace(-2.0, 3.0, 15).reshape(5, 3)  # N m: a network that acts


@pytest.fixture(scope="module")
def parts():
    cfg = default_config()
    reference = Reference(Kinematics(cfg), paper_circle())
    reference.tabulate(1e-3 * np.arange(N_CALLS + 1))  # as Run.closed_loop before a run
    nominal = RigidModel(cfg)
    return cfg, reference, nominal, SlidingModeController(reference, nominal).tau0


def measurements(reference, n=N_CALLS):
    """Synthetic reads at t = k 1 ms: theta = theta_d + e, e and e_dot of a few mrad (and mrad/s)."""
    out = []
    for k in range(n):
        t = k * 1e-3
        theta, theta_dot, _ = reference.joint(t)
        e = 1e-3 * np.array([1.0, -2.0, 0.5]) * np.sin(0.3 * k + 0.2)
        e_dot = 1e-2 * np.array([-1.0, 0.5, 2.0]) * np.cos(k)
        out.append(Measurement(t, theta + e, theta_dot + e_dot, error_rad=e, error_dot_rad_s=e_dot))
    return out


def assert_same(python, compiled, names):
    for name in names:
        a, b = getattr(python, name), getattr(compiled, name)
        assert (a is None) == (b is None), name
        if a is not None:
            np.testing.assert_array_equal(b, a, err_msg=name)


PID_CASES = {
    "drive": dict(kp_Nm_rad=[100.0, 150.0, 100.0], ki_Nm_rad_s=5e3, kd_Nm_s_rad=48.0),
    "drive-feedforward": dict(kp_Nm_rad=[100.0, 150.0, 100.0], ki_Nm_rad_s=5e3, kd_Nm_s_rad=48.0, feedforward=True),
    "task-feedforward": dict(kp_Nm_rad=4e4, ki_Nm_rad_s=2e5, kd_Nm_s_rad=300.0, feedforward=True, gain_space="task"),
}


@pytest.mark.parametrize("case", list(PID_CASES))
def test_compiled_pid_gives_the_python_torques_and_integral(parts, replay, case):
    cfg, reference, nominal, tau0 = parts
    kwargs = dict(PID_CASES[case])
    if kwargs.get("feedforward"):
        kwargs["tau0"] = tau0
    python, compiled = (PIDController(reference, model=nominal, **kwargs) for _ in range(2))
    want, got, law, _ = replay.law(python, compiled, measurements(reference), LAW_PID)
    assert np.abs(want).max() > 0.1  # N m
    np.testing.assert_array_equal(got, want)
    assert_same(python, compiled, ("integral_rad_s", "_t_prev_s"))
    assert np.abs(python.integral_rad_s).max() > 0.0


def test_compiled_ctc_gives_the_python_torques(parts, replay):
    """Each controller with its own nominal model (the forward kinematics warm-starts from the model's last
    platform centre)."""
    cfg, reference, _, _ = parts
    python, compiled = (ComputedTorqueController(reference, RigidModel(cfg)) for _ in range(2))
    want, got, law, _ = replay.law(python, compiled, measurements(reference), LAW_CTC)
    assert np.abs(want).max() > 1.0
    np.testing.assert_array_equal(got, want)
    assert_same(python, compiled, ("_t_prev_s",))


def test_compiled_ctc_reports_a_failed_forward_kinematics(parts, replay):
    """Drive angles no platform closes: the law returns the model's status, ``refuse`` raises its error."""
    cfg, reference, _, _ = parts
    python, compiled = (ComputedTorqueController(reference, RigidModel(cfg)) for _ in range(2))
    m = measurements(reference, 1)[0]
    bad = Measurement(0.0, m.theta1_rad + 3.0, m.theta1_dot_rad_s, error_rad=m.error_rad,
                      error_dot_rad_s=m.error_dot_rad_s)
    with pytest.raises(WorkspaceError):
        python.torque(0.0, bad)
    law = compiled.compiled(np.array([0.0]))
    tau = np.full(3, np.nan)
    status = law_kernel(law.code, 0, 0.0, 0.0, replay.sensor_vector(bad), law.tables, law.params, law.state,
                        law.nominal, law.plus, tau)
    assert status != 0 and np.isnan(tau).all()
    with pytest.raises(WorkspaceError):
        law.refuse(bad.theta1_rad)


SLIDING_CASES = {
    "smc": dict(cls=SlidingModeController),
    "smc-boundary-layer": dict(cls=SlidingModeController, boundary_layer_rad_s=0.05),
    "asmnn": dict(cls=ASMNN, weights=WEIGHTS),
    "asmnn-leaky-projected-unclipped": dict(cls=ASMNN, weights=WEIGHTS, leakage_1_s=0.5, w_max_Nm=3.0,
                                            input_clip=None, gamma_Nm_rad=1e4),
    "asmnn-drive-input": dict(cls=ASMNN, weights=WEIGHTS, trajectory_input="drive", gamma_Nm_rad=1e4),
    "asmnn-no-network": dict(cls=ASMNN, weights=WEIGHTS, use_network=False),
    "asmnn-record": dict(cls=ASMNN, weights=WEIGHTS, record=True),
}
# the network's input and hidden layer of the last call too: the law updates the controller's arrays in place
ASMNN_STATE = ("last_s", "_t_prev_s", "weights", "_w_dot", "_have_w_dot", "_x", "_h")


@pytest.mark.parametrize("case", list(SLIDING_CASES))
def test_compiled_sliding_law_gives_the_python_torques_and_state(parts, replay, case):
    cfg, reference, nominal, tau0 = parts
    kwargs = dict(SLIDING_CASES[case])
    cls = kwargs.pop("cls")
    python, compiled = (cls(reference, nominal, tau0=tau0, **kwargs) for _ in range(2))
    want, got, law, _ = replay.law(python, compiled, measurements(reference), LAW_SLIDING)
    assert np.abs(want).max() > 1.0
    np.testing.assert_array_equal(got, want)
    assert_same(python, compiled, ASMNN_STATE if cls is ASMNN else ASMNN_STATE[:2])
    if cls is ASMNN and python.use_network:
        assert np.abs(python.weights - WEIGHTS).max() > 1e-9  # the weights adapted
    if kwargs.get("record"):
        assert len(compiled.log) == len(python.log) == N_CALLS
        for a, b in zip(python.log, compiled.log):
            assert list(a) == list(b)
            for key in a:
                np.testing.assert_array_equal(b[key], a[key], err_msg=key)
    else:
        assert law.state[6].shape == (0, 24)  # no record rows


def test_floats_not_given_are_off(parts, replay):
    """A sliding law built with k1 and k2 alone (``compiled_law``'s missing floats: -1, off) runs without a boundary
    layer: the torques of the SMC with ``boundary_layer_rad_s=None``."""
    cfg, reference, nominal, tau0 = parts
    python, smc = (SlidingModeController(reference, nominal, tau0=tau0) for _ in range(2))
    ms = measurements(reference)
    times = np.array([m.t_s for m in ms])
    full = smc.compiled(times)
    law = compiled_law(LAW_SLIDING, len(ms), lambda calls, times_s: None, tau0=full.tables[0],
                       inertia=full.tables[1], gains=full.params[0][:1], floats=(smc.k1, smc.k2))
    assert law.params[1][K1] == smc.k1 and law.params[1][K2] == smc.k2 and law.params[1][BOUNDARY_LAYER] < 0.0
    want, got = [], []
    for k, m in enumerate(ms):
        want.append(python.torque(m.t_s, m))
        tau = np.full(3, np.nan)
        dt = 0.0 if k == 0 else times[k] - times[k - 1]
        law_kernel(law.code, k, times[k], dt, replay.sensor_vector(m), law.tables, law.params, law.state, law.nominal,
                   law.plus, tau)
        got.append(tau)
    assert np.abs(np.array([m.error_dot_rad_s for m in ms])).max() < 0.1  # rad/s: inside a layer of 1 rad/s
    np.testing.assert_array_equal(got, want)
