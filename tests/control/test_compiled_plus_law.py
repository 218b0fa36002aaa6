"""The compiled asmnn-plus law (LAW_PLUS of :mod:`flexrobot.control.compiled`) against the Python law, without a plant.

Two identical controllers get the same synthetic measurements at t = k 1 ms: one through its Python ``torque``,
the other through ``law_kernel`` with the sensors' vector of the compiled loop (theta, theta_dot, P, P_dot, e,
e_dot, strains, strain rates). The torques, the state written back by ``finish`` and the payload estimate are the
same, bit for bit; ``plus_reference_kernel`` writes the compensated reference's drive angles and rates at the
current estimate. Fast with NUMBA_DISABLE_JIT=1 (tools/mutation.toml lists it for control/compiled.py).
"""

from dataclasses import replace

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control import Reference, Tau0Table
from flexrobot.control.asmnn_plus import ASMNNPlus
from flexrobot.control.compiled import (LAW_PLUS, LAW_SLIDING, P_COMPENSATION, P_DAMPING, P_ESTIMATOR, P_REGRESSOR,
                                        P_SAG, P_SPLIT, plus_reference_kernel)
from flexrobot.control.deflection import DeflectionCompensation
from flexrobot.control.friction import DriveFriction
from flexrobot.control.payload_id import PayloadRegressor
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.kinematics import Kinematics
from flexrobot.sensors import Measurement
from flexrobot.trajectories import paper_circle

K_DAMP = np.arange(18.0).reshape(3, 6) - 6.0  # N m s
WEIGHTS = np.linspace(-2.0, 3.0, 15).reshape(5, 3)  # N m: a network that acts
FRICTION = DriveFriction((0.3, 0.2, 0.4), (0.5, 0.1, 0.2), 0.01)
N_CALLS = 40
SAG_KG = 10.8  # the payload whose sag the platform shows (kg)


@pytest.fixture(scope="module")
def parts():
    cfg = default_config()
    reference = Reference(Kinematics(cfg), paper_circle())
    nominal = RigidModel(cfg)
    regressor = Tau0Table(reference, PayloadRegressor(cfg))
    coarse = replace(cfg, fem=replace(cfg.fem, elements=1))
    compensation = DeflectionCompensation(coarse, paper_circle(), 0.05)
    # the desired motion at the control instants at once, as Run.closed_loop does before a run (a batch's inverse
    # kinematics and an instant's own differ in the last bit: an instant looked up before and after a tabulate
    # of it would not be one number)
    reference.tabulate(1e-3 * np.arange(N_CALLS + 1))
    tau0 = ASMNNPlus(reference, nominal).tau0
    return reference, nominal, regressor, compensation, tau0


def measurements(reference, compensation, n=N_CALLS, platform=True, strain=True):
    """Synthetic sensor reads at t = k 1 ms: theta = theta_d + e, the platform moved by the drives' error and sagged
    by SAG_KG (drive-space offsets mapped through J^-1), the root strains and their rates."""
    out = []
    for k in range(n):
        t = k * 1e-3
        theta, theta_dot, _ = reference.joint(t)
        e = 1e-4 * np.array([1.0, -2.0, 0.5]) * (1 + k)
        e_dot = 1e-3 * np.array([-1.0, 0.5, 2.0]) * np.cos(k)
        p = p_dot = None
        if platform:
            # the drives' error moves the platform rigidly (J^-1 e), the payload sags it by J^-1 offset
            offset = compensation.offset(t, SAG_KG)[0]
            p = reference.task(t)[0] + np.linalg.solve(reference.drive_jacobian(t), e - offset)
            p_dot = reference.task(t)[1] + 1e-4 * np.cos(k + np.arange(3))
        out.append(Measurement(t, theta + e, theta_dot + e_dot, platform_m=p, platform_dot_m_s=p_dot, error_rad=e,
                               error_dot_rad_s=e_dot,
                               strain=1e-5 * np.cos(np.arange(6) + k) if strain else None,
                               strain_rate_1_s=1e-4 * np.sin(np.arange(6) + k) if strain else None))
    return out


