"""Gymnasium environments of the flexible parallel robot (docs/gym.md).

Importing this package registers ``flexrobot/FlexRobot-v0``, with :class:`FlexRobotVectorEnv` (the plants of
N environments stepped in one batch call) as its vector entry point::

    import gymnasium as gym
    import flexrobot.envs  # noqa: F401  (registers the environment)
    env = gym.make("flexrobot/FlexRobot-v0", trajectory="random-circle", payload=(0.0, 3.0))
    envs = gym.make_vec("flexrobot/FlexRobot-v0", num_envs=8, trajectory="random-circle", payload=3.0)
"""

import gymnasium

from .flexrobot_env import FlexRobotEnv
from .flexrobot_vector_env import FlexRobotVectorEnv

ENV_ID = "flexrobot/FlexRobot-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(id=ENV_ID, entry_point="flexrobot.envs.flexrobot_env:FlexRobotEnv",
                       vector_entry_point="flexrobot.envs.flexrobot_vector_env:FlexRobotVectorEnv")

__all__ = ["ENV_ID", "FlexRobotEnv", "FlexRobotVectorEnv"]
