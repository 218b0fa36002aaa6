"""Quasi-static deflection compensation: the flexible robot held at the compensated drive angles sits on P_d."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control.deflection import DeflectionCompensation, platform_held_equilibrium
from flexrobot.dynamics import ConstrainedSystem, static_equilibrium
from flexrobot.kinematics import Kinematics
from flexrobot.system import RobotModel
from flexrobot.trajectories.base import Trajectory

POINT = np.array([0.03, -0.02, -0.7])


class Hold(Trajectory):
    name = "hold"

    def state(self, t):
        return POINT.copy(), np.zeros(3), np.zeros(3)


def _held_platform(model, theta1, q0):
    """The platform centre of the flexible robot in static equilibrium with the drives held at ``theta1``
    (the project's prescribed-drive equilibrium, an independent solver)."""
    held = ConstrainedSystem(model, lambda t: np.array([theta1, np.zeros(3), np.zeros(3)]))
    q, _ = static_equilibrium(held, q0)
    return q[model.platform_slice]


def test_compensated_drives_put_the_static_platform_on_the_point():
    cfg = default_config().with_load(5.0).with_fem(elements=2)
    model, kin = RobotModel.from_config(cfg), Kinematics(cfg)
    theta = kin.inverse(POINT)
    rigid = model.rigid_coordinates(theta, POINT)
    sag = _held_platform(model, theta[:, 0], rigid) - POINT
    assert np.linalg.norm(sag) > 1e-4  # the rigid IK's drives leave the platform 0.1-0.4 mm low
    q, tau, _ = platform_held_equilibrium(model, POINT, rigid)
    compensated = _held_platform(model, q[model.drive_indices], rigid) - POINT
    assert np.max(np.abs(compensated)) < 1e-10
    assert np.all(np.abs(tau) > 10.0)  # it holds the 54 kg payload


def test_offsets_are_linear_in_the_payload():
    cfg = default_config().with_fem(elements=2)
    comp = DeflectionCompensation(cfg, Hold(), t_end_s=0.05, reference_mass_kg=54.0, grid_s=0.025)
    model, kin = RobotModel.from_config(cfg.with_load(3.0)), Kinematics(cfg)
    theta = kin.inverse(POINT)
    q, _, _ = platform_held_equilibrium(model, POINT, model.rigid_coordinates(theta, POINT))
    direct = q[model.drive_indices] - theta[:, 0]
    interpolated, rate, acc = comp.offset(0.03, 3.0 * cfg.total_link_mass_kg)
    # linear in the mass to about 1 % (measured 1.1 % at 3x between 0 and 5x: ~1 um at the platform)
    np.testing.assert_allclose(interpolated, direct, rtol=0.02)
    assert np.max(np.abs(interpolated - direct)) > 1e-8  # not exact: the equilibrium is not linear in the load
    assert np.max(np.abs(rate)) < 1e-9 and np.max(np.abs(acc)) < 1e-9
    assert np.max(np.abs(direct)) > 1e-4


def test_offsets_and_their_derivatives_are_the_blend_of_the_two_splines():
    """offset() evaluates the blended cubic itself; against scipy's natural splines through the two solves'
    grid values, at the knots, between them, at the end, and held outside [0, t_end]."""
    from scipy.interpolate import CubicSpline

    comp = DeflectionCompensation(default_config().with_fem(elements=1), Circle(), t_end_s=0.1, grid_s=0.025)
    splines = [CubicSpline(comp.times_s, o, axis=0, bc_type="natural") for o in comp.offsets_rad]
    for mass_kg in (0.0, 20.0, 54.0, 70.0):  # 70 kg: extrapolated beyond the reference mass
        w = mass_kg / comp.reference_mass_kg
        for t in (0.0, 0.0125, 0.025, 0.061, comp.t_end_s):
            for d, value in enumerate(comp.offset(t, mass_kg)):
                expected = (1.0 - w) * splines[0](t, d) + w * splines[1](t, d)
                np.testing.assert_allclose(value, expected, rtol=1e-12, atol=1e-15)  # rad, rad/s, rad/s^2
    late, early = comp.offset(0.2, 20.0), comp.offset(-0.1, 20.0)
    np.testing.assert_allclose(late[0], comp.offset(comp.t_end_s, 20.0)[0], rtol=1e-14)
    np.testing.assert_allclose(early[0], comp.offset(0.0, 20.0)[0], rtol=1e-14)
    assert not np.any(late[1]) and not np.any(late[2]) and not np.any(early[1])
    assert np.max(np.abs(comp.offset(0.061, 20.0)[1])) > 1e-6  # a moving point: rates that can be wrong


class Circle(Trajectory):
    """A 5 cm circle at 10 rad/s about POINT: offsets that change along the grid."""

    name = "circle"

    def state(self, t):
        c, s = np.cos(10.0 * t), np.sin(10.0 * t)
        return (POINT + 0.05 * np.array([c, s, 0.0]), 0.5 * np.array([-s, c, 0.0]),
                -5.0 * np.array([c, s, 0.0]))


class _Offsets:
    """A stand-in compensation: o(t) = a + b t^2 per drive, its rate and acceleration (rad, rad/s, rad/s^2)."""

    reference_mass_kg = 54.0

    def offset(self, t_s, mass_kg):
        a, b = np.array([1e-3, -2e-3, 5e-4]), np.array([3e-3, 1e-3, -4e-3])
        return a + b * t_s**2, 2 * b * t_s, 2 * b


class _Still:
    kinematics = trajectory = None

    def joint(self, t_s):
        return np.zeros(3), np.zeros(3), np.zeros(3)


def test_ramped_offsets_start_at_zero_end_full_and_their_rates_are_the_derivatives():
    from flexrobot.control.deflection import CompensatedReference

    ramp = 0.5
    ref = CompensatedReference(_Still(), _Offsets(), lambda: 10.0, ramp_s=ramp)
    full = _Offsets().offset
    assert np.allclose(ref.joint(0.0)[0], 0.0)
    for t in (ramp, 0.8):
        for got, want in zip(ref.joint(t), full(t, 10.0)):
            np.testing.assert_allclose(got, want, rtol=1e-12)
    h = 1e-6
    for t in (0.05, 0.2, 0.37, 0.49):  # inside the ramp: central differences of the angle and of the rate
        angle, rate, acc = ref.joint(t)
        np.testing.assert_allclose(rate, (ref.joint(t + h)[0] - ref.joint(t - h)[0]) / (2 * h), rtol=1e-6, atol=1e-12)
        np.testing.assert_allclose(acc, (ref.joint(t + h)[1] - ref.joint(t - h)[1]) / (2 * h), rtol=1e-5, atol=1e-9)
    with pytest.raises(Exception, match="ramp"):
        CompensatedReference(_Still(), _Offsets(), lambda: 10.0, ramp_s=-1.0)
