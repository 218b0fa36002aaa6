"""The damping part of the Newton matrix is the derivative of the dissipative forces: C_t = -dF_diss/dq_dot.

F_diss (joint viscous and smoothed Coulomb friction, Rayleigh damping) is isolated as the difference of the
forces of two robots that differ only in friction and damping (the inertial, gravity and elastic forces cancel
exactly), and differentiated by central differences in q_dot at a state where the drives turn at about the
Coulomb smoothing rate (so the slope c_d/omega_s sech^2(omega/omega_s) is far from its value at rest).
"""

import dataclasses

import numpy as np

from flexrobot.config import DampingConfig, FrictionConfig, default_config
from flexrobot.kinematics import Kinematics
from flexrobot.system import RobotModel

FRICTION = FrictionConfig(drive_viscous_Nm_s_rad=2.0, drive_coulomb_Nm=1.5, passive_viscous_Nm_s_rad=1.0,
                          coulomb_smoothing_rad_s=0.5)


def test_damping_tangent_is_the_derivative_of_the_dissipative_forces():
    base = default_config().with_fem(elements=2)
    lossy = dataclasses.replace(base, friction=FRICTION, damping=DampingConfig(100.0, 1e-3))
    lossless = dataclasses.replace(base, friction=FrictionConfig(0.0, 0.0, 0.0, 0.5), damping=DampingConfig(0.0, 0.0))
    models = [RobotModel.from_config(c) for c in (lossy, lossless)]
    rng = np.random.default_rng(4)
    p = np.array([0.05, 0.03, -0.7])
    n = models[0].n_coordinates
    q = models[0].rigid_coordinates(Kinematics(base).inverse(p), p) + 1e-4 * rng.normal(size=n)
    v = 0.2 * rng.normal(size=n)
    v[models[0].drive_indices] = [0.3, -0.6, 0.9]  # rad/s: 0.6 to 1.8 x the smoothing rate

    def dissipative(vv):
        return models[0].mass_matrix_and_forces(q, vv)[1] - models[1].mass_matrix_and_forces(q, vv)[1]

    eps = 1e-6
    fd = -np.column_stack([(dissipative(v + eps * e) - dissipative(v - eps * e)) / (2 * eps) for e in np.eye(n)])
    c_t = models[0].tangent_stiffness_damping(q, v)[1] - models[1].tangent_stiffness_damping(q, v)[1]
    np.testing.assert_allclose(c_t, fd, rtol=0, atol=1e-7 * np.abs(fd).max())
    # the Coulomb slope is there, at the drives' rates (not at rest)
    drives = models[0].drive_indices
    slope = FRICTION.drive_coulomb_Nm / 0.5 / np.cosh(v[drives] / 0.5) ** 2
    np.testing.assert_allclose(np.diag(c_t)[drives], FRICTION.drive_viscous_Nm_s_rad + slope, rtol=1e-9)
