"""Evolution strategies evolve a light-seeker's wiring, in numpy, on 256 worlds at once.

Each candidate is a 2 x 2 wiring matrix from the sensors to the wheels and a bias per wheel.
All 256 candidates of a generation are scored in one `VecEnv` of 256 worlds, one candidate a
world: every step the script turns each world's readings into drives with its candidate's
weights. The fitness is the summed `approach` reward: how much nearer the light a candidate's
vehicles end than they started, on average. The search starts from random weights, moves
its mean towards the best quarter (weighted by rank), and prints the best fitness of every
generation. It fails unless the evolved wiring seeks the light.

    python examples/python/evolve_wiring.py
"""

import os
import time

import numpy as np

import swarm

HERE = os.path.dirname(os.path.abspath(__file__))
WORLDS = 256
GENERATIONS = 40
STEPS = 200


def drives(params, obs):
    """Per world: drive[v] = W @ readings[v] + bias, for params (worlds, 6)."""
    w = params[:, :4].reshape(-1, 2, 2)  # (worlds, motor, sensor)
    b = params[:, 4:]
    return np.einsum("wms,wvs->wvm", w, obs) + b[:, None, :]


def evaluate(env, params, seed):
    """Each world's mean approach to the light over one episode, and its final distance."""
    obs = env.reset(seed=seed)
    total = np.zeros(env.num_envs)
    for _ in range(STEPS):
        obs, reward, terminated, truncated = env.step(drives(params, obs))
        total += reward.mean(axis=1)
    return total


def final_distance(env):
    state = env.state()
    d = np.stack([state["x"], state["y"]], axis=2) - 1.0
    d -= 2.0 * np.round(d / 2.0)  # the nearest image on the torus
    return np.hypot(d[..., 0], d[..., 1]).mean(axis=1)


def main():
    started = time.perf_counter()
    scenario = swarm.load(os.path.join(HERE, "light_seekers.ron"))
    env = swarm.VecEnv(scenario, num_envs=WORLDS, seed=1, max_steps=STEPS,
                       reward={"approach": 1.0})
    rng = np.random.default_rng(0)
    mean, sigma = rng.normal(0.0, 1.0, size=6), 1.0
    elites = WORLDS // 4
    rank_weights = np.log(elites + 0.5) - np.log(np.arange(1, elites + 1))
    rank_weights /= rank_weights.sum()
    for generation in range(GENERATIONS):
        population = mean + sigma * rng.normal(size=(WORLDS, 6))
        fitness = evaluate(env, population, seed=generation)
        order = np.argsort(fitness)[::-1]
        print(f"generation {generation:2d}: best fitness {fitness[order[0]]:+.4f}, "
              f"mean {fitness.mean():+.4f}")
        mean = rank_weights @ population[order[:elites]]
        sigma = max(0.1, 0.95 * sigma)
    w, b = mean[:4].reshape(2, 2), mean[4:]
    print(f"evolved wiring (rows: left, right wheel; columns: left, right sensor):\n{w}\nbias {b}")
    # Score the evolved mean against fresh random weights on episodes neither has seen.
    test = np.vstack([np.tile(mean, (WORLDS // 2, 1)), rng.normal(0.0, 1.0, size=(WORLDS // 2, 6))])
    evaluate(env, test, seed=10_000)
    end = final_distance(env)
    evolved, random = end[: WORLDS // 2].mean(), end[WORLDS // 2 :].mean()
    print(f"mean distance to the light: evolved {evolved:.3f}, random weights {random:.3f}")
    print(f"{time.perf_counter() - started:.1f} s")
    if not (evolved < 0.5 * random and evolved < 0.3):
        raise SystemExit("the evolved wiring does not seek the light")


if __name__ == "__main__":
    main()
