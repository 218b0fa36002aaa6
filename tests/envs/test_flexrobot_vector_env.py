"""The vector environment on a PlantBatch: the same observations, rewards, ends and infos as Gymnasium's
SyncVectorEnv of the single environment (same seeds, same actions), in each autoreset mode; registration; errors."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import flexrobot.envs  # noqa: F401  (registers the environment)
from flexrobot.envs import ENV_ID, FlexRobotEnv, FlexRobotVectorEnv
from flexrobot.errors import FlexrobotError

N_ENVS = 3
#: short episodes (autoreset within the test), other circles per seed, payload, two control periods per step
OPTIONS = dict(episode_s=0.006, trajectory="random-circle", payload=2.0, frame_skip=2)


def _assert_same(ours, theirs):
    for a, b in zip(ours[:-1], theirs[:-1]):
        np.testing.assert_array_equal(a, b)
    info_a, info_b = ours[-1], theirs[-1]
    assert info_a.keys() == info_b.keys()
    for key in ("t_s", "_t_s", "tau_Nm", "termination_reason", "payload"):
        if key in info_a:
            np.testing.assert_array_equal(info_a[key], info_b[key])


@pytest.mark.parametrize("mode", [AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP])
def test_vector_env_equals_sync_vector_env_of_single_envs(mode):
    ours = gym.make_vec(ENV_ID, num_envs=N_ENVS, autoreset_mode=mode, **OPTIONS)
    assert isinstance(ours.unwrapped, FlexRobotVectorEnv) and ours.metadata["autoreset_mode"] == mode
    theirs = gym.vector.SyncVectorEnv([lambda: FlexRobotEnv(**OPTIONS)] * N_ENVS, autoreset_mode=mode)
    _assert_same(ours.reset(seed=5), theirs.reset(seed=5))
    rng = np.random.default_rng(1)
    ends = 0
    for k in range(8):
        actions = rng.uniform(-0.2, 0.2, (N_ENVS, 3)).astype(np.float32)
        a, b = ours.step(actions), theirs.step(actions)
        _assert_same(a, b)
        assert ours.observation_space.contains(a[0]) and a[1].dtype == np.float64
        ends += int(a[3].sum())
    assert ends >= N_ENVS  # every environment reached its episode's end and was reset
    ours.close()


def test_a_diverging_environment_terminates_alone_and_is_reset():
    options = dict(episode_s=0.02, torque_scale_Nm=1e6)  # an action of 1: 1e6 N m, the step's Newton blows up
    ours = FlexRobotVectorEnv(2, **options)
    theirs = gym.vector.SyncVectorEnv([lambda: FlexRobotEnv(**options)] * 2)
    _assert_same(ours.reset(seed=0), theirs.reset(seed=0))
    actions = np.zeros((2, 3), dtype=np.float32)
    actions[1] = 1.0
    a, b = ours.step(actions), theirs.step(actions)
    _assert_same(a, b)
    assert a[2].tolist() == [False, True] and a[1][1] == -FlexRobotEnv.TERMINAL_PENALTY
    assert a[4]["termination_reason"][1].startswith("diverged: t = 0.001 s")
    _assert_same(ours.step(np.zeros((2, 3))), theirs.step(np.zeros((2, 3))))  # env 1 reset, env 0 went on
    assert not ours.batch.failed.any()


def test_disabled_autoreset_resets_by_mask():
    ours = FlexRobotVectorEnv(2, autoreset_mode="Disabled", episode_s=0.001)
    ours.reset(seed=0)
    _, _, _, truncated, _ = ours.step(np.zeros((2, 3)))
    assert truncated.all()
    with pytest.raises(FlexrobotError, match=r"environments \[0, 1\] have ended"):
        ours.step(np.zeros((2, 3)))
    ours.reset(options={"reset_mask": np.array([True, True])})
    assert ours.step(np.zeros((2, 3)))[3].all()


def test_bad_input_is_one_clear_error():
    with pytest.raises(FlexrobotError, match="num_envs = 0"):
        FlexRobotVectorEnv(0)
    with pytest.raises(FlexrobotError, match="payload must be one number"):
        FlexRobotVectorEnv(2, payload=(0.0, 3.0))
    with pytest.raises(FlexrobotError, match="autoreset_mode 'often'"):
        FlexRobotVectorEnv(2, autoreset_mode="often")
    envs = FlexRobotVectorEnv(2, episode_s=0.01)
    with pytest.raises(FlexrobotError, match="call reset"):
        envs.step(np.zeros((2, 3)))
    envs.reset(seed=0)
    with pytest.raises(FlexrobotError, match=r"actions have shape \(3,\); expected \(2, 3\)"):
        envs.step(np.zeros(3))
    with pytest.raises(FlexrobotError, match=r"plant 1 differs from plant 0 in its robot \(payload\)"):
        envs.reset(options={"reset_mask": np.array([False, True]), "payload": 4.0})
