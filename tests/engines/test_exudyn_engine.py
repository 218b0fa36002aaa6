"""Tests of the Exudyn engine (prescribed-drive inverse dynamics and the torque-driven plant).

The reference values are computed here independently of Exudyn, from the lead's rigid kinematics
only: static torques by virtual work (finite differences of the gravity potential through the forward
kinematics), dynamic torques by Lagrange's equations in the drive angles (finite differences of the
kinetic energy). Total runtime: a few seconds.
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

pytest.importorskip("exudyn")

from flexrobot.config import default_config  # noqa: E402
from flexrobot.dynamics import DriveTable  # noqa: E402
from flexrobot.errors import FlexrobotError  # noqa: E402
from flexrobot.kinematics import Kinematics  # noqa: E402
from flexrobot.trajectories import HoldTrajectory, smooth_circle  # noqa: E402
from flexrobot.engines import exudyn_engine as ee  # noqa: E402
from flexrobot.engines.exudyn_engine import ExudynPlant, simulate_prescribed  # noqa: E402

P0 = np.array([0.1, 0.0, -0.7])  # first point of the (smooth) paper circle


# -- independent rigid-body reference (no Exudyn) ------------------------------------------------
def _rotation(axis, angle):
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * k @ k


class RigidReference:
    """Rigid robot (the engine's rigid variant) as a function of the drive angles theta_1 only."""

    def __init__(self, config):
        self.cfg, self.kin, self.g = config, Kinematics(config), config.gravity
        l1, l2, l3 = config.driving_link, config.intermediate_link, config.driven_link
        d3 = l3.diameter_m
        self.rod1 = l1.mass_kg * l1.length_m**2 / 12.0 * np.diag([0.0, 1.0, 1.0])  # body x axis along the rod
        self.rod2 = l2.mass_kg * l2.length_m**2 / 12.0 * np.diag([0.0, 1.0, 1.0])
        self.cyl3 = np.diag([l3.mass_kg * d3**2 / 8.0] + 2 * [l3.mass_kg * (l3.length_m**2 / 12.0 + d3**2 / 16.0)])
        self.m_plat = config.platform.mass_kg + config.payload_mass_kg

    def bodies(self, theta1, guess):
        """(mass, centre, rotation, inertia in the body frame) of the ten bodies."""
        cfg = self.cfg
        p = self.kin.platform_position(theta1, guess=guess)
        out = [(self.m_plat, p, np.eye(3), cfg.platform.inertia_kg_m2)]
        for chain, th in zip(self.kin.chains, self.kin.inverse(p)):
            a, c, d, _ = chain.joint_points(th)
            e1, e2, _, dvec = chain.directions(th)
            base = np.column_stack((chain.u, np.cross(chain.t, chain.u), chain.t))  # x = u (rod axis at theta = 0), z = t
            out.append((cfg.driving_link.mass_kg, a + 0.5 * cfg.driving_link.length_m * e1,
                        _rotation(chain.t, th[0]) @ base, self.rod1))
            out.append((cfg.intermediate_link.mass_kg, c + 0.5 * cfg.intermediate_link.length_m * e2,
                        _rotation(chain.t, th[0] + th[1]) @ base, self.rod2))
            out.append((cfg.driven_link.mass_kg, d + 0.5 * cfg.driven_link.length_m * dvec,
                        chain.driven_frame(th), self.cyl3))
        return out

    def potential(self, theta1, guess=P0):
        return -sum(m * (self.g @ r) for m, r, _, _ in self.bodies(theta1, guess))

    def static_torque(self, theta1, h=1e-6):
        """Virtual work: tau_j = dV/dtheta1_j holds the mechanism at rest (tau + Q_gravity = 0)."""
        e = np.eye(3) * h
        return np.array([(self.potential(theta1 + e[j]) - self.potential(theta1 - e[j])) / (2 * h) for j in range(3)])

    def mass_matrix(self, theta1, guess, h=1e-6):
        ref = self.bodies(theta1, guess)
        jv = [np.zeros((3, 3)) for _ in ref]
        jw = [np.zeros((3, 3)) for _ in ref]
        for j in range(3):
            plus = self.bodies(theta1 + h * np.eye(3)[j], guess)
            minus = self.bodies(theta1 - h * np.eye(3)[j], guess)
            for k, (bp, bm, b0) in enumerate(zip(plus, minus, ref)):
                jv[k][:, j] = (bp[1] - bm[1]) / (2 * h)
                w = (bp[2] - bm[2]) / (2 * h) @ b0[2].T
                jw[k][:, j] = [w[2, 1], w[0, 2], w[1, 0]]
        mass = np.zeros((3, 3))
        for (m, _, rot, inertia), v, w in zip(ref, jv, jw):
            mass += m * v.T @ v + w.T @ (rot @ inertia @ rot.T) @ w
        return mass

    def dynamic_torque(self, trajectory, t, dt=1e-4, h=1e-5):
        """Lagrange: tau = d/dt(M theta1_dot) - dT/dtheta1 + dV/dtheta1 along the trajectory."""
        def joints(tt):
            th, thd, _ = self.kin.joint_trajectory(*trajectory.state(tt))
            return th[:, 0], thd[:, 0]

        guess = trajectory.position(t)
        momentum = []
        for tt in (t - dt, t + dt):
            th, thd = joints(tt)
            momentum.append(self.mass_matrix(th, guess) @ thd)
        th, thd = joints(t)
        d_kinetic = np.array([
            0.5 * thd @ (self.mass_matrix(th + h * e, guess) - self.mass_matrix(th - h * e, guess)) @ thd / (2 * h)
            for e in np.eye(3)
        ])
        return (momentum[1] - momentum[0]) / (2 * dt) - d_kinetic + self.static_torque(th)


@pytest.fixture(scope="module")
def config():
    return default_config()


@pytest.fixture(scope="module")
def rigid_run(config):
    return simulate_prescribed(config, smooth_circle(), 0.5, rigid=True)


@pytest.fixture(scope="module")
def flexible_run(config):
    return simulate_prescribed(config, smooth_circle(), 0.2, rigid=False, elements=4)


# -- tests -----------------------------------------------------------------------------------------
def test_missing_exudyn_is_a_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "exudyn", None)
    with pytest.raises(FlexrobotError, match="exudyn"):
        ee._exudyn()


