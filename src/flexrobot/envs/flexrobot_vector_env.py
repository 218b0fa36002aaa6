"""``flexrobot/FlexRobot-v0`` as a Gymnasium vector environment whose plants are stepped in one batch call.

:class:`FlexRobotVectorEnv` runs N copies of :class:`~flexrobot.envs.flexrobot_env.FlexRobotEnv`: each keeps its
own episode (trajectory, sensors and their noise, base controller, reward, termination), exactly the single
environment's code, and their N plants are one :class:`~flexrobot.batch.PlantBatch`, advanced over each control
period in one compiled call. Observations, rewards, terminations, truncations and infos are those of
``gymnasium.vector.SyncVectorEnv`` of the same environments with the same seeds and actions (the plants' states
bit for bit). Autoreset follows Gymnasium's :class:`~gymnasium.vector.AutoresetMode` (next step by default).

The plants of a batch share one robot model, so the payload must be one number (not a range drawn per reset);
for payload randomisation use ``SyncVectorEnv`` / ``AsyncVectorEnv`` of the single environment.
"""

from __future__ import annotations

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..batch import PlantBatch
from ..errors import FlexrobotError
from .flexrobot_env import FlexRobotEnv


class FlexRobotVectorEnv(VectorEnv):
    """N environments ``flexrobot/FlexRobot-v0`` with their plants stepped together (see the module).

    Parameters
    ----------
    num_envs : int
        N >= 1.
    autoreset_mode : AutoresetMode or str
        Gymnasium's autoreset mode: ``"NextStep"`` (default: the step after an episode's end resets that
        environment, with reward 0), ``"SameStep"`` (reset at once; the last observation and info in
        ``info["final_obs"]``, ``info["final_info"]``) or ``"Disabled"`` (``reset(options={"reset_mask": ...})``).
    **kwargs
        :class:`~flexrobot.envs.flexrobot_env.FlexRobotEnv`'s options, the same for all N; ``payload`` one number.

    Examples
    --------
    >>> envs = FlexRobotVectorEnv(2, episode_s=0.01)
    >>> obs, info = envs.reset(seed=0)
    >>> obs.shape, envs.action_space.shape
    ((2, 24), (2, 3))
    >>> obs, reward, terminated, truncated, info = envs.step(np.zeros((2, 3)))
    >>> reward.shape, terminated, info["t_s"]
    ((2,), array([False, False]), array([0.001, 0.001]))
    """

    def __init__(self, num_envs: int, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP, **kwargs):
        if isinstance(num_envs, bool) or not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise FlexrobotError(f"FlexRobotVectorEnv: num_envs = {num_envs!r}: expected a whole number >= 1")
        if np.ndim(kwargs.get("payload", 0.0)) != 0:
            raise FlexrobotError(f"FlexRobotVectorEnv: payload = {kwargs['payload']!r}: the plants of the batch share "
                                 f"one robot model, so the payload must be one number; for a payload drawn per "
                                 f"reset use gymnasium.vector.SyncVectorEnv or AsyncVectorEnv of FlexRobot-v0")
        try:
            self.autoreset_mode = AutoresetMode(autoreset_mode)
        except ValueError:
            raise FlexrobotError(f"FlexRobotVectorEnv: autoreset_mode {autoreset_mode!r}: expected one of "
                                 f"{', '.join(m.value for m in AutoresetMode)}") from None
        self.envs = [FlexRobotEnv(**kwargs) for _ in range(int(num_envs))]
        first = self.envs[0]
        self.num_envs = len(self.envs)
        self.metadata = {**first.metadata, "autoreset_mode": self.autoreset_mode}
        self.render_mode = first.render_mode
        self.single_observation_space = first.observation_space
        self.single_action_space = first.action_space
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self.period_s = first.period_s
        self.frame_skip = first.frame_skip
        self.batch = None
        self._observations = np.zeros(self.observation_space.shape, dtype=self.observation_space.dtype)
        self._torques = np.zeros((self.num_envs, 3))
        self._autoreset = np.zeros(self.num_envs, dtype=np.bool_)

    def _reset_one(self, i, seed=None, options=None):
        """Reset environment ``i`` and hand its new plant to the batch."""
        obs, info = self.envs[i].reset(seed=seed, options=options)
        self.envs[i]._loop.attach(self.batch, i)
        self._observations[i] = obs
        return info

    def reset(self, *, seed=None, options=None):
        """Reset the environments (all, or those of ``options["reset_mask"]``), as ``SyncVectorEnv.reset``.

        Parameters
        ----------
        seed : int, list of int or None, optional
            An int s seeds environment i with s + i; a list, one seed per environment.
        options : dict, optional
            The single environment's reset options (``trajectory``, ``payload``: the batch's), and ``reset_mask``
            (N booleans): reset only those.

        Examples
        --------
        >>> envs = FlexRobotVectorEnv(2, episode_s=0.01)
        >>> obs, info = envs.reset(seed=[3, 4])
        >>> info["payload"], info["trajectory"]
        (array([0., 0.]), array(['smooth-circle', 'smooth-circle'], dtype=object))
        """
        n = self.num_envs
        seeds = [None] * n if seed is None else [seed + i for i in range(n)] if isinstance(seed, int) else list(seed)
        if len(seeds) != n:
            raise FlexrobotError(f"FlexRobotVectorEnv.reset: {len(seeds)} seeds for {n} environments")
        options = dict(options or {})
        mask = options.pop("reset_mask", None)
        if mask is None:
            mask = np.ones(n, dtype=np.bool_)
        mask = np.asarray(mask)
        if mask.shape != (n,) or mask.dtype != np.bool_ or not mask.any():
            raise FlexrobotError(f"FlexRobotVectorEnv.reset: reset_mask must be {n} booleans, at least one True")
        if self.batch is None:
            if not mask.all():
                raise FlexrobotError("FlexRobotVectorEnv.reset: the first reset must reset all environments")
            infos = {}
            for i, env in enumerate(self.envs):
                self._observations[i], info = env.reset(seed=seeds[i], options=options)
                infos = self._add_info(infos, info, i)
            self.batch = PlantBatch([env._loop.plant for env in self.envs])
            for i, env in enumerate(self.envs):
                env._loop.attach(self.batch, i)
        else:
            infos = {}
            for i in np.flatnonzero(mask):
                infos = self._add_info(infos, self._reset_one(i, seeds[i], options), i)
        self._autoreset[mask] = False
        return self._observations.copy(), infos

    def step(self, actions):
        """One step of every environment: the batch advances all their plants over each control period at once.

        Parameters
        ----------
        actions : array_like (N, 3)
            Each environment's normalised action (see ``FlexRobotEnv.step``).

        Examples
        --------
        >>> envs = FlexRobotVectorEnv(2, episode_s=0.002)
        >>> _ = envs.reset(seed=0)
        >>> _ = envs.step(np.zeros((2, 3)))
        >>> _, _, _, truncated, _ = envs.step(np.zeros((2, 3)))
        >>> truncated   # the episodes' end; the next step resets them (reward 0)
        array([ True,  True])
        >>> envs.step(np.zeros((2, 3)))[1]
        array([0., 0.])
        """
        if self.batch is None:
            raise FlexrobotError("call reset() before step()")
        n = self.num_envs
        acts = np.asarray(actions, dtype=float)
        if acts.shape != (n, 3):
            raise FlexrobotError(f"FlexRobotVectorEnv.step: actions have shape {acts.shape}; expected ({n}, 3)")
        rewards = np.zeros(n)
        terminated, truncated = np.zeros(n, dtype=np.bool_), np.zeros(n, dtype=np.bool_)
        infos = {}
        stepping = np.ones(n, dtype=np.bool_)
        if self.autoreset_mode == AutoresetMode.NEXT_STEP:
            for i in np.flatnonzero(self._autoreset):
                infos = self._add_info(infos, self._reset_one(i), i)
            stepping &= ~self._autoreset
        elif self.autoreset_mode == AutoresetMode.DISABLED and self._autoreset.any():
            raise FlexrobotError(f"FlexRobotVectorEnv.step: environments {np.flatnonzero(self._autoreset).tolist()} "
                                 f"have ended; reset them first (autoreset disabled)")
        a = {i: self.envs[i]._begin_step(acts[i]) for i in np.flatnonzero(stepping)}
        going = stepping.copy()
        for _ in range(self.frame_skip):
            if not going.any():
                break
            live = np.flatnonzero(going)
            for i in live:
                loop = self.envs[i]._loop
                self._torques[i] = loop.held_torque(self.envs[i]._period_torque(a[i]))
            self.batch.advance(self.period_s, self._torques, going)
            errors = self.batch.errors
            for i in live:
                env = self.envs[i]
                if i in errors:
                    env._reason = f"diverged: {errors[i]}"
                    going[i] = False
                elif env._end_period():
                    going[i] = False
        for i in a:
            obs, rewards[i], terminated[i], truncated[i], info = self.envs[i]._step_result(a[i])
            self._observations[i] = obs
            if self.autoreset_mode == AutoresetMode.SAME_STEP and (terminated[i] or truncated[i]):
                infos = self._add_info(infos, {"final_obs": obs, "final_info": info}, i)
                info = self._reset_one(i)
            infos = self._add_info(infos, info, i)
        self._autoreset = terminated | truncated
        return self._observations.copy(), rewards, terminated, truncated, infos

    def render(self):
        """Each environment's image (``render_mode="rgb_array"``), a tuple.

        Examples
        --------
        >>> FlexRobotVectorEnv(1, episode_s=0.01).render()
        (None,)
        """
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs):
        """Close the environments and drop the batch (``VectorEnv.close`` calls it).

        Parameters
        ----------
        **kwargs
            ``VectorEnv.close``'s keyword arguments (none used).

        Examples
        --------
        >>> envs = FlexRobotVectorEnv(1, episode_s=0.01)
        >>> _ = envs.reset(seed=0)
        >>> envs.close()
        >>> envs.batch is None
        True
        """
        for env in self.envs:
            env.close()
        self.batch = None


__all__ = ["FlexRobotVectorEnv"]
