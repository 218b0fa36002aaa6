"""The strain gauges' rows (root_strain_matrix) are the surface strain of the bent link: a tip-loaded cantilever
has w'' = F (L - x) / EI in each bending plane (cubic Hermite elements represent it exactly), at any gauge
position, in every element (the gauge's default position lies in the clamped element only)."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.sensors import root_strain_matrix
from flexrobot.system import RobotModel


@pytest.fixture(scope="module")
def link():
    return RobotModel.from_config(default_config()).link


@pytest.mark.parametrize("fraction", [0.1, 0.4, 0.6, 0.95])
def test_strain_of_a_tip_load_in_each_plane(link, fraction):
    sec, length = link.mesh.section, link.mesh.length_m
    d = np.sqrt(4 * sec.area_m2 / np.pi)  # the round section's diameter (m)
    x = fraction * length
    rows = root_strain_matrix(link, fraction)
    for axis, row, second_moment in ((1, 0, sec.second_moment_z_m4), (2, 1, sec.second_moment_y_m4)):
        q = np.linalg.solve(link.stiffness, link.tip_disp[axis])  # 1 N at the tip along local y or z
        eps = rows @ q
        expected = 0.5 * d * (length - x) / (sec.elastic_modulus_Pa * second_moment)
        assert eps[row] == pytest.approx(expected, rel=1e-9)
        assert abs(eps[1 - row]) < 1e-9 * expected  # the other plane stays straight
