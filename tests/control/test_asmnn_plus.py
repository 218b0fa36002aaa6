"""asmnn-plus and its blocks as registry rows, run by flexrobot.runs on the flexible plant."""

import numpy as np
import pytest

from flexrobot.control.registry import CONTROLLERS, make_controller
from flexrobot.errors import FlexrobotError
from flexrobot.runs import RunSpec, simulate


def test_rows_and_needs():
    for name in ("asmnn-plus", "asmnn-plus-no-id", "asmnn-plus-no-deflection", "asmnn-plus-no-damping",
                 "asmnn-plus-no-network", "smc-id", "smc-deflection", "smc-damping"):
        assert name in CONTROLLERS
    assert "payload" not in CONTROLLERS["asmnn-plus-no-id"].needs
    with pytest.raises(FlexrobotError, match="regressor="):
        make_controller("smc-id", reference=None, model=object())


@pytest.mark.slow
def test_run_identifies_the_payload_from_the_sag_and_logs_it():
    """On the flexible plant at k = 3 (payload unknown to the nominal model) the estimate, started from the
    platform's elastic sag at rest, is within 5 % of the true 32.4 kg and stays there over the first 50 ms."""
    res = simulate(RunSpec(controller="asmnn-plus-no-network", load=3.0, t_end_s=0.05, elements=2))
    m = res.extra["payload_estimate_kg"]
    assert len(m) == len(res.t_s)
    assert np.all(np.abs(m - 32.4) < 0.05 * 32.4)
    assert res.info["status"] == "ok"


def _steady_gain(signal_in, signal_out, f_hz, t_s):
    """Complex gain of the output's f_hz component over the input's (least squares on sin / cos)."""
    basis = np.column_stack([np.cos(2 * np.pi * f_hz * t_s), np.sin(2 * np.pi * f_hz * t_s)])
    cin, cout = (np.linalg.lstsq(basis, y, rcond=None)[0] for y in (signal_in, signal_out))
    return complex(cout[0], -cout[1]) / complex(cin[0], -cin[1])


@pytest.mark.parametrize("f_hz", [2.0, 30.0, 200.0])
def test_rate_split_passes_the_full_rate_below_and_beta_above(f_hz):
    """A sine in the error rate comes out with the gain beta + (1 - beta) H(e^{i w T}), H scipy's Butterworth at f_s
    (freqz): ~1 at 2 Hz, ~beta at 200 Hz; the drive rate is moved by as much (the reference's rate is not filtered)."""
    from scipy import signal

    from flexrobot.config import default_config
    from flexrobot.control import Reference
    from flexrobot.control.asmnn_plus import ASMNNPlus
    from flexrobot.inverse_dynamics import RigidModel
    from flexrobot.kinematics import Kinematics
    from flexrobot.sensors import Measurement
    from flexrobot.trajectories import paper_circle

    t_s, beta, f_s = 1e-3 * np.arange(2000), 0.5, 30.0
    reference = Reference(Kinematics(default_config()), paper_circle())
    plus = ASMNNPlus(reference, RigidModel(default_config()), rate_split_hz=f_s, rate_split_high=beta)
    theta, theta_dot, _ = reference.joint(0.0)
    e_dot = 0.01 * np.sin(2 * np.pi * f_hz * t_s)
    out, moved = [], []
    for k, t in enumerate(t_s):
        m = plus.split_rate(Measurement(t, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.full(3, e_dot[k])))
        out.append(m.error_dot_rad_s[0])
        moved.append(m.theta1_dot_rad_s[0] - theta_dot[0])
    late = t_s >= 0.5
    _, h = signal.freqz(*signal.butter(2, f_s, fs=1e3), worN=[f_hz], fs=1e3)
    expected = beta + (1 - beta) * h[0]
    assert abs(_steady_gain(e_dot[late], np.array(out)[late], f_hz, t_s[late]) - expected) < 1e-3
    np.testing.assert_allclose(moved, np.array(out) - e_dot, atol=1e-15)


