"""Compile the package's numba kernels that the fast report does not call into their on-disk caches.

The Makefile's compile step (after the install) runs ``flexrobot paper --fast``, which calls every kernel the report
uses, then this script for the package's other entry points into compiled code: the batch plants
(:class:`~flexrobot.batch.PlantBatch`, the vector Gymnasium environment), the flexible model's batch evaluation,
the rigid model's task-space batch, the geometric stiffening's force and the payload estimator's step on the Python
loop. Each is called once on a tiny case; numba compiles it at that first call and keeps it, so later processes
(the test suite's workers, a user's notebook) load it instead of compiling it again.

Usage::

    .venv/bin/python tools/compile_kernels.py
"""

from __future__ import annotations

import numpy as np

from flexrobot.batch import PlantBatch
from flexrobot.config import default_config
from flexrobot.control.payload_id import PayloadEstimator
from flexrobot.dynamics import RobotPlant
from flexrobot.fem.geometric import GeometricStiffening
from flexrobot.inverse_dynamics import RigidModel
from flexrobot.spinup import krb_mesh
from flexrobot.system import RobotModel


def main() -> None:
    config = default_config()
    for rigid in (False, True):
        plants = [RobotPlant(config, np.array([0.05 * i, 0.0, -0.7]), rigid=rigid) for i in range(2)]
        batch = PlantBatch(plants)
        batch.advance(0.002, np.array([p.holding_torques for p in plants]))
        batch.measure()
    model = RobotModel.from_config(config)
    model.mass_matrices_and_forces(np.zeros((2, model.n_coordinates)), np.zeros((2, model.n_coordinates)))
    RigidModel(config).task_dynamics_batch([[0.1, 0.0, -0.7]], np.zeros((1, 3)))
    GeometricStiffening.from_mesh(krb_mesh(1)).internal_force(np.zeros(6))
    y = np.array([0.0, 0.0, 10.0])
    estimator = PayloadEstimator(lambda t_s, theta, theta_dot, theta_ddot: (np.zeros(3), y))
    for k in range(3):
        estimator.update(1e-3 * k, np.zeros(3), np.zeros(3), 3.0 * y, regressor_desired=y, s=np.ones(3))


if __name__ == "__main__":
    main()
