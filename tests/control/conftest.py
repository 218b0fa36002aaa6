"""Stand-ins for the controller tests: a small nominal model, a plant built from it, and a closed loop.

The tests get them through the ``standin`` fixture (the project runs pytest with --import-mode=importlib,
so test modules cannot import this file).

The stand-in model has three coupled drives with constant inertia,
    tau = M theta_ddot + D theta_dot + g(theta),   g_i = G_i cos(theta_i)   (or constant G_i),
which is the NominalModel protocol (torques, mass_matrix) of flexrobot.control. The plant is such a model
(possibly with other parameters) plus a disturbance torque d(t, theta, theta_dot), integrated by RK4 with the
controller's torque held over each control period (zero-order hold).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.control.compiled import law_kernel, plus_reference_kernel
from flexrobot.sensors import Measurement, SensorModel, Sensors
from flexrobot.control import Reference
from flexrobot.kinematics import Kinematics
from flexrobot.trajectories import smooth_circle

BASE_INERTIA_KG_M2 = np.array([0.40, 0.35, 0.45])
COUPLING_KG_M2 = 0.08


class StandInModel:
    """Three drives with a constant, coupled inertia, viscous friction and gravity (drive coordinates)."""

    def __init__(self, inertia_kg_m2=BASE_INERTIA_KG_M2, coupling_kg_m2=COUPLING_KG_M2, viscous_Nm_s_rad=0.5,
                 gravity_Nm=(-12.0, -11.0, -13.0), gravity_depends_on_angle=True):
        self.M = np.diag(np.asarray(inertia_kg_m2, dtype=float)) + coupling_kg_m2 * (np.ones((3, 3)) - np.eye(3))
        self.D = np.full(3, viscous_Nm_s_rad) if np.ndim(viscous_Nm_s_rad) == 0 else np.asarray(viscous_Nm_s_rad)
        self.G = np.asarray(gravity_Nm, dtype=float)
        self.gravity_depends_on_angle = gravity_depends_on_angle

    def gravity(self, theta):
        return self.G * np.cos(theta) if self.gravity_depends_on_angle else self.G

    def torques(self, theta1, theta1_dot, theta1_ddot):
        return self.M @ theta1_ddot + self.D * theta1_dot + self.gravity(theta1)

    def mass_matrix(self, theta1):
        return self.M.copy()


class StandInPlant:
    """A stand-in model as the 'true' robot, plus a disturbance torque ``disturbance(t, theta, theta_dot)``."""

    def __init__(self, model, disturbance=None):
        self.model = model
        self.disturbance = disturbance
        self._inverse_inertia = np.linalg.inv(model.M)  # constant: one inverse, not a solve per RK4 stage

    def acceleration(self, t, theta, theta_dot, tau):
        rhs = tau - self.model.D * theta_dot - self.model.gravity(theta)
        if self.disturbance is not None:
            rhs = rhs + self.disturbance(t, theta, theta_dot)
        return self._inverse_inertia @ rhs


def exact_sensors(controller, period_s=1e-3, fusion_hz=1.0):
    """Sensors without noise: they only form the controller's tracking error (flexrobot.sensors)."""
    model = SensorModel(encoder_noise_rad=0.0, platform_noise_m=0.0, fusion_hz=fusion_hz)
    return Sensors(model, period_s, controller.reference, controller.measurement)


def measurement(controller, t, theta, theta_dot, p=None, p_dot=None, sensors=None):
    """One exact measurement with the controller's tracking error."""
    sensors = sensors or exact_sensors(controller)
    return sensors.with_error(Measurement(t, np.asarray(theta, float), np.asarray(theta_dot, float),
                                          None if p is None else np.asarray(p, float),
                                          None if p_dot is None else np.asarray(p_dot, float)))


def run_closed_loop(controller, plant, t_end_s, theta0, theta_dot0=None, substeps=2, kinematics=None,
                    on_step=None):
    """Fixed-step closed loop: controller at its rate (ZOH), plant by RK4 with ``substeps`` per period.

    With ``kinematics`` the measurement also has the platform position (forward kinematics of theta) and
    velocity. ``on_step(k, t, theta, theta_dot, controller)`` is called after each controller call.
    Returns a dict of arrays: t_s, theta, theta_dot, tau.
    """
    dt = 1.0 / controller.control_rate_hz
    n = int(round(t_end_s / dt))
    theta = np.array(theta0, dtype=float)
    theta_dot = np.zeros(3) if theta_dot0 is None else np.array(theta_dot0, dtype=float)
    controller.reset()
    tabulate = getattr(controller.reference, "tabulate", None)
    if tabulate is not None:  # the control instants' references at once, as Run.closed_loop does
        tabulate(dt * np.arange(n))
    sensors = exact_sensors(controller, dt)
    out = {"t_s": [], "theta": [], "theta_dot": [], "tau": []}
    p_guess = None
    h = dt / substeps
    for k in range(n):
        t = k * dt
        p = p_dot = None
        if kinematics is not None:
            p_guess = kinematics.platform_position(theta, guess=p_guess)
            jac = kinematics.drive_jacobian(p_guess)
            p, p_dot = p_guess.copy(), np.linalg.solve(jac, theta_dot)
        meas = sensors.with_error(Measurement(t, theta.copy(), theta_dot.copy(), p, p_dot))
        tau = np.asarray(controller.torque(t, meas), dtype=float)
        if on_step is not None:
            on_step(k, t, theta, theta_dot, controller)
        for a, b in (("t_s", t), ("theta", theta.copy()), ("theta_dot", theta_dot.copy()), ("tau", tau)):
            out[a].append(b)
        for j in range(substeps):
            ts = t + j * h
            f = lambda tt, x, v: (v, plant.acceleration(tt, x, v, tau))  # noqa: E731
            k1x, k1v = f(ts, theta, theta_dot)
            k2x, k2v = f(ts + h / 2, theta + h / 2 * k1x, theta_dot + h / 2 * k1v)
            k3x, k3v = f(ts + h / 2, theta + h / 2 * k2x, theta_dot + h / 2 * k2v)
            k4x, k4v = f(ts + h, theta + h * k3x, theta_dot + h * k3v)
            theta = theta + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            theta_dot = theta_dot + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return {key: np.array(v) for key, v in out.items()}


