"""VecEnv: shapes, seeding, determinism, autoreset, and the two backends agreeing."""

import numpy as np
import pytest

import swarm
from conftest import path

SEEKERS = path("examples", "python", "light_seekers.ron")


def rollout(env, steps, seed=0):
    rng = np.random.default_rng(seed)
    out = [env.reset(seed=5)]
    for _ in range(steps):
        actions = rng.uniform(0, 3, size=(env.num_envs, env.n_agents, 2))
        obs, reward, terminated, truncated = env.step(actions)
        out += [obs, reward, terminated, truncated]
    return out


def same(a, b):
    return len(a) == len(b) and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_shapes_and_types():
    env = swarm.VecEnv(SEEKERS, num_envs=8)
    assert env.backend == "batched"
    obs = env.reset()
    assert obs.shape == (8, 16, 2) and obs.dtype == np.float32
    obs, reward, terminated, truncated = env.step(np.ones((8, 16, 2)))
    assert obs.shape == (8, 16, 2) and obs.dtype == np.float32
    assert reward.shape == (8, 16) and reward.dtype == np.float32
    assert terminated.shape == truncated.shape == (8,) and terminated.dtype == bool
    state = env.state()
    assert state["x"].shape == (8, 16) and list(state["step"]) == [1] * 8
    # The default reward is minus the distance to the light.
    d = np.stack([state["x"], state["y"]], axis=2) - 1.0
    d -= 2.0 * np.round(d / 2.0)
    assert np.allclose(reward, -np.hypot(d[..., 0], d[..., 1]), atol=1e-6)


def test_same_seed_same_run_other_seed_other_run():
    a = rollout(swarm.VecEnv(SEEKERS, num_envs=6, seed=1), 20)
    b = rollout(swarm.VecEnv(SEEKERS, num_envs=6, seed=1, threads=1), 20)
    assert same(a, b)
    c = swarm.VecEnv(SEEKERS, num_envs=6, seed=1)
    first = c.reset(seed=6)
    assert not np.array_equal(first, a[0])
    # Copies differ from one another.
    assert not np.array_equal(a[0][0], a[0][1])


def test_each_copy_is_the_scenario_under_its_episode_seed():
    scenario = swarm.load(SEEKERS)
    env = swarm.VecEnv(scenario, num_envs=4, seed=11)
    obs = env.reset(seed=11)
    for e in range(4):
        alone = swarm.Simulation(scenario.with_seed(swarm.VecEnv.episode_seed(11, e, 0)))
        assert np.array_equal(obs[e], alone.readings().astype(np.float32))
        drive = np.full((16, 2), 2.0)
        alone.set_drive(drive)
        alone.step()
        if e == 0:
            stepped = env.step(np.full((4, 16, 2), 2.0))[0]
        assert np.array_equal(stepped[e], alone.readings().astype(np.float32))


@pytest.mark.parametrize("max_steps", [1, 3])
def test_next_step_autoreset(max_steps):
    env = swarm.VecEnv(SEEKERS, num_envs=3, seed=2, max_steps=max_steps)
    env.reset(seed=2)
    act = np.ones((3, 16, 2))
    for t in range(1, max_steps + 1):
        obs, reward, terminated, truncated = env.step(act)
        assert list(truncated) == [t == max_steps] * 3 and not terminated.any()
    # The next step resets every copy to its episode 1, ignoring the actions.
    obs, reward, terminated, truncated = env.step(act * 100)
    assert not truncated.any() and not terminated.any()
    assert (reward == 0).all() and list(env.state()["step"]) == [0] * 3
    scenario = swarm.load(SEEKERS)
    for e in range(3):
        alone = swarm.Simulation(scenario.with_seed(swarm.VecEnv.episode_seed(2, e, 1)))
        assert np.array_equal(obs[e], alone.readings().astype(np.float32))
    # reset() without a seed goes on to each copy's next episode; with one, starts again.
    nxt = env.reset()
    alone = swarm.Simulation(scenario.with_seed(swarm.VecEnv.episode_seed(2, 0, 2)))
    assert np.array_equal(nxt[0], alone.readings().astype(np.float32))
    again = env.reset(seed=2)
    alone = swarm.Simulation(scenario.with_seed(swarm.VecEnv.episode_seed(2, 0, 0)))
    assert np.array_equal(again[0], alone.readings().astype(np.float32))


