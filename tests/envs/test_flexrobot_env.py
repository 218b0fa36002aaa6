"""The Gymnasium environment: API conformance (gymnasium's checker), reproducibility, vector env,
termination, residual control on a registry controller."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import flexrobot.envs  # noqa: F401  (registers the environment)
from flexrobot.envs import ENV_ID, FlexRobotEnv
from flexrobot.errors import FlexrobotError
from flexrobot.trajectories import CircleTrajectory


@pytest.mark.slow
def test_gymnasium_env_checker_passes():
    env = gym.make(ENV_ID, trajectory="random-circle", payload=(0.0, 3.0), episode_s=0.05)
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_seeded_episode_is_reproducible_and_seed_changes_the_noise():
    def episode(seed):
        env = FlexRobotEnv(trajectory="random-circle", payload=(0.0, 3.0), episode_s=0.03)
        obs, info = env.reset(seed=seed)
        hold = info["privileged"]["holding_torque_Nm"] / env.torque_scale_Nm
        out, rewards = [obs], []
        truncated = False
        while not truncated:
            obs, r, terminated, truncated, _ = env.step(hold)
            assert not terminated
            out.append(obs)
            rewards.append(r)
        return np.array(out), np.array(rewards), info

    a, ra, ia = episode(7)
    b, rb, ib = episode(7)
    c, _, _ = episode(8)
    assert len(a) == 31  # 30 steps of 1 ms, truncated at the end of the episode
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(ra, rb)
    assert ia["payload"] == ib["payload"]
    assert not np.array_equal(a, c)


def test_observation_is_in_its_space_and_names_say_what_it_is():
    env = FlexRobotEnv(platform_measurement=False)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)
    assert len(env.observation_names) == obs.shape[0] == 18
    assert not any(n.startswith("p") and not n.startswith("pd") for n in env.observation_names)
    # the encoders read the plant's drive angles (plus noise of a few micro-radians)
    theta = env._loop.q[env._loop.model.drive_indices]
    np.testing.assert_allclose(obs[:3], theta, atol=1e-4)


def test_holding_torque_holds_the_robot_and_the_reward_is_its_documented_sum():
    env = FlexRobotEnv(trajectory="hold", episode_s=0.1, scenario={"drive_coulomb_Nm": 0.0})
    _, info = env.reset(seed=0)
    hold = info["privileged"]["holding_torque_Nm"] / env.torque_scale_Nm
    for _ in range(50):
        _, r, terminated, truncated, step_info = env.step(hold)
    terms = step_info["reward_terms"]
    assert not terminated and not truncated
    # at rest in the equilibrium: the error is the static sag (observed 0.023 mm unloaded; it scales as 1/E,
    # the window 0.7-1.4 x refuses a doubled stiffness), no vibration (observed 1.8e-9: round-off)
    assert 0.0163 < terms["tracking"] < 0.0325
    assert terms["vibration"] < 4e-9
    assert r == pytest.approx(-(terms["tracking"] + 0.01 * terms["vibration"] + 0.01 * terms["torque"]))


def test_absurd_torque_terminates_with_the_reason():
    env = FlexRobotEnv(episode_s=1.0)
    env.reset(seed=0)
    for _ in range(400):
        _, r, terminated, truncated, info = env.step(np.ones(3))
        if terminated:
            break
    assert terminated and not truncated
    assert info["termination_reason"].startswith(("workspace exit", "diverged"))
    assert r == -FlexRobotEnv.TERMINAL_PENALTY


def test_residual_on_a_registry_controller_tracks_and_frame_skip_holds_the_action():
    env = FlexRobotEnv(base_controller="ctc", episode_s=0.1, frame_skip=5)
    obs, _ = env.reset(seed=0)
    assert "tau_base1_Nm" in env.observation_names
    steps, done = 0, False
    while not done:
        obs, _, terminated, truncated, info = env.step(np.zeros(3))
        done = terminated or truncated
        steps += 1
    assert steps == 20 and truncated and not terminated  # 100 control periods / 5
    assert info["reward_terms"]["tracking"] < 0.12  # mm: CTC tracks the smooth circle's start (observed 0.059)


def test_vector_env_runs():
    envs = gym.vector.SyncVectorEnv([lambda: gym.make(ENV_ID, episode_s=0.02, trajectory="random-circle")] * 2)
    obs, _ = envs.reset(seed=[1, 2])
    assert obs.shape == (2, envs.single_observation_space.shape[0])
    for _ in range(5):
        obs, rewards, terminated, truncated, _ = envs.step(np.zeros((2, 3), dtype=np.float32))
    assert rewards.shape == (2,) and np.all(np.isfinite(rewards))
    envs.close()


def test_render_gives_an_image():
    env = FlexRobotEnv(render_mode="rgb_array")
    env.reset(seed=0)
    img = env.render()
    assert img.ndim == 3 and img.shape[2] == 3 and img.dtype == np.uint8 and img.std() > 0


def test_bad_options_are_one_clear_error():
    with pytest.raises(FlexrobotError, match="scenario"):
        FlexRobotEnv(scenario={"load_factor": 3})
    with pytest.raises(FlexrobotError, match="unknown trajectory"):
        FlexRobotEnv(trajectory="square").reset(seed=0)
    with pytest.raises(FlexrobotError, match="reset options"):
        FlexRobotEnv().reset(options={"payloads": 1})
    with pytest.raises(FlexrobotError, match=r"trajectory at t = .* s: chain"):
        FlexRobotEnv().reset(seed=0, options={"trajectory": CircleTrajectory(radius_m=0.6)})
