"""asmnn-plus as the composition of its blocks, without a plant: with every block off it is the ASMNN; each block
adds its own term (m Y_d of the payload, -K eps_dot of the damping, the compensated drive references); the
estimator gets the torque the network does not explain and the controller's s; the start from the sag; the
observer's rate; the registry's ablations switch off one block each."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control import Reference, Tau0Table
from flexrobot.control.asmnn import ASMNN
from flexrobot.control.asmnn_plus import PLUS_BOUNDARY_LAYER_RAD_S, ASMNNPlus
from flexrobot.control.payload_id import PayloadRegressor
from flexrobot.control.registry import CONTROLLERS
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.kinematics import Kinematics
from flexrobot.sensors import Measurement
from flexrobot.trajectories import paper_circle

K_DAMP = np.arange(18.0).reshape(3, 6) - 6.0


@pytest.fixture(scope="module")
def parts():
    cfg = default_config()
    reference = Reference(Kinematics(cfg), paper_circle())
    nominal = RigidModel(cfg)
    return cfg, reference, nominal, Tau0Table(reference, PayloadRegressor(cfg))


def _measurements(reference, n=5, strain=True):
    out = []
    for k in range(n):
        t = k * 1e-3
        theta, theta_dot, _ = reference.joint(t)
        e = 1e-4 * np.array([1.0, -2.0, 0.5]) * (1 + k)
        e_dot = 1e-3 * np.array([-1.0, 0.5, 2.0]) * np.cos(k)
        out.append(Measurement(t, theta + e, theta_dot + e_dot, error_rad=e, error_dot_rad_s=e_dot,
                               strain_rate_1_s=1e-4 * np.sin(np.arange(6) + k) if strain else None))
    return out


def _torques(ctrl, measurements):
    return np.array([ctrl.torque(m.t_s, m) for m in measurements])


def test_every_block_off_is_the_asmnn_and_each_block_adds_its_term(parts):
    cfg, reference, nominal, regressor = parts
    ms = _measurements(reference)
    base = _torques(ASMNN(reference, nominal, boundary_layer_rad_s=PLUS_BOUNDARY_LAYER_RAD_S), ms)
    bare = ASMNNPlus(reference, nominal)
    assert bare.estimator is None and bare.damping is None and bare.reference is reference
    np.testing.assert_allclose(_torques(bare, ms), base, rtol=1e-13, atol=1e-13)
    assert bare.outputs() == {} and bare.payload_kg() == 0.0
    # a known payload: + m Y_d(t) along the reference (no identification)
    known = ASMNNPlus(reference, nominal, regressor=regressor, payload_kg=5.0)
    assert known.estimator is None and known.payload_kg() == 5.0
    want = base + 5.0 * np.array([regressor(m.t_s) for m in ms])
    np.testing.assert_allclose(_torques(known, ms), want, rtol=1e-12, atol=1e-12)
    assert known.payload_log == [5.0] * len(ms) and known.outputs() == {}
    # a known payload without the regressor's table adds nothing (there is no Y_d to weigh)
    np.testing.assert_allclose(_torques(ASMNNPlus(reference, nominal, payload_kg=5.0), ms), base, rtol=1e-13,
                               atol=1e-13)
    # the strain-rate damping: - K eps_dot
    damped = ASMNNPlus(reference, nominal, damping_gain=K_DAMP)
    want = base - np.array([K_DAMP @ m.strain_rate_1_s for m in ms])
    np.testing.assert_allclose(_torques(damped, ms), want, rtol=1e-12, atol=1e-12)
    no_gauges = _measurements(reference, strain=False)  # no strain rates measured: no damping torque
    np.testing.assert_allclose(_torques(ASMNNPlus(reference, nominal, damping_gain=K_DAMP), no_gauges),
                               _torques(ASMNN(reference, nominal, boundary_layer_rad_s=PLUS_BOUNDARY_LAYER_RAD_S),
                                        no_gauges), rtol=1e-13, atol=1e-13)


class _Spy:
    """An estimator that records its calls and holds a given estimate."""

    def __init__(self, mass_kg=2.0):
        self.mass_kg, self.mass_range_kg, self.calls, self.resets = mass_kg, (0.0, 10.0), [], 0

    def update(self, t_s, theta, theta_dot, tau_held, regressor_desired=None, s=None):
        self.calls.append((t_s, np.array(theta), np.array(theta_dot), None if tau_held is None else np.array(tau_held),
                           np.array(regressor_desired), None if s is None else np.array(s)))
        return self.mass_kg

    def reset(self):
        self.resets += 1


def test_estimator_gets_the_torque_the_network_does_not_explain_and_the_controllers_s(parts):
    """update(t, theta, theta_dot, tau_held - tau_d_held, Y_d(t), s of the last call) at every call; the
    identified payload enters the torque as m_hat Y_d."""
    cfg, reference, nominal, regressor = parts
    plus = ASMNNPlus(reference, nominal, regressor=regressor, gamma_Nm_rad=50.0)
    assert plus.estimator is not None and plus.estimator.mass_range_kg == (0.0, 108.0)
    spy = plus.estimator = _Spy(2.0)
    ms = _measurements(reference)
    held, tau_d, s_seen = [], [], []
    for m in ms:
        s_seen.append(None if plus.last_s is None else plus.last_s.copy())
        held.append(plus.torque(m.t_s, m))
        tau_d.append(plus._tau_d.copy())
    assert np.abs(np.array(tau_d)).max() > 0.0  # the network adapted: tau_d is not zero
    for k, (t, theta, theta_dot, tau_held, y_d, s) in enumerate(spy.calls):
        assert t == ms[k].t_s
        np.testing.assert_array_equal(theta, ms[k].theta1_rad)
        np.testing.assert_array_equal(theta_dot, ms[k].theta1_dot_rad_s)
        np.testing.assert_array_equal(y_d, regressor(t))
        if k == 0:
            assert tau_held is None
        else:
            np.testing.assert_allclose(tau_held, held[k - 1] - tau_d[k - 1], rtol=1e-14, atol=1e-14)
            np.testing.assert_array_equal(s, s_seen[k])
    assert plus.payload_log == [2.0] * len(ms) and plus.outputs() == {"payload_estimate_kg": 2.0}
    plus.reset()
    assert spy.resets == 1 and plus.payload_log == [] and plus._tau_held is None


def test_identification_starts_from_the_sag_once(parts):
    """With the compensation, the first call sets m_hat from the platform's sag (clipped to the range); later
    calls do not; without the option, or without a platform measurement, the estimate starts at 0."""
    from dataclasses import replace

    from flexrobot.control.deflection import DeflectionCompensation

    cfg, reference, nominal, regressor = parts
    coarse = replace(cfg, fem=replace(cfg.fem, elements=1))
    comp = DeflectionCompensation(coarse, paper_circle(), 0.05)
    theta, theta_dot, _ = reference.joint(0.0)
    sag = np.linalg.solve(reference.drive_jacobian(0.0), comp.offset(0.0, 10.8)[0])
    at_rest = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3),
                          platform_m=reference.task(0.0)[0] - sag)
    plus = ASMNNPlus(reference, nominal, regressor=regressor, compensation=comp, compensation_ramp_s=0.0)
    assert plus.reference.compensation is comp and plus.base_reference is reference
    plus.torque(0.0, at_rest)
    first = plus.payload_log[0]
    assert first == pytest.approx(10.8, abs=0.1)  # 10.8 kg, moved by one step of the law
    later = Measurement(1e-3, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3),
                        platform_m=reference.task(0.0)[0] - 5 * sag)
    plus.torque(1e-3, later)
    assert abs(plus.payload_log[1] - first) < 1.0  # not re-initialised from the (larger) sag of the later call
    heavy = Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3),
                        platform_m=reference.task(0.0)[0] - 30 * sag)
    clipped = ASMNNPlus(reference, nominal, regressor=regressor, compensation=comp, mass_range_kg=(0.0, 50.0))
    clipped.torque(0.0, heavy)
    assert clipped.payload_log[0] <= 50.0 and clipped.payload_log[0] > 45.0
    off = ASMNNPlus(reference, nominal, regressor=regressor, compensation=comp, initial_from_sag=False)
    off.torque(0.0, at_rest)
    assert off.payload_log[0] == pytest.approx(0.0, abs=0.1)
    no_platform = ASMNNPlus(reference, nominal, regressor=regressor, compensation=comp)
    no_platform.torque(0.0, Measurement(0.0, theta, theta_dot, error_rad=np.zeros(3), error_dot_rad_s=np.zeros(3)))
    assert no_platform.payload_log[0] == pytest.approx(0.0, abs=0.1)
    assert ASMNNPlus(reference, nominal, regressor=regressor).payload_from_sag(0.0, at_rest) is None


def test_model_acceleration_inverts_the_loaded_model_about_the_reference(parts):
    """tau = tau_0 + m Y_d + tau_d + (M0 + m M_p) delta gives theta_d_ddot + delta."""
    cfg, reference, nominal, regressor = parts
    plus = ASMNNPlus(reference, nominal, regressor=regressor)
    plus._tau_d = np.array([0.3, -0.2, 0.1])
    t, m, delta = 0.2, 4.0, np.array([1.0, -2.0, 0.5])
    inertia = plus.tau0.inertia(t) + m * regressor.inertia(t)
    tau = plus.tau0(t) + m * regressor(t) + plus._tau_d + inertia @ delta
    np.testing.assert_allclose(plus.model_acceleration(t, tau, m), reference.joint(t)[2] + delta, rtol=1e-10,
                               atol=1e-10)
    tau = plus.tau0(t) + plus._tau_d + plus.tau0.inertia(t) @ delta  # no payload
    np.testing.assert_allclose(plus.model_acceleration(t, tau, 0.0), reference.joint(t)[2] + delta, rtol=1e-10,
                               atol=1e-10)
    # a known payload without the regressor's table: the model has no payload term (as the torque has none)
    known = ASMNNPlus(reference, nominal, payload_kg=m)
    known._tau_d = plus._tau_d
    np.testing.assert_allclose(known.model_acceleration(t, tau, m), reference.joint(t)[2] + delta, rtol=1e-10,
                               atol=1e-10)


def test_observer_rate_replaces_the_sensors_rate_after_the_first_call(parts, monkeypatch):
    """The first call starts the observer on the measurement; from the second on the sliding law sees the
    observer's rate (predicted with the model's acceleration under the torque held), in e_dot as well."""
    from flexrobot.control.rate_observer import DriveRateObserver

    cfg, reference, nominal, regressor = parts
    plus = ASMNNPlus(reference, nominal, rate_observer_hz=60.0, use_network=False)
    ms = _measurements(reference, 3)
    mirror = DriveRateObserver(60.0, 1e-3)
    seen = []
    original = ASMNN.torque

    def spy(self, t_s, measurement):
        seen.append(measurement)
        return original(self, t_s, measurement)

    monkeypatch.setattr(ASMNN, "torque", spy)
    taus = []
    for k, m in enumerate(ms):
        taus.append(plus.torque(m.t_s, m))
        if k == 0:
            mirror.reset(m.theta1_rad, m.theta1_dot_rad_s)
            assert seen[0] is m
        else:
            omega = mirror.update(m.theta1_rad, plus.model_acceleration(ms[k - 1].t_s, taus[k - 1], 0.0))
            np.testing.assert_allclose(seen[k].theta1_dot_rad_s, omega, rtol=1e-12)
            np.testing.assert_allclose(seen[k].error_dot_rad_s, m.error_dot_rad_s + omega - m.theta1_dot_rad_s,
                                       rtol=1e-12, atol=1e-15)
            assert np.abs(omega - m.theta1_dot_rad_s).max() > 1e-6
    np.testing.assert_allclose(plus.observer.state, mirror.state, rtol=1e-12, atol=1e-15)
    plus.reset()
    assert plus.observer.state is None and plus._acceleration is None


def test_registry_ablations_drop_one_block_each():
    full = set(CONTROLLERS["asmnn-plus"].needs)
    assert {"payload", "deflection", "damping", "pretraining"} <= full
    for name, block in (("asmnn-plus-no-id", "payload"), ("asmnn-plus-no-deflection", "deflection"),
                        ("asmnn-plus-no-damping", "damping"), ("asmnn-plus-no-network", "pretraining")):
        row = CONTROLLERS[name]
        assert row.cls is ASMNNPlus and row.kind == "ablation"
        assert set(row.needs) == full - {block}
    assert CONTROLLERS["asmnn-plus-no-network"].fixed == {"use_network": False}
    for name, block in (("smc-id", "payload"), ("smc-deflection", "deflection"), ("smc-damping", "damping")):
        row = CONTROLLERS[name]
        assert row.fixed == {"use_network": False} and block in row.needs
        assert not ({"payload", "deflection", "damping"} - {block}) & set(row.needs)


def test_the_low_share_grows_with_the_identified_payload_as_the_inertia(parts):
    """alpha (the share of the error rate below f_s) times sqrt(tr(M0 + m M_p) / tr(M0)), the loaded over the
    nominal drive inertia at t, capped at payload_boost_max; alpha itself without a payload."""
    cfg, reference, nominal, regressor = parts
    t, m = 0.4, 30.0
    plus = ASMNNPlus(reference, nominal, regressor=regressor, payload_kg=m, rate_split_hz=30.0,
                     rate_split_low=0.8, payload_boost_max=10.0)
    inertia = plus.tau0.inertia(t)
    expected = 0.8 * np.sqrt(np.trace(inertia + m * regressor.inertia(t)) / np.trace(inertia))
    assert 0.8 * 1.2 < expected < 0.8 * 10.0  # a boost well inside (1, cap)
    assert plus.low_share(t) == pytest.approx(expected, rel=1e-12)
    capped = ASMNNPlus(reference, nominal, regressor=regressor, payload_kg=m, rate_split_hz=30.0,
                       rate_split_low=0.8, payload_boost_max=1.1)
    assert capped.low_share(t) == pytest.approx(0.8 * 1.1, rel=1e-12)
    unloaded = ASMNNPlus(reference, nominal, regressor=regressor, payload_kg=0.0, rate_split_hz=30.0,
                         rate_split_low=0.8, payload_boost_max=10.0)
    assert unloaded.low_share(t) == 0.8


def test_the_split_moves_the_drive_rate_by_what_it_takes_from_the_error_rate(parts):
    """The split replaces e_dot by e_dot' and theta_dot by theta_dot + (e_dot' - e_dot): the drive rate and the
    error rate stay consistent (theta_dot - e_dot is the reference's rate, untouched)."""
    cfg, reference, nominal, regressor = parts
    plus = ASMNNPlus(reference, nominal, rate_split_hz=30.0, rate_split_high=0.5)
    for k, m in enumerate(_measurements(reference, n=4)):
        out = plus.split_rate(m)
        # the filter starts at rest on the first sample: from the second on the split changes the rate
        assert k == 0 or not np.allclose(out.error_dot_rad_s, m.error_dot_rad_s)
        np.testing.assert_allclose(out.theta1_dot_rad_s - out.error_dot_rad_s,
                                   m.theta1_dot_rad_s - m.error_dot_rad_s, rtol=0, atol=1e-15)


def test_the_friction_feedforward_is_added_and_counted_as_model(parts):
    """tau_fr (the identified friction at the reference's drive rate) is added to the torque, and, as the network's
    tau_d, is model: the payload estimator's explained torque and the model acceleration leave it out, so a
    controller with it identifies the same payload as one without it, from the same measurements."""
    from flexrobot.control.friction import DriveFriction

    cfg, reference, nominal, regressor = parts
    friction = DriveFriction((0.3, 0.2, 0.4), (0.5, 0.1, 0.2), 0.01)
    with_fr = ASMNNPlus(reference, nominal, regressor=regressor, friction=friction, initial_from_sag=False)
    without = ASMNNPlus(reference, nominal, regressor=regressor, initial_from_sag=False)
    for ctrl in (with_fr, without):  # inside the mass range: the estimate is free to move either way
        ctrl.estimator.mass_kg = 10.0
    for m in _measurements(reference, n=6, strain=False):
        tau_fr = friction.torque(reference.joint(m.t_s)[1])
        assert np.abs(tau_fr).max() > 0.1  # the drives move: a feedforward of tenths of N m
        np.testing.assert_allclose(with_fr.torque(m.t_s, m) - without.torque(m.t_s, m), tau_fr, rtol=0, atol=1e-12)
    assert without.payload_kg() != 10.0  # the estimator has moved
    assert with_fr.payload_kg() == pytest.approx(without.payload_kg(), rel=1e-12, abs=1e-12)
    t, delta = 0.2, np.array([1.0, -2.0, 0.5])
    with_fr._tau_d = np.array([0.3, -0.2, 0.1])
    tau = with_fr.tau0(t) + with_fr._tau_d + friction.torque(reference.joint(t)[1]) + with_fr.tau0.inertia(t) @ delta
    np.testing.assert_allclose(with_fr.model_acceleration(t, tau, 0.0), reference.joint(t)[2] + delta, rtol=1e-10,
                               atol=1e-10)


@pytest.mark.parametrize("key,value", [("rate_split_high", 0.0), ("rate_split_high", np.nan), ("rate_split_high", 1.5),
                                       ("rate_split_low", 0.0), ("rate_split_low", np.nan),
                                       ("payload_boost_max", np.nan), ("payload_boost_max", 0.9),
                                       ("payload_kg", -1.0), ("payload_kg", np.inf)])
def test_bad_split_boost_and_payload_parameters_name_what(parts, key, value):
    from flexrobot.errors import FlexrobotError

    cfg, reference, nominal, regressor = parts
    with pytest.raises(FlexrobotError, match=key):
        ASMNNPlus(reference, nominal, **{key: value})


def test_no_boost_at_a_cap_of_one(parts):
    """payload_boost_max = 1: the low share stays alpha whatever the payload."""
    cfg, reference, nominal, regressor = parts
    plus = ASMNNPlus(reference, nominal, regressor=regressor, payload_kg=30.0, rate_split_hz=30.0,
                     rate_split_low=0.8, payload_boost_max=1.0)
    assert plus.low_share(0.4) == 0.8


def test_no_boost_without_the_regressors_table(parts):
    """A known payload without the regressor's table: no loaded inertia to scale by, the low share stays alpha."""
    cfg, reference, nominal, regressor = parts
    plus = ASMNNPlus(reference, nominal, payload_kg=30.0, rate_split_hz=30.0, rate_split_low=0.8,
                     payload_boost_max=1.5)
    assert plus.low_share(0.4) == 0.8