def test_rigid_run_outputs(rigid_run):
    r = rigid_run
    assert r.tau_Nm.shape == r.p_m.shape == r.pd_m.shape == (501, 3)
    np.testing.assert_allclose(np.diff(r.t_s), 1e-3, atol=1e-12)
    assert r.info["engine"] == "exudyn" and r.info["rigid"] is True and r.info["steps"] == 500
    assert r.info["wall_s"] > 0.0
    # SPEC section 1: about -14 to -10 N m on the smooth-start circle without payload
    assert np.all(r.tau_Nm[0] < -10.0) and np.all(r.tau_Nm[0] > -14.5)
    assert np.all(r.tau_Nm < -9.5) and np.all(r.tau_Nm > -14.5)
    # a rigid mechanism with prescribed drives follows the rigid IK exactly (observed 4.6e-15 m: round-off)
    assert np.max(np.abs(r.p_m - r.pd_m)) < 1e-13


def test_rigid_static_torque_is_virtual_work(config, rigid_run):
    ref = RigidReference(config)
    theta1 = Kinematics(config).inverse(P0)[:, 0]
    tau_vw = ref.static_torque(theta1)
    np.testing.assert_allclose(rigid_run.tau_Nm[0], tau_vw, atol=1e-5)
    np.testing.assert_allclose(rigid_run.info["static_torque_Nm"], tau_vw, atol=1e-5)


def test_rigid_dynamic_torque_is_lagrange(config, rigid_run):
    ref = RigidReference(config)
    trajectory = smooth_circle()
    for t in (0.25, 0.45):
        k = int(round(t / 1e-3))
        np.testing.assert_allclose(rigid_run.tau_Nm[k], ref.dynamic_torque(trajectory, t), atol=1e-3)


def test_flexible_run_close_to_rigid_with_small_sag(rigid_run, flexible_run):
    f = flexible_run
    assert f.info["rigid"] is False and f.info["elements"] == 4 and f.info["steps"] == 200
    tau_rigid = rigid_run.tau_Nm[: len(f.t_s)]
    # observed: torques within 1.7e-4 of the rigid ones (bound 2x), the platform's sag 1.79e-5 m, all of it the
    # static sag at t = 0 on the smooth start; the sag scales as 1/E: its window (0.7-1.4 x) refuses a doubled
    # or a halved stiffness
    assert np.max(np.abs(f.tau_Nm - tau_rigid) / np.abs(tau_rigid)) < 3.5e-4
    sag = np.abs(f.p_m - f.pd_m)
    assert np.max(sag) < 2.5e-5
    assert 1.25e-5 < np.max(np.abs(f.p_m[0] - f.pd_m[0]))
    assert f.p_m[0, 2] < f.pd_m[0, 2]  # and it is downward


