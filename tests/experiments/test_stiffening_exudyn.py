"""Geometric stiffening of the robot under payload, against Exudyn's geometrically exact beams (an
independent formulation that stiffens by its exact kinematics): the static platform sag at P0.

Exudyn's 2-node beams converge slowly (4 elements are 1.1 % short of the converged sag in z at k = 3), ours
(cubic Hermite) are converged at 4 elements: Exudyn runs with 16 here (docs/exudyn.md, mesh study)."""

import dataclasses

import numpy as np
import pytest

from flexrobot.config import EnvironmentConfig, default_config
from flexrobot.dynamics import PrescribedDriveRun
from flexrobot.trajectories import smooth_circle

pytest.importorskip("exudyn")


def _sag_ours_mm(cfg):
    run = PrescribedDriveRun(cfg, smooth_circle(), 0.002)
    return (run.initial_state().q[run.model.platform_slice] - smooth_circle().position(0.0)) * 1e3


def _sag_exudyn_mm(cfg, elements):
    from flexrobot.engines.exudyn_engine import simulate_prescribed

    res = simulate_prescribed(cfg, smooth_circle(), 0.002, elements=elements)
    return (np.asarray(res.info["static_platform_m"]) - smooth_circle().position(0.0)) * 1e3


def test_stiffened_sag_under_payload_matches_exact_beam():
    cfg = default_config().with_load(5.0)
    exu = _sag_exudyn_mm(cfg, 16)
    ours = _sag_ours_mm(cfg)
    linear = _sag_ours_mm(cfg.with_fem(geometric_stiffening=False))
    # measured: x, z within 0.02 % (linear model: 3.6 %, 3.7 % softer)
    assert np.allclose(ours[[0, 2]], exu[[0, 2]], rtol=1e-3)
    assert np.all(np.abs(linear[[0, 2]] / exu[[0, 2]] - 1) > 0.03)


def test_linear_range_agrees_with_and_without_stiffening():
    """Gravity x 0.01 (result x 100): the axial forces are 100 times smaller, so both our variants and
    Exudyn give the linear response (within 0.3 %, as before the stiffening)."""
    base = default_config().with_load(5.0)
    cfg = dataclasses.replace(base, environment=EnvironmentConfig(tuple(0.01 * g for g in base.gravity)))
    exu = 100 * _sag_exudyn_mm(cfg, 16)
    for gs in (True, False):
        ours = 100 * _sag_ours_mm(cfg.with_fem(geometric_stiffening=gs))
        assert np.allclose(ours[[0, 2]], exu[[0, 2]], rtol=3e-3)
