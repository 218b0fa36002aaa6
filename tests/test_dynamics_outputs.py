"""The plant's logged strain energy (one compiled call over the chains) against the links' own strain_energy_J."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.dynamics import RobotPlant


@pytest.mark.parametrize("fem", [{}, {"geometric_stiffening": False}, {"elements": 2, "modes": 2}])
def test_logged_strain_energy_is_the_links_strain_energy(fem):
    plant = RobotPlant(default_config().with_fem(**fem), np.array([0.1, 0.0, -0.7]))
    link, rng = plant.model.link, np.random.default_rng(3)
    for scale in (0.0, 1e-4, 1e-2):  # the static sag, then elastic states of growing size (the geometric part grows)
        for sl in plant.model.elastic_slices():
            plant.state.q[sl] += scale * rng.standard_normal(sl.stop - sl.start)
        expected = sum(link.strain_energy_J(plant.state.q[sl]) for sl in plant.model.elastic_slices())
        assert plant.outputs()["strain_energy_J"] == pytest.approx(expected, rel=1e-14, abs=0.0)


def test_a_rigid_plant_logs_no_strain_energy():
    plant = RobotPlant(default_config(), np.array([0.1, 0.0, -0.7]), rigid=True)
    assert plant.outputs()["strain_energy_J"] == 0.0