def test_flexible_static_sag_under_payload_converges(config):
    sag = {}
    for n in (2, 4):
        plant = ExudynPlant(config.with_load(3.0), elements=n)
        plant.reset(P0)
        sag[n] = plant.measure().platform_m - P0
    # a few tenths of a mm at 3x payload (SPEC section 2): observed -0.224 mm, the window 0.7-1.4 x (1/E)
    assert -3.14e-4 < sag[4][2] < -1.57e-4
    assert np.max(np.abs(sag[4] - sag[2])) < 0.07 * np.max(np.abs(sag[4]))  # observed 3.5 % from 2 to 4 elements


@pytest.mark.parametrize("rigid", [True, False])
def test_plant_holds_still_with_static_torques(config, rigid):
    plant = ExudynPlant(config, elements=4, rigid=rigid)
    tau = plant.reset(P0)
    ref = RigidReference(config).static_torque(Kinematics(config).inverse(P0)[:, 0])
    np.testing.assert_allclose(tau, ref, rtol=1e-3 if not rigid else 1e-6)
    m0 = plant.measure()
    assert m0.t_s == 0.0 and m0.theta1_rad.shape == (3,) and m0.platform_m.shape == (3,)
    for k in range(100):
        plant.advance((k + 1) * 1e-3, tau)
    m1 = plant.measure()
    assert m1.t_s == pytest.approx(0.1)
    assert np.max(np.abs(m1.theta1_rad - m0.theta1_rad)) < 1e-8
    assert np.max(np.abs(m1.theta1_dot_rad_s)) < 1e-6
    assert np.max(np.abs(m1.platform_m - m0.platform_m)) < 1e-8
    # more torque about +t_1 turns drive 1 in the positive sense
    plant.advance(0.15, tau + np.array([0.5, 0.0, 0.0]))
    m2 = plant.measure()
    assert m2.theta1_rad[0] - m1.theta1_rad[0] > 1e-4 and m2.theta1_dot_rad_s[0] > 0.0


def test_plant_requires_reset(config):
    plant = ExudynPlant(config, rigid=True)
    with pytest.raises(FlexrobotError, match="reset"):
        plant.measure()


def test_plant_interface_like_robot_plant(config):
    """p0 in the constructor, holding_torques, t, platform_dot_m_s and torques as a function of time."""
    plant = ExudynPlant(config, rigid=True, p0=P0)
    tau = plant.holding_torques
    plant.advance(0.02, lambda t: tau + np.array([0.0, 0.0, 0.5 if t > 0.01 else 0.0]))
    m = plant.measure()
    assert plant.t == pytest.approx(0.02) and m.platform_dot_m_s.shape == (3,)
    assert m.theta1_dot_rad_s[2] > 0.0 and abs(m.theta1_dot_rad_s[0]) < m.theta1_dot_rad_s[2]
    assert np.linalg.norm(m.platform_dot_m_s) > 0.0


def test_first_natural_frequency_matches_spec(config):
    """Released from the undeformed shape with the drives held, the platform rings at ~43 Hz (SPEC section 4)."""
    from dataclasses import replace

    cfg = replace(config, damping=replace(config.damping, rayleigh_beta_s=0.0))
    hold = HoldTrajectory(tuple(P0))
    model = ee._ExudynRobot(cfg, P0, False, 4, drives=DriveTable(Kinematics(cfg), hold, 2.5e-4, 0.25))
    rec = []
    model.mbs.SetPostStepUserFunction(lambda mbs, t: rec.append((t, model.platform_position()[0])) or True)
    ss = model.ss
    ss.timeIntegration.endTime, ss.timeIntegration.numberOfSteps = 0.25, 1000
    ss.timeIntegration.generalizedAlpha.spectralRadius = 1.0
    model.mbs.SolveDynamic(ss)
    t, x = np.array(rec).T
    x = x - x.mean()
    up = t[1:][(x[:-1] < 0) & (x[1:] >= 0)]
    freq = 1.0 / np.mean(np.diff(up))
    assert 40.0 < freq < 46.0
