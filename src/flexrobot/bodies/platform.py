"""The moving platform: a rigid body with position P and Cardan angles (paper Eqs. 8-9).

The platform's orientation is R_P = R_x(a) R_y(b) R_z(c) (Cardan x-y-z angles, regular near R_P = I where
the robot works: the rigid mechanism keeps R_P = I, elasticity rotates it by ~1e-4 rad). Its body-frame
angular velocity is omega_bar = G(a, b, c) [a_dot, b_dot, c_dot]. The equations follow from Kane's form
(equivalent to Lagrange's Eq. 7 here): m (P_ddot - g) and G^T (J (G alpha_ddot + G_dot alpha_dot) +
omega_bar x J omega_bar). The payload is a point mass at the platform centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..chain import cross


def cardan_rotation(alpha: np.ndarray) -> np.ndarray:
    """R = R_x(a) R_y(b) R_z(c)."""
    a, b, c = alpha
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    return np.array([
        [cb * cc, -cb * sc, sb],
        [ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb],
        [sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb],
    ])


def cardan_rate_matrix(alpha: np.ndarray) -> np.ndarray:
    """G with omega_bar (body frame) = G alpha_dot."""
    _, b, c = alpha
    cb, sb, cc, sc = np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    return np.array([[cb * cc, sc, 0.0], [-cb * sc, cc, 0.0], [sb, 0.0, 1.0]])


def cardan_rate_product(alpha: np.ndarray, alpha_dot: np.ndarray) -> np.ndarray:
    """G_dot alpha_dot, the velocity-product part of the body angular acceleration."""
    _, b, c = alpha
    ad, bd, cd = alpha_dot
    cb, sb, cc, sc = np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    return np.array([
        (-sb * bd * cc - cb * sc * cd) * ad + cc * cd * bd,
        (sb * bd * sc - cb * cc * cd) * ad - sc * cd * bd,
        cb * bd * ad,
    ])


@dataclass(frozen=True, eq=False)
class PlatformModel:
    """Mass (platform + payload, kg) and body-frame inertia (kg m^2) of the moving platform."""

    mass_kg: float
    inertia_kg_m2: np.ndarray

    @classmethod
    def from_config(cls, config) -> "PlatformModel":
        return cls(mass_kg=config.platform.mass_kg + config.payload_mass_kg,
                   inertia_kg_m2=np.array(config.platform.inertia_kg_m2))

    def mass_matrix(self, alpha: np.ndarray) -> np.ndarray:
        """6x6 mass matrix in (P, alpha)."""
        g = cardan_rate_matrix(alpha)
        out = np.zeros((6, 6))
        out[:3, :3] = self.mass_kg * np.eye(3)
        out[3:, 3:] = g.T @ self.inertia_kg_m2 @ g
        return out

    def forces(self, alpha, alpha_dot, gravity) -> np.ndarray:
        """Gravity and quadratic velocity forces (6,) in (P, alpha)."""
        g = cardan_rate_matrix(alpha)
        w = g @ alpha_dot
        jw = self.inertia_kg_m2 @ w
        out = np.empty(6)
        out[:3] = self.mass_kg * gravity
        out[3:] = -g.T @ (self.inertia_kg_m2 @ cardan_rate_product(alpha, alpha_dot) + cross(w, jw))
        return out

    def kinetic_energy(self, p_dot, alpha, alpha_dot) -> float:
        w = cardan_rate_matrix(alpha) @ alpha_dot
        return 0.5 * self.mass_kg * float(p_dot @ p_dot) + 0.5 * float(w @ self.inertia_kg_m2 @ w)
