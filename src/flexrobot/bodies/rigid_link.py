"""Rigid uniform slender rods (driving and intermediate links; paper Eq. 5).

A uniform rod's kinetic energy, for any rigid motion, is a quadratic in the position x along it, so the
two-point Gauss rule integrates it exactly: two point masses of m/2 at x = l (1/2 -+ 1/(2 sqrt 3))
reproduce the rod's mass, centre of mass and inertia m l^2/12 about its centre. The dynamics of the
rods then come from the same point-mass sum as the flexible link's (M = sum m_p J_p^T J_p).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class RodModel:
    """Quadrature points of a uniform slender rod of ``mass_kg`` and ``length_m``."""

    mass_kg: float
    length_m: float

    @property
    def positions_m(self) -> np.ndarray:
        """Distances of the two points from the rod's joint end."""
        h = 0.5 / np.sqrt(3.0)
        return self.length_m * np.array([0.5 - h, 0.5 + h])

    @property
    def weights_kg(self) -> np.ndarray:
        return np.full(2, 0.5 * self.mass_kg)
