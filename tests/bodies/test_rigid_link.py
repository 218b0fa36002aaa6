"""The rigid rods' two point masses reproduce a uniform rod's mass, centre of mass and inertia (paper Eq. 5)."""

import dataclasses

import numpy as np
import pytest

from flexrobot.bodies.rigid_link import RodModel


@pytest.mark.parametrize("mass_kg,length_m", [(1.8, 0.4), (0.35, 1.25), (3.0, 0.05)])
def test_two_points_carry_the_rods_mass_moments(mass_kg, length_m):
    rod = RodModel(mass_kg, length_m)
    x, w = rod.positions_m, rod.weights_kg
    assert np.all((x > 0.0) & (x < length_m)) and np.all(w > 0.0)
    # int_0^l (m / l) x^k dx = m l^k / (k + 1): exact up to k = 3 for the two-point Gauss rule
    for k in range(4):
        assert np.sum(w * x**k) == pytest.approx(mass_kg * length_m**k / (k + 1), rel=1e-13)
    assert np.sum(w * (x - length_m / 2) ** 2) == pytest.approx(mass_kg * length_m**2 / 12, rel=1e-13)


def test_the_rod_is_an_immutable_description():
    rod = RodModel(1.8, 0.4)
    with pytest.raises(dataclasses.FrozenInstanceError):
        rod.mass_kg = 2.0
