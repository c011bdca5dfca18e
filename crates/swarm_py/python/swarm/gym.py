"""Gymnasium adapters of ``swarm.VecEnv`` (``pip install 'swarm[gymnasium]'``).

``SwarmEnv`` is one world as a ``gymnasium.Env``; ``SwarmVectorEnv`` is many as a
``gymnasium.vector.VectorEnv`` stepped in one call. A world's observation is every vehicle's
readings, (n_agents, n_sensors); its action every vehicle's wheel drives in [-1, 1],
(n_agents, 2), scaled by ``drive_scale``; its reward the mean of its vehicles' rewards.
Only vehicles under ``controller: External`` take the actions.
"""

from __future__ import annotations

from typing import Any, Optional

import gymnasium as gym
import numpy as np
from gymnasium import spaces
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

import swarm


def _spaces(env: swarm.VecEnv):
    observation = spaces.Box(
        -np.inf, np.inf, shape=(env.n_agents, env.n_sensors), dtype=np.float32
    )
    action = spaces.Box(-1.0, 1.0, shape=(env.n_agents, 2), dtype=np.float32)
    return observation, action


class SwarmEnv(gym.Env):
    """One world of a scenario as a Gymnasium environment."""

    metadata = {"render_modes": []}

    def __init__(self, scenario, drive_scale: float = 10.0, **vec_env_args: Any):
        self._env = swarm.VecEnv(scenario, 1, threads=1, **vec_env_args)
        self.drive_scale = float(drive_scale)
        self.observation_space, self.action_space = _spaces(self._env)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        super().reset(seed=seed)
        return self._env.reset(seed)[0], {}

    def step(self, action):
        action = np.asarray(action, dtype=np.float64)[None] * self.drive_scale
        obs, reward, terminated, truncated = self._env.step(action)
        return obs[0], float(reward[0].mean()), bool(terminated[0]), bool(truncated[0]), {}


class SwarmVectorEnv(VectorEnv):
    """``num_envs`` worlds of a scenario as a Gymnasium vector environment, with the next-step
    autoreset of ``swarm.VecEnv``."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, scenario, num_envs: int, drive_scale: float = 10.0, **vec_env_args: Any):
        self._env = swarm.VecEnv(scenario, num_envs, **vec_env_args)
        self.num_envs = self._env.num_envs
        self.drive_scale = float(drive_scale)
        self.single_observation_space, self.single_action_space = _spaces(self._env)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    def reset(self, *, seed: Optional[int] = None, options: Optional[dict] = None):
        if isinstance(seed, (list, tuple)):
            raise swarm.SwarmError("SwarmVectorEnv.reset takes one seed for all worlds")
        super().reset(seed=seed)
        return self._env.reset(seed), {}

    def step(self, actions):
        actions = np.asarray(actions, dtype=np.float64) * self.drive_scale
        obs, reward, terminated, truncated = self._env.step(actions)
        return obs, reward.mean(axis=1), terminated, truncated, {}