def test_rate_split_rows_and_the_servo_the_damping_is_designed_on():
    from flexrobot.control.asmnn_plus import PLUS_SPLIT_BOOST_MAX, PLUS_SPLIT_HIGH, PLUS_SPLIT_HZ, servo_rate_split

    assert servo_rate_split({}) is None
    row = CONTROLLERS["asmnn-plus-split"]
    assert servo_rate_split(dict(row.fixed)) == (PLUS_SPLIT_HZ, PLUS_SPLIT_HIGH, 1.0)
    assert row.fixed["payload_boost_max"] == PLUS_SPLIT_BOOST_MAX > 1.0
    assert "damping" not in row.needs and row.kind == "controller"
    from flexrobot.config import default_config
    from flexrobot.control import Reference
    from flexrobot.control.asmnn_plus import ASMNNPlus
    from flexrobot.inverse_dynamics import RigidModel
    from flexrobot.kinematics import Kinematics
    from flexrobot.trajectories import paper_circle

    reference = Reference(Kinematics(default_config()), paper_circle())
    for bad in ({"rate_split_high": 0.0}, {"rate_split_low": -1.0}, {"payload_boost_max": 0.5}):
        with pytest.raises(FlexrobotError, match=next(iter(bad))):
            ASMNNPlus(reference, RigidModel(default_config()), **bad)


def test_the_low_frequency_boost_follows_the_identified_payload_s_inertia():
    """alpha = min(boost_max, sqrt(tr(M0 + m M_p) / tr M0)): 1 without payload, capped with a heavy one, and in
    between the ratio of the rigid model's inertias with and without that payload (an independent model)."""
    from flexrobot.config import default_config
    from flexrobot.control import Reference, Tau0Table
    from flexrobot.control.asmnn_plus import ASMNNPlus
    from flexrobot.control.payload_id import PayloadRegressor
    from flexrobot.inverse_dynamics import RigidModel
    from flexrobot.kinematics import Kinematics
    from flexrobot.trajectories import paper_circle

    cfg = default_config()
    reference = Reference(Kinematics(cfg), paper_circle())
    regressor = Tau0Table(reference, PayloadRegressor(cfg))

    def share(m_kg):
        plus = ASMNNPlus(reference, RigidModel(cfg), regressor=regressor, payload_kg=m_kg, rate_split_hz=30.0,
                         payload_boost_max=1.5)
        return plus.low_share(0.4)

    assert share(0.0) == 1.0 and share(54.0) == 1.5
    k = 0.05  # x the links' mass: a light payload, below the cap
    theta = reference.joint(0.4)[0]
    loaded, empty = RigidModel(cfg.with_load(k)).mass_matrix(theta), RigidModel(cfg).mass_matrix(theta)
    expected = np.sqrt(np.trace(loaded) / np.trace(empty))
    assert 1.0 < expected < 1.5
    assert share(k * cfg.total_link_mass_kg) == pytest.approx(expected, rel=1e-3)


def test_soft_row_adds_the_identified_friction_at_the_reference_rate():
    """asmnn-plus-soft: the split's servo, softer gains, the friction need; on track with zero weights and no payload
    its torque is tau_0 plus F_c tanh(theta_d_dot / v_s) + b theta_d_dot at the reference's rate."""
    from flexrobot.config import default_config
    from flexrobot.control import Reference
    from flexrobot.control.asmnn_plus import ASMNNPlus, PLUS_SOFT_K2_1_S
    from flexrobot.control.friction import DriveFriction
    from flexrobot.inverse_dynamics import RigidModel
    from flexrobot.kinematics import Kinematics
    from flexrobot.sensors import Measurement
    from flexrobot.trajectories import paper_circle

    row = CONTROLLERS["asmnn-plus-soft"]
    assert "friction" in row.needs and "damping" not in row.needs and row.kind == "controller"
    assert row.fixed["k2_1_s"] == PLUS_SOFT_K2_1_S < 95.0 and row.fixed["rate_split_hz"] == 30.0
    reference = Reference(Kinematics(default_config()), paper_circle())
    friction = DriveFriction((0.25, 0.27, 0.29), (0.57, 0.55, 0.51), 0.01)
    plus = ASMNNPlus(reference, RigidModel(default_config()), friction=friction)
    t = 1.0
    theta, theta_dot, _ = reference.joint(t)
    on_track = Measurement(t, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3))
    expected = plus.tau0(t) + np.array(friction.coulomb_Nm) * np.tanh(theta_dot / 0.01) + np.array(
        friction.viscous_Nm_s_rad) * theta_dot
    np.testing.assert_allclose(plus.torque(t, on_track), expected, atol=1e-12)
