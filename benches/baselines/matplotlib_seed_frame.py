#!/usr/bin/env python3
"""The baseline for frame rendering: the seed tutorial's own drawing loop in matplotlib.

Each frame does what the tutorial's loop does for Vehicle2b: clear the axes, draw the field
as 40 contour lines, the trail of past positions as black dots, the start marker and the
vehicle (body circle, two wheels, two sensors), set the axes, labels and title. Where the
tutorial calls plt.pause to show the frame, this saves it as a 640x480 PNG, so that the
work compared with `swarm run --frames` is the same: simulate, draw, encode, write.

Usage: matplotlib_seed_frame.py [--frames N] [--repeats R] [--out DIR]
Prints one line per repeat and then `median_frames_per_s=<value>`.
Needs numpy and matplotlib (pip install numpy matplotlib).
"""

import argparse
import os
import statistics
import sys
import tempfile
import time

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402

sys.path.insert(0, os.path.join(os.path.dirname(__file__), "..", "..", "tests", "reference"))
from seed import Vehicle2b  # noqa: E402


def draw(v, ax):
    """The tutorial's Vehicle.draw."""
    T = v.getBodyTransform()
    n_sensors = np.dot(T, v.p_sensors)
    left_wheel = np.dot(T, np.array([0, v.D / 2.0, 1]).T)
    right_wheel = np.dot(T, np.array([0, -v.D / 2.0, 1]).T)
    ax.add_patch(Circle((v.x, v.y), v.D / 2.0, fill=False, color=[0, 0, 0]))
    ax.add_patch(Circle((n_sensors[0, 0], n_sensors[1, 0]), v.scale * 0.1, color="red"))
    ax.add_patch(Circle((n_sensors[0, 1], n_sensors[1, 1]), v.scale * 0.1, color="red"))
    ax.add_patch(Circle((left_wheel[0], left_wheel[1]), v.scale * 0.2, color="black"))
    ax.add_patch(Circle((right_wheel[0], right_wheel[1]), v.scale * 0.2, color="black"))


def run(frames, out):
    sigma = 0.1
    mu = np.array([1.0, 1.0])
    G = lambda x, y: np.exp(-sigma * ((x - mu[0]) ** 2 + (y - mu[1]) ** 2))  # noqa: E731
    fig, ax = plt.subplots(figsize=(6.4, 4.8), dpi=100)
    v = Vehicle2b(0.5, 0.5, 0)
    xx = np.arange(0, 2, 0.02)
    yy = np.arange(0, 2, 0.02)
    X, Y = np.meshgrid(xx, yy)
    path = np.zeros((2, frames))
    start = time.perf_counter()
    for i in range(frames):
        plt.cla()
        Z = G(X, Y)
        plt.contour(X, Y, Z, 40, alpha=0.5)
        x, y, theta = v.updatePosition(G)
        for j in range(i):
            ax.plot(path[0, j], path[1, j], "k.", markersize=5)
        ax.plot(path[0, 0], path[1, 0], "r*", markersize=6)
        draw(v, ax)
        path[:, i] = np.array([x, y]).T
        plt.axis([0, 2, 0, 2])
        plt.xlabel("x")
        plt.ylabel("y")
        plt.title("Braitenberg vehicle 2b")
        fig.savefig(os.path.join(out, f"frame_{i:06d}.png"))
    elapsed = time.perf_counter() - start
    plt.close(fig)
    return frames / elapsed


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=100, help="frames per repeat; the seed runs T = 100")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    out = args.out or tempfile.mkdtemp(prefix="matplotlib-seed-")
    os.makedirs(out, exist_ok=True)
    rates = []
    for r in range(args.repeats):
        fps = run(args.frames, out)
        rates.append(fps)
        print(f"repeat {r}: {fps:.2f} frames/s")
    print(f"median_frames_per_s={statistics.median(rates):.3f}")


if __name__ == "__main__":
    main()