def test_goal_terminates():
    env = swarm.VecEnv(SEEKERS, num_envs=2, goal_radius=10.0)
    env.reset()
    _, _, terminated, truncated = env.step(np.zeros((2, 16, 2)))
    assert terminated.all() and not truncated.any()


def test_batched_and_per_copy_agree_without_noise():
    a = rollout(swarm.VecEnv(SEEKERS, num_envs=5, seed=3, max_steps=7, batched=True,
                             reward={"approach": 1.0, "speed": 0.5}), 16)
    b = rollout(swarm.VecEnv(SEEKERS, num_envs=5, seed=3, max_steps=7, batched=False,
                             reward={"approach": 1.0, "speed": 0.5}), 16)
    assert same(a, b)


def test_scenarios_that_change_with_time_get_one_simulation_per_copy():
    env = swarm.VecEnv(path("scenarios", "moving_light.ron"), num_envs=3)
    assert env.backend == "per_copy"
    obs = env.reset(seed=0)
    obs2, *_ = env.step(np.zeros((3, env.n_agents, 2)))
    assert obs.shape == obs2.shape == (3, env.n_agents, env.n_sensors)


@pytest.mark.parametrize("contacts, proximity", [(True, True), (True, False), (False, True)])
def test_copies_that_could_meet_get_one_simulation_per_copy(tmp_path, contacts, proximity):
    # arena.ron has contacts and avoiders whose proximity sensors read other bodies: in one
    # shared world the copies would bump into and see each other. Either alone rules it out.
    text = open(path("scenarios", "arena.ron")).read()
    if not contacts:
        assert "    contacts: (iterations: 4),\n" in text
        text = text.replace("    contacts: (iterations: 4),\n", "")
    file = tmp_path / "arena.ron"
    file.write_text(text)
    scenario = swarm.load(file, set={} if proximity else {"vehicles[0].kind": '"2b"'})
    with pytest.raises(swarm.SwarmError, match="no proximity sensors, no contacts"):
        swarm.VecEnv(scenario, num_envs=2, batched=True)
    env = swarm.VecEnv(scenario, num_envs=3, seed=4)
    assert env.backend == "per_copy"
    env.reset(seed=4)
    for _ in range(20):
        obs, *_ = env.step(np.zeros((3, env.n_agents, 2)))
    for e in range(3):
        alone = swarm.Simulation(scenario.with_seed(swarm.VecEnv.episode_seed(4, e, 0)))
        alone.step(20)
        assert np.array_equal(obs[e], alone.readings().astype(np.float32))
    # Copies start in different places, so they read differently.
    assert not np.array_equal(obs[0], obs[1])


def test_reward_terms_and_callable():
    names = [name for name, _ in swarm.VecEnv.reward_terms()]
    assert names == ["source_distance", "approach", "speed"]
    env = swarm.VecEnv(SEEKERS, num_envs=2, reward={"speed": 1.0})
    env.reset()
    _, reward, *_ = env.step(np.full((2, 16, 2), 2.0))
    # Equal drives of 2: every vehicle moves 0.5 * 4 * 0.005 = 0.01.
    assert np.allclose(reward, 0.01, rtol=1e-6)
    seen = []

    def custom(state):
        seen.append(state["step"].copy())
        return state["x"] * 2

    env = swarm.VecEnv(SEEKERS, num_envs=2, reward=custom, max_steps=1)
    env.reset()
    _, reward, _, truncated = env.step(np.ones((2, 16, 2)))
    assert np.allclose(reward, env.state()["x"] * 2) and truncated.all()
    _, reward, _, _ = env.step(np.ones((2, 16, 2)))
    assert (reward == 0).all()  # the reset step rewards nothing
    assert len(seen) == 2
