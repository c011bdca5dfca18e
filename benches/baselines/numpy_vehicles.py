#!/usr/bin/env python3
"""The baseline for `swarm bench`: the seed's vehicles 2a and 2b, vectorized with numpy.

Half the vehicles are 2a and half 2b, at random poses in the seed's 2 x 2 world with its
light exp(-0.1 |p - (1, 1)|^2), updated exactly as the seed updates one vehicle (sense at
the two sensors, wheel speeds through the wiring, heading first, then position along the
new heading, then the seed's edge rule), but for all vehicles at once. It is written as a
skilled numpy user would write it: one dtype throughout (the constants too), every
operation a ufunc writing into a preallocated buffer (`out=`), no temporary array inside the
step, cos and sin of the heading kept from the previous step, and the vehicles sorted by
kind so that the wiring is a sign on a slice instead of a masked copy.

Usage: numpy_vehicles.py [--agents 100000,1000000] [--steps 20] [--repeats 3] [--dtype float64,float32] [--check]
Prints CSV: dtype,agents,steps,seconds_per_step,agent_steps_per_s (one core).
--check compares 50 steps of 1,000 vehicles with a plain, allocating version of the model
and exits non-zero if they differ by more than rounding.
"""

import argparse
import statistics
import time

import numpy as np


class Swarm:
    """n vehicles in the given dtype: the first half 2a (fear), the second 2b (aggression)."""

    def __init__(self, n, dtype, seed=1):
        rng = np.random.default_rng(seed)
        f = np.dtype(dtype).type
        self.dtype = dtype
        self.x = (rng.random(n) * 2).astype(dtype)
        self.y = (rng.random(n) * 2).astype(dtype)
        self.th = (rng.random(n) * 2 * np.pi).astype(dtype)
        self.c = np.cos(self.th)
        self.s = np.sin(self.th)
        self.half = n // 2
        r, D = 0.05, 0.1
        self.sx, self.sy = f(r * np.cos(np.pi / 4)), f(r * np.sin(np.pi / 4))
        self.neg_sigma, self.k = f(-0.1), f(10.0)
        # (r / D) times the seed's ostep and pstep.
        self.turn, self.speed = f(4.0 * r / D), f(0.005 * r / D)
        self.zero, self.one, self.two = f(0.0), f(1.0), f(2.0)
        (self.a, self.b, self.p, self.q, self.t, self.u, self.sl, self.sr) = (
            np.empty(n, dtype) for _ in range(8)
        )
        self.mask = np.empty(n, bool)

    def reading(self, sign, out):
        """k exp(-sigma |sensor - (1, 1)|^2) for the sensor at (sx, sign sy) in the body frame,
        from the terms both sensors share (`p`, `q`, `t`, `u`, made by `step`)."""
        a, b = self.a, self.b
        # World x less the light's 1 is p - sign t, world y less 1 is q + sign u.
        if sign > 0:
            np.subtract(self.p, self.t, out=a)
            np.add(self.q, self.u, out=b)
        else:
            np.add(self.p, self.t, out=a)
            np.subtract(self.q, self.u, out=b)
        np.multiply(a, a, out=a)
        np.multiply(b, b, out=b)
        np.add(a, b, out=out)
        np.multiply(out, self.neg_sigma, out=out)
        np.exp(out, out=out)
        np.multiply(out, self.k, out=out)

    def step(self):
        sl, sr, a, b, x, y, th, c, s, mask = (
            self.sl, self.sr, self.a, self.b, self.x, self.y, self.th, self.c, self.s, self.mask
        )
        # The body transform's terms both sensors share: p = c sx + x - 1, q = s sx + y - 1,
        # t = s sy, u = c sy.
        np.multiply(c, self.sx, out=self.p)
        np.add(self.p, x, out=self.p)
        np.subtract(self.p, self.one, out=self.p)
        np.multiply(s, self.sx, out=self.q)
        np.add(self.q, y, out=self.q)
        np.subtract(self.q, self.one, out=self.q)
        np.multiply(s, self.sy, out=self.t)
        np.multiply(c, self.sy, out=self.u)
        self.reading(1, sl)
        self.reading(-1, sr)
        # phi_L + phi_R is sl + sr for both kinds; phi_R - phi_L is sr - sl for 2a
        # (uncrossed) and sl - sr for 2b (crossed).
        np.add(sl, sr, out=a)
        np.subtract(sr, sl, out=b)
        np.negative(b[self.half:], out=b[self.half:])
        # Heading first, then the position along the new heading.
        np.multiply(b, self.turn, out=b)
        np.add(th, b, out=th)
        np.cos(th, out=c)
        np.sin(th, out=s)
        np.multiply(a, self.speed, out=a)
        np.multiply(a, c, out=b)
        np.add(x, b, out=x)
        np.multiply(a, s, out=b)
        np.add(y, b, out=y)
        # The seed's edge rule: below 0 jumps to 2, above 2 jumps to 0.
        for v in (x, y):
            np.less(v, self.zero, out=mask)
            np.copyto(v, self.two, where=mask)
            np.greater(v, self.two, out=mask)
            np.copyto(v, self.zero, where=mask)