def assert_same_state(plus, python, compiled, law, n):
    a, b = plus.state(python), plus.state(compiled)
    assert list(a) == list(b)
    for name, value in a.items():
        np.testing.assert_array_equal(b[name], value, err_msg=name)
    assert len(compiled.log) == len(python.log) == (n if python.record else 0)
    for a, b in zip(python.log, compiled.log):  # the record: x, tau, and theta, theta_dot as the law saw them
        assert list(a) == list(b)
        for key in a:
            np.testing.assert_array_equal(b[key], a[key], err_msg=key)
    if python.estimator is None:
        assert law.outputs(n) == {} == python.outputs()
    else:
        out = law.outputs(n)
        assert list(out) == ["payload_estimate_kg"]
        np.testing.assert_array_equal(out["payload_estimate_kg"], python.payload_log)


def two(parts, **kwargs):
    """Two identical ASMNNPlus controllers (the Python one, the compiled one) from ``parts``."""
    reference, nominal, regressor, compensation, tau0 = parts
    blocks = dict(kwargs)
    if blocks.pop("regressor", False):
        blocks["regressor"] = regressor
    if blocks.pop("compensation", False):
        blocks["compensation"] = compensation
    return [ASMNNPlus(reference, nominal, tau0=tau0, **blocks) for _ in range(2)]


# every block in one case or another; flags: the plus flags the compiled law must carry
CASES = {
    # identification started from the platform's sag, compensation ramped in over 20 ms, damping, the network
    "sag-compensation-damping-network": (dict(regressor=True, compensation=True, damping_gain=K_DAMP, weights=WEIGHTS,
                                              measurement="fused", compensation_ramp_s=0.02),
                                         {P_ESTIMATOR, P_SAG, P_COMPENSATION, P_DAMPING, P_REGRESSOR}),
    # identification from 0 (the platform is measured, the start from the sag off), compensation at once, friction
    "estimate-from-zero-friction": (dict(regressor=True, compensation=True, initial_from_sag=False, weights=WEIGHTS,
                                         measurement="fused", compensation_ramp_s=0.0, friction=FRICTION,
                                         gamma_prediction_1_s=300.0, gamma_tracking=30.0),
                                    {P_ESTIMATOR, P_COMPENSATION, P_REGRESSOR}),
    # a known payload: m Y_d, the compensation at that payload, the rate split boosted by the payload's inertia, the
    # record (of the split's rates)
    "known-payload-split-boost": (dict(regressor=True, compensation=True, payload_kg=30.0, weights=WEIGHTS, record=True,
                                       rate_split_hz=30.0, rate_split_high=0.5, rate_split_low=0.8,
                                       payload_boost_max=10.0, compensation_ramp_s=0.025, damping_gain=K_DAMP),
                                  {P_COMPENSATION, P_SPLIT, P_REGRESSOR, P_DAMPING}),
    # identification and the split (the boost follows the estimate), no network (smc-plus), friction
    "estimate-split-no-network": (dict(regressor=True, rate_split_hz=30.0, rate_split_high=0.5, rate_split_low=1.2,
                                       payload_boost_max=1.5, use_network=False, friction=FRICTION),
                                  {P_ESTIMATOR, P_SPLIT, P_REGRESSOR}),
    # every block off: the ASMNN with the plus law's boundary layer
    "bare": (dict(weights=WEIGHTS), set()),
}


