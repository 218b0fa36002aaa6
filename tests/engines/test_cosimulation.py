"""Co-simulation: our controllers closing the loop around the Exudyn plant (the paper's ADAMS/Control)."""

import numpy as np
import pytest

from flexrobot.config import default_config
from flexrobot.engines.exudyn_engine import ExudynPlant
from flexrobot.simulation import Scenario, build_controller, simulate_closed_loop
from flexrobot.trajectories import smooth_circle


@pytest.mark.parametrize("name,params", [("pid", {}), ("asmnn", {"weights": np.zeros((5, 3))})])
def test_cosimulation_with_exudyn_stays_stable(name, params):
    cfg = default_config()
    scenario = Scenario(load_factor=1.0)
    trajectory = smooth_circle()
    controller = build_controller(name, cfg, scenario, trajectory, **params)
    plant = ExudynPlant(scenario.plant_config(cfg), p0=trajectory.position(0.0))
    res = simulate_closed_loop(cfg, controller, trajectory, 0.3, scenario, plant=plant)
    assert len(res.t_s) == 300 and np.all(np.isfinite(res.p_m))
    dev = np.abs(res.deviation_mm)
    assert dev.max() < 100.0  # bounded (mm)
    # the robot is held: the error does not grow over the last third of the run
    assert dev[-100:].max() < 2.0 * dev[:200].max() + 1.0
