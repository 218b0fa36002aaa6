"""The moving platform: a rigid body with position P and Cardan angles (paper Eqs. 8-9).

The platform's orientation is R_P = R_x(a) R_y(b) R_z(c) (Cardan x-y-z angles, regular near R_P = I where
the robot works: the rigid mechanism keeps R_P = I, elasticity rotates it by ~1e-4 rad). Its body-frame
angular velocity is omega_bar = G(a, b, c) [a_dot, b_dot, c_dot]. The equations follow from Kane's form
(equivalent to Lagrange's Eq. 7 here): m (P_ddot - g) and G^T (J (G alpha_ddot + G_dot alpha_dot) +
omega_bar x J omega_bar). The payload is a point mass at the platform centre.

The formulas are written once, as compiled kernels that fill given arrays (``*_into``), so that the
robot's assembled evaluation (:mod:`flexrobot.system`) calls the same code without allocating; the
functions returning new arrays are thin wrappers for Python callers.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numba import njit


@njit(cache=True)
def cardan_rotation_into(alpha, out):
    """out (3x3) = R_x(a) R_y(b) R_z(c)."""
    a, b, c = alpha[0], alpha[1], alpha[2]
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    out[0, 0], out[0, 1], out[0, 2] = cb * cc, -cb * sc, sb
    out[1, 0], out[1, 1], out[1, 2] = ca * sc + sa * sb * cc, ca * cc - sa * sb * sc, -sa * cb
    out[2, 0], out[2, 1], out[2, 2] = sa * sc - ca * sb * cc, sa * cc + ca * sb * sc, ca * cb


@njit(cache=True)
def cardan_rate_matrix_into(alpha, out):
    """out (3x3) = G with omega_bar (body frame) = G alpha_dot."""
    b, c = alpha[1], alpha[2]
    cb, sb, cc, sc = np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    out[0, 0], out[0, 1], out[0, 2] = cb * cc, sc, 0.0
    out[1, 0], out[1, 1], out[1, 2] = -cb * sc, cc, 0.0
    out[2, 0], out[2, 1], out[2, 2] = sb, 0.0, 1.0


@njit(cache=True)
def cardan_rate_product_into(alpha, alpha_dot, out):
    """out (3,) = G_dot alpha_dot, the velocity-product part of the body angular acceleration."""
    b, c = alpha[1], alpha[2]
    ad, bd, cd = alpha_dot[0], alpha_dot[1], alpha_dot[2]
    cb, sb, cc, sc = np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    out[0] = (-sb * bd * cc - cb * sc * cd) * ad + cc * cd * bd
    out[1] = (sb * bd * sc - cb * cc * cd) * ad - sc * cd * bd
    out[2] = cb * bd * ad


@njit(cache=True)
def platform_dynamics_into(mass_kg, inertia, gravity, alpha, alpha_dot, mass_out, force_out, offset):
    """Mass matrix (6x6) and gravity + quadratic velocity forces (6,) in (P, alpha), written into
    ``mass_out[offset:offset+6, offset:offset+6]`` and ``force_out[offset:offset+6]``."""
    g = np.empty((3, 3))
    cardan_rate_matrix_into(alpha, g)
    gd = np.empty(3)
    cardan_rate_product_into(alpha, alpha_dot, gd)
    o = offset
    for i in range(6):
        for j in range(6):
            mass_out[o + i, o + j] = 0.0
    for i in range(3):
        mass_out[o + i, o + i] = mass_kg
        force_out[o + i] = mass_kg * gravity[i]
    w, jw, h = np.empty(3), np.empty(3), np.empty(3)
    for i in range(3):
        w[i] = g[i, 0] * alpha_dot[0] + g[i, 1] * alpha_dot[1] + g[i, 2] * alpha_dot[2]
    for i in range(3):
        jw[i] = inertia[i, 0] * w[0] + inertia[i, 1] * w[1] + inertia[i, 2] * w[2]
        h[i] = inertia[i, 0] * gd[0] + inertia[i, 1] * gd[1] + inertia[i, 2] * gd[2]
    h[0] += w[1] * jw[2] - w[2] * jw[1]
    h[1] += w[2] * jw[0] - w[0] * jw[2]
    h[2] += w[0] * jw[1] - w[1] * jw[0]
    for i in range(3):
        force_out[o + 3 + i] = -(g[0, i] * h[0] + g[1, i] * h[1] + g[2, i] * h[2])
        for j in range(3):
            s = 0.0
            for k in range(3):
                s += g[k, i] * (inertia[k, 0] * g[0, j] + inertia[k, 1] * g[1, j] + inertia[k, 2] * g[2, j])
            mass_out[o + 3 + i, o + 3 + j] = s


def _vector3(alpha) -> np.ndarray:
    return np.ascontiguousarray(alpha, dtype=np.float64)


def cardan_rotation(alpha: np.ndarray) -> np.ndarray:
    """R = R_x(a) R_y(b) R_z(c) (paper Eq. 8).

    Parameters
    ----------
    alpha : array_like (3,)
        Cardan angles (a, b, c) (rad).

    Examples
    --------
    >>> r = cardan_rotation([0.0, 0.0, np.pi / 2])   # a quarter turn about z
    >>> bool(np.allclose(r, [[0, -1, 0], [1, 0, 0], [0, 0, 1]]))
    True
    """
    out = np.empty((3, 3))
    cardan_rotation_into(_vector3(alpha), out)
    return out


def cardan_rate_matrix(alpha: np.ndarray) -> np.ndarray:
    """G with omega_bar (body frame) = G alpha_dot (paper Eq. 9).

    Parameters
    ----------
    alpha : array_like (3,)
        Cardan angles (a, b, c) (rad).

    Examples
    --------
    >>> bool(np.allclose(cardan_rate_matrix(np.zeros(3)), np.eye(3)))   # at R = I, omega_bar = alpha_dot
    True
    """
    out = np.empty((3, 3))
    cardan_rate_matrix_into(_vector3(alpha), out)
    return out


def cardan_rate_product(alpha: np.ndarray, alpha_dot: np.ndarray) -> np.ndarray:
    """G_dot alpha_dot, the velocity-product part of the body angular acceleration.

    Parameters
    ----------
    alpha : array_like (3,)
        Cardan angles (a, b, c) (rad).
    alpha_dot : array_like (3,)
        Their rates (rad/s).

    Examples
    --------
    >>> cardan_rate_product(np.zeros(3), np.ones(3))   # (rad/s^2)
    array([ 1., -1.,  1.])
    """
    out = np.empty(3)
    cardan_rate_product_into(_vector3(alpha), _vector3(alpha_dot), out)
    return out


@dataclass(frozen=True, eq=False)
class PlatformModel:
    """Mass (platform + payload, kg) and body-frame inertia (kg m^2) of the moving platform.

    Attributes
    ----------
    mass_kg : float
        Platform plus payload mass m (kg); the payload is a point mass at the centre.
    inertia_kg_m2 : ndarray (3, 3)
        Body-frame inertia J about the platform centre (kg m^2).

    Examples
    --------
    >>> p = PlatformModel(2.0, np.diag([0.1, 0.1, 0.2]))
    >>> p.mass_kg, p.inertia_kg_m2.diagonal()
    (2.0, array([0.1, 0.1, 0.2]))
    """

    mass_kg: float
    inertia_kg_m2: np.ndarray

    @classmethod
    def from_config(cls, config) -> "PlatformModel":
        """The platform of ``config`` with its payload (``config.payload_mass_kg``) added to the mass.

        Parameters
        ----------
        config : RobotConfig
            The robot (e.g. :func:`flexrobot.config.default_config`).

        Examples
        --------
        >>> from flexrobot.config import default_config
        >>> PlatformModel.from_config(default_config()).mass_kg   # 1 kg platform, no payload
        1.0
        """
        return cls(mass_kg=config.platform.mass_kg + config.payload_mass_kg,
                   inertia_kg_m2=np.array(config.platform.inertia_kg_m2, dtype=float))