def plain_step(x, y, th, half):
    """The same model written plainly, with temporaries, in float64: the check's reference."""
    r, D = 0.05, 0.1
    sx, sy = r * np.cos(np.pi / 4), r * np.sin(np.pi / 4)
    c, s = np.cos(th), np.sin(th)

    def reading(py):
        wx = c * sx - s * py + x
        wy = s * sx + c * py + y
        return 10.0 * np.exp(-0.1 * ((wx - 1) ** 2 + (wy - 1) ** 2))

    sl, sr = reading(sy), reading(-sy)
    left = np.concatenate([sl[:half], sr[half:]])
    right = np.concatenate([sr[:half], sl[half:]])
    th = th + 4.0 * (r / D) * (right - left)
    x = x + 0.005 * (r / D) * (right + left) * np.cos(th)
    y = y + 0.005 * (r / D) * (right + left) * np.sin(th)
    x = np.where(x < 0, 2.0, np.where(x > 2, 0.0, x))
    y = np.where(y < 0, 2.0, np.where(y > 2, 0.0, y))
    return x, y, th


def check():
    """The in-place version agrees with the plain one over 50 steps of 1,000 vehicles."""
    swarm = Swarm(1000, "float64")
    x, y, th = swarm.x.copy(), swarm.y.copy(), swarm.th.copy()
    worst = 0.0
    for _ in range(50):
        swarm.step()
        x, y, th = plain_step(x, y, th, swarm.half)
        worst = max(worst, np.abs(swarm.x - x).max(), np.abs(swarm.y - y).max(), np.abs(swarm.th - th).max())
    print(f"in-place against plain numpy over 50 steps: {worst:.3e}")
    if worst > 1e-9:
        raise SystemExit(f"the in-place step differs from the model by {worst:e}")


def run(n, steps, repeats, dtype):
    swarm = Swarm(n, dtype)
    swarm.step()
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        for _ in range(steps):
            swarm.step()
        times.append((time.perf_counter() - t) / steps)
    return statistics.median(times)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--agents", default="100000,1000000")
    p.add_argument("--steps", type=int, default=20)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--dtype", default="float64,float32")
    p.add_argument("--check", action="store_true")
    a = p.parse_args()
    if a.check:
        check()
        return
    print("dtype,agents,steps,seconds_per_step,agent_steps_per_s")
    for dtype in a.dtype.split(","):
        for n in [int(v) for v in a.agents.split(",")]:
            sps = run(n, a.steps, a.repeats, dtype)
            print(f"{dtype},{n},{a.steps},{sps:.6e},{n / sps:.4e}", flush=True)


if __name__ == "__main__":
    main()
