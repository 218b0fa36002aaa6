"""The flexible link's elastic mass matrix two ways, and its description immutable.

``FlexibleLinkModel.mass`` is the FE consistent mass projected on the link's basis (full FE or Craig-Bampton
modes); the system's kernel builds the same block from the Gauss points, sum m_p N_p^T N_p + sum J_p N_t,p^T
N_t,p. Both must agree to rounding, and the block must be symmetric positive definite.
"""

import dataclasses

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.kinematics import Kinematics
from flexrobot.system import RobotModel


@pytest.mark.parametrize("elements,modes", [(3, 0), (4, 3)])
def test_link_mass_is_the_kernels_quadrature_mass(elements, modes):
    cfg = default_config().with_fem(elements=elements, modes=modes)
    model = RobotModel.from_config(cfg)
    p = np.array([0.05, 0.03, -0.7])
    q = model.rigid_coordinates(Kinematics(cfg).inverse(p), p)
    mass, _ = model.mass_matrix_and_forces(q, np.zeros(model.n_coordinates))
    link = model.link
    assert np.allclose(link.mass, link.mass.T, rtol=0, atol=1e-14 * np.abs(link.mass).max())
    assert np.linalg.eigvalsh(link.mass).min() > 0.0
    for s in model.elastic_slices():
        np.testing.assert_allclose(mass[s, s], link.mass, rtol=0, atol=1e-12 * np.abs(link.mass).max())


def test_the_link_is_an_immutable_description():
    link = RobotModel.from_config(default_config()).link
    with pytest.raises(dataclasses.FrozenInstanceError):
        link.mass = None