class AnalyticReference:
    """A cheap reference with closed forms (no inverse kinematics), for loops that need it at every RK4 stage.

    theta_d = theta0 + a sin(w t); P_d = centre + J^-1 (theta_d - theta0) with a constant Jacobian J.
    """

    def __init__(self, theta0=(0.25, 0.11, 0.43), amplitude_rad=(0.05, -0.04, 0.03), omega_rad_s=2.0):
        self.theta0 = np.array(theta0)
        self.a = np.array(amplitude_rad)
        self.w = omega_rad_s
        self.jac = np.array([[-1.7, 0.28, -2.3], [1.2, -1.4, -2.2], [1.1, 1.8, -1.8]])
        self.centre = np.array([0.06, 0.08, -0.7])

    def joint(self, t_s):
        s, c, w = np.sin(self.w * t_s), np.cos(self.w * t_s), self.w
        return self.theta0 + self.a * s, self.a * w * c, -self.a * w * w * s

    def task(self, t_s):
        th, thd, thdd = self.joint(t_s)
        inv = np.linalg.inv(self.jac)
        return self.centre + inv @ (th - self.theta0), inv @ thd, inv @ thdd

    def drive_jacobian(self, t_s):
        return self.jac


def sensor_vector(m):
    """The compiled loop's measurement vector (``sensors_kernel``): theta, theta_dot, P, P_dot (0 when not
    measured), e, e_dot, then the gauges' strains and strain rates if the measurement has them."""
    parts = [m.theta1_rad, m.theta1_dot_rad_s,
             np.zeros(3) if m.platform_m is None else m.platform_m,
             np.zeros(3) if m.platform_dot_m_s is None else m.platform_dot_m_s, m.error_rad, m.error_dot_rad_s]
    if m.strain is not None:
        parts += [m.strain, m.strain_rate_1_s]
    return np.concatenate([np.asarray(p, dtype=float) for p in parts])


def replay_law(python, compiled, ms, code, times=None):
    """Two identical controllers on the same measurements ``ms``: ``python`` through its ``torque``, ``compiled``
    through ``law_kernel`` (its law must have ``code``), at ``times`` (default: the measurements' times).

    Returns the Python and the compiled torques (n, 3), the compiled law after ``finish``, and the drive references
    (theta_d, theta_dot_d) before each call, (n, 2, 3): the Python controller's and what ``plus_reference_kernel``
    wrote (NaN where it writes nothing).
    """
    times = np.array([m.t_s for m in ms]) if times is None else times
    law = compiled.compiled(times)
    assert law is not None and law.code == code
    want, got, ref_want, ref_got = [], [], [], []
    for k, m in enumerate(ms):
        theta_d, theta_dot_d = np.full(3, np.nan), np.full(3, np.nan)
        plus_reference_kernel(law.code, k, times[k], law.plus, theta_d, theta_dot_d)
        ref_got.append((theta_d, theta_dot_d))
        ref_want.append(python.reference.joint(times[k])[:2])
        want.append(python.torque(times[k], m))
        tau = np.full(3, np.nan)
        dt = 0.0 if k == 0 else times[k] - times[k - 1]
        assert law_kernel(law.code, k, times[k], dt, sensor_vector(m), law.tables, law.params, law.state,
                          law.nominal, law.plus, tau) == 0
        got.append(tau)
    law.finish(len(ms), times)
    return np.array(want), np.array(got), law, (np.array(ref_want), np.array(ref_got))


@pytest.fixture(scope="session")
def replay():
    """The compiled laws' replay against the Python laws (:func:`replay_law`, :func:`sensor_vector`)."""
    return SimpleNamespace(law=replay_law, sensor_vector=sensor_vector)


@pytest.fixture(scope="session")
def kinematics():
    return Kinematics(default_config())


@pytest.fixture(scope="session")
def reference(kinematics):
    """The smooth-start circle (shared, so its inverse kinematics is cached across tests)."""
    return Reference(kinematics, smooth_circle())


@pytest.fixture()
def nominal():
    return StandInModel()


@pytest.fixture(scope="session")
def standin():
    """The stand-ins: Model, Plant, AnalyticReference, run (the closed loop), BASE_INERTIA_KG_M2."""
    return SimpleNamespace(Model=StandInModel, Plant=StandInPlant, AnalyticReference=AnalyticReference,
                           run=run_closed_loop, measurement=measurement, exact_sensors=exact_sensors,
                           BASE_INERTIA_KG_M2=BASE_INERTIA_KG_M2)
