"""The condition-number refusals of the inverse kinematics at reachable, nearly singular points.

Two refusals exist: the drive Jacobian d(theta_1)/dP ill-conditioned, and the chains no longer blocking the
platform's rotation (a constraint singularity). For the paper robot with the default limit (50) the first
cannot be met inside the reach checks (the largest condition number over the reachable workspace is ~13,
next to the elbow and driven-link angle limits), so it is exercised with a lower limit; the second is met at
the workspace's upper edge with the default limit. Each is cross-checked against a computation that does
not use the kinematics' own Jacobians: finite differences of the inverse kinematics, and the rank of the
assembled (rigid) model's closure Jacobian with the drives locked.
"""

import dataclasses

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.errors import WorkspaceError
from flexrobot.kinematics import Kinematics
from flexrobot.system import RobotModel

CFG = default_config()
KIN = Kinematics(CFG)
HOME_M = np.array([0.0, 0.0, -0.7])
#: along the segment from HOME to the upper edge, the rotation-blocking condition number rises through the
#: default limit 50 between these two points (43.0 and 61.1)
EDGE_M = np.array([0.278, 0.504, -0.227])
BEFORE_M, BEYOND_M = HOME_M + 0.96 * (EDGE_M - HOME_M), HOME_M + 0.97 * (EDGE_M - HOME_M)
#: a reachable point where chain 1's leg nearly stretches: cond d(theta_1)/dP = 12.79
STRETCHED_M = np.array([-0.35, 0.0, -0.35])


def _kinematics(limit):
    return Kinematics(dataclasses.replace(CFG, limits=dataclasses.replace(CFG.limits, max_condition_number=limit)))


def _fd_drive_jacobian(p, h=1e-6):
    return np.column_stack([(KIN.inverse(p + h * e, check=False)[:, 0] - KIN.inverse(p - h * e, check=False)[:, 0])
                            / (2 * h) for e in np.eye(3)])


def test_drive_jacobian_refusal_runs_at_its_limit():
    cond = np.linalg.cond(_fd_drive_jacobian(STRETCHED_M))
    assert cond == pytest.approx(12.79, abs=0.01)
    _kinematics(12.9).inverse(STRETCHED_M)  # accepted just above
    with pytest.raises(WorkspaceError, match=r"P=\(-0\.35, 0, -0\.35\) is too close to a singularity: condition number "
                                             r"of d\(theta_1\)/dP is 12\.8 \(limit 12\.7; chain \d's drive"):
        _kinematics(12.7).inverse(STRETCHED_M)
    with pytest.raises(WorkspaceError, match="condition number of d"):  # and in the batch form
        _kinematics(12.7).joint_states(np.array([HOME_M, STRETCHED_M]), np.zeros((2, 3)), np.zeros((2, 3)))


def test_the_default_limit_is_not_met_inside_the_reach_checks():
    rng = np.random.default_rng(2)
    worst = 0.0
    for p in rng.uniform([-0.5, -0.5, -1.0], [0.5, 0.5, -0.2], size=(600, 3)):
        try:
            theta = KIN.inverse(p, check=False)
        except WorkspaceError:
            continue
        worst = max(worst, np.linalg.cond(KIN.drive_jacobian_from_theta(theta[None])[0]))
    assert 5.0 < worst < CFG.limits.max_condition_number


def test_constraint_singularity_is_refused_at_the_default_limit():
    KIN.inverse(BEFORE_M)
    with pytest.raises(WorkspaceError, match=r"too close to a constraint singularity: the chains no longer block the "
                                             r"platform's rotation \(condition number 6\d\.\d\)"):
        KIN.inverse(BEYOND_M)


def test_constraint_singularity_is_where_the_locked_robot_loses_its_rotational_rigidity():
    """The assembled rigid model with its drives locked: the closure Jacobian's smallest singular value (relative
    to the largest) falls by an order of magnitude from home to the refused point, and keeps falling."""
    model = RobotModel.from_config(CFG, rigid=True)
    drives = np.zeros((3, model.n_coordinates))
    drives[np.arange(3), model.drive_indices] = 1.0

    def rigidity(p):
        q = model.rigid_coordinates(KIN.inverse(p, check=False), p)
        s = np.linalg.svd(np.vstack((model.constraint_jacobian(q), drives)), compute_uv=False)
        return s[-1] / s[0]

    home, before, beyond, edge = (rigidity(p) for p in (HOME_M, BEFORE_M, BEYOND_M, EDGE_M))
    assert beyond < 0.1 * home
    assert edge < beyond < before
