"""A PettingZoo adapter of one world of ``swarm.VecEnv`` (``pip install 'swarm[pettingzoo]'``).

Every vehicle is an agent, ``vehicle_<id>``: it observes its own readings, (n_sensors,), and
acts with its wheel drives in [-1, 1], (2,), scaled by ``drive_scale``. Only vehicles under
``controller: External`` take the actions.
"""

from __future__ import annotations

import functools
from typing import Any, Optional

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

import swarm


class SwarmParallelEnv(ParallelEnv):
    """One world of a scenario, every vehicle an agent."""

    metadata = {"name": "swarm_v0", "render_modes": []}

    def __init__(self, scenario, drive_scale: float = 10.0, **vec_env_args: Any):
        self._env = swarm.VecEnv(scenario, 1, threads=1, **vec_env_args)
        self.drive_scale = float(drive_scale)
        self.possible_agents = [f"vehicle_{i}" for i in range(self._env.n_agents)]
        self.agents = []
        self.render_mode = None

    @functools.lru_cache(maxsize=None)
    def observation_space(self, agent):
        return spaces.Box(-np.inf, np.inf, shape=(self._env.n_sensors,), dtype=np.float32)

    @functools.lru_cache(maxsize=None)
    def action_space(self, agent):
        return spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)

    def reset(self, seed: Optional[int] = None, options: Optional[dict] = None):
        obs = self._env.reset(seed)[0]
        self.agents = list(self.possible_agents)
        return {a: obs[i] for i, a in enumerate(self.possible_agents)}, {a: {} for a in self.agents}

    def step(self, actions):
        drive = np.zeros((1, len(self.possible_agents), 2))
        for i, a in enumerate(self.possible_agents):
            if a in actions:
                drive[0, i] = np.asarray(actions[a], dtype=np.float64) * self.drive_scale
        obs, reward, terminated, truncated = self._env.step(drive)
        live = list(self.agents)
        index = {a: i for i, a in enumerate(self.possible_agents)}
        observations = {a: obs[0, index[a]] for a in live}
        rewards = {a: float(reward[0, index[a]]) for a in live}
        terminations = {a: bool(terminated[0]) for a in live}
        truncations = {a: bool(truncated[0]) for a in live}
        infos = {a: {} for a in live}
        if terminated[0] or truncated[0]:
            self.agents = []
        return observations, rewards, terminations, truncations, infos
