#!/usr/bin/env python3
"""The baseline for `swarm bench`: the seed's vehicles 2a and 2b, vectorized with numpy.

Half the vehicles are 2a and half 2b, at random poses in the seed's 2 x 2 world with its
light exp(-0.1 |p - (1, 1)|^2), updated exactly as the seed updates one vehicle (sense at
the two sensors, wheel speeds through the wiring, heading first, then position along the
new heading, then the seed's edge rule), but for all vehicles at once, with preallocated
buffers and cos/sin of the heading kept from the previous step. This is what a user would
write instead of swarm.

Usage: numpy_vehicles.py [--agents 100000,1000000] [--steps 20] [--repeats 3] [--dtype float64,float32]
Prints CSV: dtype,agents,steps,seconds_per_step,agent_steps_per_s (one core).
"""

import argparse
import statistics
import time

import numpy as np


def run(n, steps, repeats, dtype):
    rng = np.random.default_rng(1)
    f = np.dtype(dtype).type
    x = (rng.random(n) * 2).astype(dtype)
    y = (rng.random(n) * 2).astype(dtype)
    th = (rng.random(n) * 2 * np.pi).astype(dtype)
    crossed = (np.arange(n) % 2 == 1)
    r, D, k, pstep, ostep, sigma = f(0.05), f(0.1), f(10.0), f(0.005), f(4.0), f(0.1)
    sx, sy = f(r * np.cos(np.pi / 4)), f(r * np.sin(np.pi / 4))
    c = np.cos(th)
    s = np.sin(th)
    buf = [np.empty(n, dtype) for _ in range(8)]
    lx, ly, rx, ry, sl, sr, pl, pr = buf

    def step():
        nonlocal c, s, lx, ly, rx, ry, sl, sr, pl, pr
        # Sensors in the world frame: left (sx, sy), right (sx, -sy).
        np.multiply(c, sx, out=lx); lx -= s * sy; lx += x
        np.multiply(s, sx, out=ly); ly += c * sy; ly += y
        np.multiply(c, sx, out=rx); rx += s * sy; rx += x
        np.multiply(s, sx, out=ry); ry -= c * sy; ry += y
        np.subtract(lx, 1, out=sl); sl *= sl; pl[:] = ly - 1; pl *= pl; sl += pl
        np.multiply(sl, -sigma, out=sl); np.exp(sl, out=sl); sl *= k
        np.subtract(rx, 1, out=sr); sr *= sr; pr[:] = ry - 1; pr *= pr; sr += pr
        np.multiply(sr, -sigma, out=sr); np.exp(sr, out=sr); sr *= k
        # 2a: phi_L = s_L, phi_R = s_R; 2b: crossed.
        np.copyto(pl, sl); np.copyto(pr, sr)
        np.copyto(pl, sr, where=crossed); np.copyto(pr, sl, where=crossed)
        ratio = r / D
        th[:] += ostep * ratio * (pr - pl)
        np.cos(th, out=c); np.sin(th, out=s)
        v = ratio * (pr + pl)
        x[:] += pstep * v * c
        y[:] += pstep * v * s
        # The seed's edge rule.
        x[x < 0] = 2.0; x[x > 2] = 0.0
        y[y < 0] = 2.0; y[y > 2] = 0.0

    step()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(steps):
            step()
        times.append((time.perf_counter() - t) / steps)
    return statistics.median(times)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agents", default="100000,1000000")
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--dtype", default="float64,float32")
    a = p.parse_args()
    print("dtype,agents,steps,seconds_per_step,agent_steps_per_s")
    for dtype in a.dtype.split(","):
        for n in [int(v) for v in a.agents.split(",")]:
            sps = run(n, a.steps, a.repeats, dtype)
            print(f"{dtype},{n},{a.steps},{sps:.6e},{n / sps:.4e}", flush=True)


if __name__ == "__main__":
    main()
