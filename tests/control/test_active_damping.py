"""Active damping: the strain-rate feedback raises the damping of the first lightly damped mode of the
linearised robot under the sampled servo (flexrobot.linearize, one control period as a matrix), whose limit is
the continuous PD loop; the strain rows are the beam's curvature."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control.active_damping import (SampledServoLoop, damping_ratio, damping_ratios, design_strain_damping,
                                              follow, root_strain_matrix, servo_closed_loop)
from flexrobot.linearization import linearize
from flexrobot.system import RobotModel

SERVO = (6000.0, 130.0)  # the sliding loop's equivalent drive stiffness and damping (docs/control.md)


def test_strain_rows_are_the_surface_strain_of_the_bent_beam():
    """A tip-loaded cantilever bends as w(x) = F x^2 (3 L - x) / (6 EI): strain (d/2) w'' = (d/2) F (L - x)/EI;
    the FE solution of the tip load (cubic Hermite: exact) gives it at the gauge."""
    cfg = default_config()
    link = RobotModel.from_config(cfg).link
    k = link.stiffness
    force = np.zeros(link.n_coordinates)
    tip = link.tip_disp
    force += tip[1] * 1.0  # 1 N along local y at the tip
    q = np.linalg.solve(k, force)
    eps = root_strain_matrix(link, 0.1) @ q
    sec, length = link.mesh.section, link.mesh.length_m
    ei = sec.elastic_modulus_Pa * sec.second_moment_z_m4
    d = np.sqrt(4 * sec.area_m2 / np.pi)
    assert eps[0] == pytest.approx(0.5 * d * (length - 0.1 * length) / ei, rel=1e-9)
    assert abs(eps[1]) < 1e-12 * abs(eps[0])


@pytest.fixture(scope="module")
def loop_parts():
    cfg = default_config().with_fem(elements=2)
    return linearize(cfg, np.array([0.0, 0.0, -0.7])), RobotModel.from_config(cfg).link


def test_sampled_loop_tends_to_the_continuous_pd_loop(loop_parts):
    """With a vanishing period and filters the one-period map's modes are the continuous PD loop's (an
    independent closure: A - B (K_P C_theta + K_D C_theta_dot))."""
    lin, link = loop_parts
    fast = SampledServoLoop(lin, link, *SERVO, 1e-6, 1e7, 1e7)
    f, z = fast.damping_ratios(np.zeros((3, 6)))
    fc, zc = damping_ratios(servo_closed_loop(lin, *SERVO))
    n = min(len(fc), 6)
    np.testing.assert_allclose(f[:n], fc[:n], rtol=1e-3)
    np.testing.assert_allclose(z[:n], zc[:n], rtol=2e-2, atol=1e-3)


def _tracked_damping(loop, gain, z0, steps=40):
    """The damping ratio of the eigenvalue that starts at z0 (K = 0), followed along K = t gain, t: 0 -> 1."""
    z = [z0]
    for t in np.linspace(0.0, 1.0, steps)[1:]:
        z = follow(z, np.linalg.eigvals(loop.matrix(t * gain)))
    return damping_ratio(z[0], loop.period_s)


@pytest.mark.slow
def test_damping_feedback_raises_the_first_mode_damping_of_the_sampled_loop(loop_parts):
    """The design raises the damping ratio of the first lightly damped mode of the sampled linearised loop (its
    eigenvalue followed as the gain grows), keeps the loop stable with a gain margin of 2, and the opposite sign
    lowers it (the sign is what the design must get right)."""
    lin, link = loop_parts
    loop = SampledServoLoop(lin, link, *SERVO, 1e-3, 200.0, 500.0)
    gain, mode, limit, g = design_strain_damping(loop)
    z, _, _, _ = loop.modes(np.zeros((3, 6)))
    zeta0 = damping_ratio(z[mode], loop.period_s)
    assert g > 0.0 and zeta0 < 0.3
    assert loop.spectral_radius(gain) < 1.0 and g <= 0.5 * limit
    assert loop.spectral_radius(gain * limit / g * 1.01) >= 1.0  # the limit is where the loop goes unstable
    assert _tracked_damping(loop, gain, z[mode]) > zeta0 + 0.01  # 0.216 -> 0.231 (2 elements)
    assert _tracked_damping(loop, -gain, z[mode]) < zeta0


@pytest.mark.parametrize("split, stable", [(None, True), ((30.0, 0.5), True), ((20.0, 0.3, 1.5), False)])
def test_sampled_loop_with_the_rate_split_is_the_python_control_closure(split, stable):
    """The one-period map with the servo's rate split (asmnn-plus's default) has the poles of an independent
    closure: python-control's ZOH discretisation of the linearised robot in negative feedback with, per drive,
    K_P + K_D R(z) (beta + (alpha - beta) L(z)), R the filtered backward difference and L scipy's Butterworth;
    the default split keeps the unloaded loop stable, a low-frequency boost on a lower crossover does not."""
    import control as ct
    from scipy import signal

    cfg = default_config().with_fem(elements=1)
    lin = linearize(cfg, np.array([0.0, 0.0, -0.7]))
    t = 1e-3
    loop = SampledServoLoop(lin, RobotModel.from_config(cfg).link, *SERVO, t, 200.0, 500.0, rate_split=split)
    drives = [lin.output_names.index(f"theta1_{i}_rad") for i in (1, 2, 3)]
    plant = ct.c2d(ct.ss(lin.A, lin.B, lin.C[drives], 0), t, "zoh")
    a = t / (t + 1.0 / (2.0 * np.pi * 200.0))
    rate = ct.tf([a / t, -a / t], [1.0, a - 1.0], t)
    if split is not None:
        alpha = split[2] if len(split) > 2 else 1.0
        rate = rate * (split[1] + (alpha - split[1]) * ct.tf(*signal.butter(2, split[0], fs=1.0 / t), t))
    servo = ct.ss(SERVO[0] + SERVO[1] * rate)
    poles = ct.poles(ct.feedback(plant, ct.append(servo, servo, servo)))
    z = np.linalg.eigvals(loop.p0)
    assert max(np.min(np.abs(z - p)) for p in poles) < 1e-9
    assert (np.max(np.abs(z)) < 1.0) == stable  # the low-frequency boost on 20 Hz / 0.3 loses the unloaded loop


@pytest.mark.slow
def test_design_on_the_split_servo_damps_its_lightly_damped_pair(loop_parts):
    """On the servo with the rate split the loop has well-damped filter modes beside the links' pair, which the
    feedback reaches far better; the design still targets a lightly damped mode (zeta < 0.3) and raises its
    damping (its eigenvalue followed as the gain grows), with the gain margin of 2."""
    from flexrobot.control.active_damping import LIGHT_DAMPING

    lin, link = loop_parts
    loop = SampledServoLoop(lin, link, *SERVO, 1e-3, 200.0, 500.0, rate_split=(30.0, 0.5))
    gain, mode, limit, g = design_strain_damping(loop)
    z, _, _, _ = loop.modes(np.zeros((3, 6)))
    zeta0 = damping_ratio(z[mode], loop.period_s)
    assert zeta0 < LIGHT_DAMPING and g > 0.0 and g <= 0.5 * limit
    assert _tracked_damping(loop, gain, z[mode]) > zeta0 + 0.01