@pytest.mark.parametrize("case", list(CASES))
def test_compiled_plus_law_gives_the_python_torques_and_state(parts, replay, plus, case):
    kwargs, flags = CASES[case]
    python, compiled = two(parts, **kwargs)
    reference, _, _, compensation, _ = parts
    ms = measurements(reference, compensation)
    want, got, law, (ref_want, ref_got) = replay.law(python, compiled, ms, LAW_PLUS)
    assert {i for i, f in enumerate(law.plus[1]) if f} == flags
    assert np.abs(want).max() > 1.0  # N m
    np.testing.assert_array_equal(got, want)
    assert_same_state(plus, python, compiled, law, len(ms))
    if P_COMPENSATION in flags:  # the drive references the sensors read: the compensated ones at the estimate
        np.testing.assert_array_equal(ref_got, ref_want)
        base = np.array([reference.joint(m.t_s)[:2] for m in ms])
        assert np.abs(ref_got - base)[-1].min() > 1e-6  # rad, rad/s: the offsets are there at the end
    else:
        assert np.isnan(ref_got).all()  # nothing written
    if P_ESTIMATOR in flags:
        assert np.ptp(python.payload_log) > 1e-3  # kg: the estimate moved
    if P_SAG in flags:
        assert python.payload_log[0] == pytest.approx(SAG_KG, abs=0.1)  # one step of the law from the sag's


def test_the_start_from_the_sag_is_clipped_to_the_mass_range(parts, replay, plus):
    """A platform sagged by 10.8 kg against a range of (0, 5) kg, then one raised by as much against (1, 50) kg."""
    reference, _, _, compensation, _ = parts
    ms = measurements(reference, compensation, n=3)
    for mass_range, bound in (((0.0, 5.0), 5.0), ((1.0, 50.0), 1.0)):
        python, compiled = two(parts, regressor=True, compensation=True, measurement="fused", mass_range_kg=mass_range)
        if bound == 1.0:  # the platform above P_d: a negative payload
            ms = [replace(m, platform_m=2 * reference.task(m.t_s)[0] - m.platform_m) for m in ms]
        want, got, law, _ = replay.law(python, compiled, ms, LAW_PLUS)
        np.testing.assert_array_equal(got, want)
        assert_same_state(plus, python, compiled, law, len(ms))
        assert law.outputs(3)["payload_estimate_kg"][0] == pytest.approx(bound, abs=0.05)


def test_damping_without_gauges_adds_nothing(parts, replay):
    """The damping block on a plant without strain gauges (an 18-value measurement vector): no damping torque."""
    reference, _, _, compensation, _ = parts
    ms = measurements(reference, compensation, n=5, strain=False)
    python, compiled = two(parts, damping_gain=K_DAMP, weights=WEIGHTS)
    want, got, law, _ = replay.law(python, compiled, ms, LAW_PLUS)
    assert replay.sensor_vector(ms[0]).shape == (18,)
    np.testing.assert_array_equal(got, want)
    bare = two(parts, weights=WEIGHTS)
    np.testing.assert_array_equal(got, replay.law(*bare, ms, LAW_PLUS)[1])


def test_a_repeated_instant_does_not_step_the_estimator(parts, replay, plus):
    """A second call at the time of the last one (dt = 0) leaves the estimate where it is, as PayloadEstimator."""
    reference, _, _, compensation, _ = parts
    ms = measurements(reference, compensation, n=6)
    ms = ms[:3] + [ms[2]] + ms[3:]
    times = np.array([m.t_s for m in ms])
    python, compiled = two(parts, regressor=True, compensation=True, measurement="fused")
    want, got, law, _ = replay.law(python, compiled, ms, LAW_PLUS, times)
    np.testing.assert_array_equal(got, want)
    assert_same_state(plus, python, compiled, law, len(ms))
    estimate = law.outputs(len(ms))["payload_estimate_kg"]
    assert estimate[3] == estimate[2] and estimate[4] != estimate[3]


def test_reference_kernel_writes_nothing_for_another_law(parts):
    python, compiled = two(parts, regressor=True, compensation=True)
    law = compiled.compiled(np.array([0.0, 1e-3]))
    theta_d, theta_dot_d = np.full(3, np.nan), np.full(3, np.nan)
    plus_reference_kernel(LAW_SLIDING, 1, 1e-3, law.plus, theta_d, theta_dot_d)
    assert np.isnan(theta_d).all() and np.isnan(theta_dot_d).all()
    plus_reference_kernel(LAW_PLUS, 1, 1e-3, law.plus, theta_d, theta_dot_d)
    np.testing.assert_array_equal(np.array([theta_d, theta_dot_d]), np.array(python.reference.joint(1e-3)[:2]))
