"""Platform kinematics: Cardan rate matrix and its derivative against finite differences."""

import numpy as np

from flexrobot.bodies.platform import cardan_rate_matrix, cardan_rate_product, cardan_rotation


def _vee(m):
    return np.array([m[2, 1], m[0, 2], m[1, 0]])


def test_rotation_is_orthonormal_and_rate_matrix_is_body_angular_velocity():
    rng = np.random.default_rng(3)
    for _ in range(5):
        alpha, alpha_dot = rng.normal(size=3) * 0.3, rng.normal(size=3)
        rot = cardan_rotation(alpha)
        assert np.allclose(rot.T @ rot, np.eye(3), atol=1e-14) and np.isclose(np.linalg.det(rot), 1.0)
        h = 1e-6
        rdot = (cardan_rotation(alpha + h * alpha_dot) - cardan_rotation(alpha - h * alpha_dot)) / (2 * h)
        assert np.allclose(_vee(rot.T @ rdot), cardan_rate_matrix(alpha) @ alpha_dot, atol=1e-8)
        gdot = (cardan_rate_matrix(alpha + h * alpha_dot) - cardan_rate_matrix(alpha - h * alpha_dot)) / (2 * h)
        assert np.allclose(gdot @ alpha_dot, cardan_rate_product(alpha, alpha_dot), atol=1e-8)
