"""The Gymnasium and PettingZoo adapters pass those libraries' own API checkers."""

import numpy as np
import pytest

import swarm
from conftest import path

SEEKERS = path("examples", "python", "light_seekers.ron")




def test_gymnasium_env_passes_check_env():
    from gymnasium.utils.env_checker import check_env

    from swarm.gym import SwarmEnv

    env = SwarmEnv(SEEKERS, max_steps=20)
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert env.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
    assert isinstance(reward, float) and env.observation_space.contains(obs)


def test_gymnasium_vector_env_follows_the_vector_api():
    from gymnasium.vector import AutoresetMode, VectorEnv

    from swarm.gym import SwarmVectorEnv

    env = SwarmVectorEnv(SEEKERS, num_envs=4, max_steps=3)
    assert isinstance(env, VectorEnv)
    assert env.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    obs, info = env.reset(seed=1)
    assert env.observation_space.contains(obs) and obs.shape == (4, 16, 2)
    again, _ = env.reset(seed=1)
    assert np.array_equal(obs, again)
    for t in range(1, 5):
        obs, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        assert reward.shape == (4,) and terminated.shape == truncated.shape == (4,)
        assert list(truncated) == [t == 3] * 4
    assert (reward == 0).all()  # step 4 reset every world
    env.close()


def test_pettingzoo_parallel_env_passes_parallel_api_test():
    from pettingzoo.test import parallel_api_test

    from swarm.pettingzoo import SwarmParallelEnv

    env = SwarmParallelEnv(SEEKERS, max_steps=30)
    parallel_api_test(env, num_cycles=50)
    obs, infos = env.reset(seed=2)
    assert sorted(obs) == sorted(env.possible_agents) and len(obs) == 16
    actions = {a: env.action_space(a).sample() for a in env.agents}
    obs, rewards, terminations, truncations, infos = env.step(actions)
    assert set(rewards) == set(env.possible_agents)
