"""Times the Python package on this machine: many worlds per call, the cost of a step call,
and reading a million vehicles' state. Prints medians of repeated runs.

    python examples/python/bench.py [--quick]
"""

import argparse
import os
import statistics
import time

import numpy as np

import swarm

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))


def median_time(fn, repeats):
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def vec_env(worlds, vehicles, steps, repeats):
    """agent-steps/s of VecEnv with a numpy controller choosing every action from the last
    observations, as a policy would."""
    scenario = swarm.load(os.path.join(HERE, "light_seekers.ron"),
                          set={"vehicles[0].count": vehicles})
    env = swarm.VecEnv(scenario, num_envs=worlds, seed=0, max_steps=10**9,
                       reward={"approach": 1.0})
    state = {"obs": env.reset()}

    def run():
        obs = state["obs"]
        for _ in range(steps):
            # Crossed wires and a bias: vehicle 2b as a numpy policy.
            obs, reward, terminated, truncated = env.step(2.0 * obs[..., ::-1] + 1.0)
        state["obs"] = obs

    run()  # warm up
    seconds = median_time(run, repeats)
    return worlds * vehicles * steps / seconds, env.backend


def step_overhead(steps, repeats):
    """Seconds a `sim.step()` call costs beyond the update itself, at 1,000 vehicles: one
    call of step(K) against K calls of step(1)."""
    scenario = swarm.load(os.path.join(ROOT, "scenarios", "swarm_1k.ron"))
    sim = swarm.Simulation(scenario)
    sim.step(steps)
    batch = median_time(lambda: sim.step(steps), repeats)

    def calls():
        for _ in range(steps):
            sim.step()

    single = median_time(calls, repeats)
    return (single - batch) / steps, batch / steps


def state_time(repeats):
    """Seconds of `sim.state()` at 10^6 vehicles: into new arrays, and into the arrays of an
    earlier call (`out=`)."""
    scenario = swarm.load(os.path.join(ROOT, "scenarios", "swarm_1k.ron"),
                          set={"vehicles[0].count": 500_000, "vehicles[1].count": 500_000})
    sim = swarm.Simulation(scenario)
    sim.step()
    out = sim.state()
    fresh = median_time(sim.state, repeats)
    reused = median_time(lambda: sim.state(out=out), repeats)
    return fresh, reused, scenario.n_agents


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats, for CI")
    args = parser.parse_args()
    repeats = 3 if args.quick else 9
    print(f"swarm {swarm.__version__}, {os.cpu_count()} cores, medians of {repeats} runs")
    rate, backend = vec_env(1024, 16, 50 if args.quick else 200, repeats)
    print(f"VecEnv, 1,024 worlds of 16 vehicles ({backend}): {rate:.3g} agent-steps/s, "
          "numpy actions and observations every step")
    overhead, update = step_overhead(200 if args.quick else 2000, repeats)
    print(f"sim.step() on 1,000 vehicles: {overhead * 1e6:.2f} us a call beyond the "
          f"update itself ({update * 1e6:.1f} us)")
    fresh, reused, n = state_time(repeats)
    print(f"sim.state() at {n:,} vehicles: {fresh * 1e3:.2f} ms into new arrays, "
          f"{reused * 1e3:.2f} ms with out=")


if __name__ == "__main__":
    main()
