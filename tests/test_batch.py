"""PlantBatch: N plants in one compiled call follow the same trajectories, bit for bit, as N RobotPlants
advanced alone with the same torques; a failing plant stops alone; mixed batches and bad input are refused."""

import numpy as np
import pytest

from flexrobot.batch import MEASURE_COLUMNS, PlantBatch
from flexrobot.config import default_config
from flexrobot.dynamics import RobotPlant
from flexrobot.errors import FlexrobotError, SimulationError

CONFIG = default_config().with_load(3.0)  # payload and the scenario-free plant: friction, damping, 4 elements
STARTS = [np.array([x, y, -0.7]) for x, y in ((0.0, 0.0), (0.1, 0.0), (0.0, -0.05))]
PERIOD_S = 2e-3  # two steps of h = 1 ms per call


def _torques(plants, k):
    """Holding torques plus a different 2 N m sinusoid per plant (N m)."""
    hold = np.array([p.holding_torques for p in plants])
    return hold + 2.0 * np.sin(20.0 * k * PERIOD_S + np.arange(len(plants)))[:, None]


def test_batch_equals_separate_plants_bit_for_bit():
    plants = [RobotPlant(CONFIG, p0) for p0 in STARTS]
    plants[2].advance(0.003, plants[2].holding_torques)  # a plant already under way: other time, factors in use
    batch = PlantBatch(plants)
    for k in range(15):
        tau = _torques(plants, k)
        batch.advance(PERIOD_S, tau)
        for i, plant in enumerate(plants):
            plant.advance(plant.t + PERIOD_S, tau[i])
    for i, plant in enumerate(plants):
        state = batch.state(i)
        assert state.t == plant.t
        for name in ("q", "v", "acc", "a", "lam"):  # the same compiled step on the same numbers: the same bits
            np.testing.assert_array_equal(getattr(state, name), getattr(plant.state, name))
        m, row = plant.measure(), batch.measure()[i]
        np.testing.assert_array_equal(row[:12], np.concatenate((m.theta1_rad, m.theta1_dot_rad_s, m.platform_m,
                                                                m.platform_dot_m_s)))
        np.testing.assert_allclose(row[12:], m.strain, rtol=0, atol=1e-15 * np.abs(m.strain).max())  # BLAS sum order
        member = batch.member(i).measure()
        np.testing.assert_array_equal(member.strain, m.strain)
    assert batch.t[2] == pytest.approx(0.033) and not batch.failed.any()
    assert len(MEASURE_COLUMNS) == 12 and batch.measure().shape == (3, 18)


def test_a_diverging_plant_is_reported_and_stops_alone():
    plants = [RobotPlant(CONFIG, p0) for p0 in STARTS]
    batch = PlantBatch(plants)
    for k in range(5):
        tau = _torques(plants, k)
        tau[1] += 1e6  # N m: plant 1's Newton iteration blows up in its first step
        batch.advance(PERIOD_S, tau)
        for i in (0, 2):
            plants[i].advance(plants[i].t + PERIOD_S, tau[i])
    assert batch.failed.tolist() == [False, True, False]
    assert list(batch.errors) == [1] and "t = 0.001 s" in batch.errors[1]
    assert batch.t.tolist() == [0.01, 0.0, 0.01]  # plant 1 kept its last converged state: the start
    np.testing.assert_array_equal(batch.q[1], plants[1].state.q)
    for i in (0, 2):
        np.testing.assert_array_equal(batch.q[i], plants[i].state.q)
    with pytest.raises(SimulationError, match=r"1 of 3 plants failed: plant 1: t = 0.001 s"):
        batch.check()
    batch.load(1, plants[1])  # a reset plant goes on
    batch.advance(PERIOD_S, _torques(plants, 0))
    assert not batch.failed.any() and batch.errors == {}


def test_active_mask_and_load_continue_a_plant_exactly():
    plant = RobotPlant(CONFIG, STARTS[1])
    alone = RobotPlant(CONFIG, STARTS[1])
    batch = PlantBatch([plant, plant])
    tau = np.tile(plant.holding_torques + 1.0, (2, 1))
    batch.advance(0.004, tau, active=np.array([False, True]))
    alone.advance(0.004, tau[1])
    assert batch.t.tolist() == [0.0, 0.004]
    np.testing.assert_array_equal(batch.q[0], plant.state.q)
    np.testing.assert_array_equal(batch.q[1], alone.state.q)


def test_mixed_batch_and_bad_input_are_clear_errors():
    plant = RobotPlant(CONFIG, STARTS[0])
    with pytest.raises(FlexrobotError, match=r"N = 0"):
        PlantBatch([])
    with pytest.raises(FlexrobotError, match=r"plant 1 differs from plant 0 in its robot \(payload\)"):
        PlantBatch([plant, RobotPlant(default_config(), STARTS[0])])
    with pytest.raises(FlexrobotError, match=r"plant 1 differs .* rigid"):
        PlantBatch([plant, RobotPlant(CONFIG, STARTS[0], rigid=True)])
    with pytest.raises(FlexrobotError, match=r"plant 0 \(str\) has no compiled stepper"):
        PlantBatch(["a plant"])
    batch = PlantBatch([plant, plant])
    with pytest.raises(FlexrobotError, match=r"tau_Nm has shape \(3,\); expected \(2, 3\)"):
        batch.advance(0.001, plant.holding_torques)
    with pytest.raises(FlexrobotError, match=r"whole number of steps"):
        batch.advance(0.0015, np.zeros((2, 3)))
    with pytest.raises(FlexrobotError, match=r"active must be 2 booleans"):
        batch.advance(0.001, np.zeros((2, 3)), active=[1, 0])
    with pytest.raises(FlexrobotError, match=r"plant index 2"):
        batch.load(2, plant)
    with pytest.raises(FlexrobotError, match=r"plant 0 differs .* payload"):
        batch.load(0, RobotPlant(default_config(), STARTS[0]))
