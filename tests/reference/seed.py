#!/usr/bin/env python3
"""The seed tutorial's two programs, reconstructed, without their plotting.

The tutorial's code lost its line breaks and two indices when its page was
flattened (`X = -0.3` was `X[0] = -0.3`, and the Gaussian used `mu` where it
meant `mu[0]` and `mu[1]`).  This file restores them and changes nothing else:
the update order, the sensor placement and the edge rule are the tutorial's.

Usage: seed.py OUT_DIR
Writes OUT_DIR/seed_gradient.csv, seed_2a.csv and seed_2b.csv with the header
step,id,x,y,theta, where step 0 is the initial state.
"""

import os
import sys

import numpy as np


# ---- Program 1: the point agent following the gradient ----------------------

def gradient_path():
    T = 500
    h = 0.01
    sigma = 1.0
    m = 0.5
    f = lambda x, m: -2.0 * sigma * (x - m) * np.exp(-sigma * (x - m) ** 2)
    X = np.zeros(T)
    t = np.zeros(T)
    X[0] = -0.3
    for i in range(T - 1):
        X[i + 1] = X[i] + h * f(X[i], m)
        t[i + 1] = t[i] + h
    return [(float(x), 0.0, 0.0) for x in X]


# ---- Program 2: vehicles 2a and 2b ------------------------------------------

class Vehicle(object):
    def __init__(self, x0, y0, theta0):
        self.pstep = 0.005
        self.ostep = 4.0
        self.x, self.y, self.theta = x0, y0, theta0
        self.scale = 0.05
        self.r = 1.0 * self.scale  # Wheel radius
        self.D = 2.0 * self.scale  # Diameter of the robot
        # Position of the sensors in the body frame of reference
        self.p_sensors = np.array([
            [self.r * np.cos(np.pi / 4.0), self.r * np.sin(np.pi / 4.0), 1],
            [self.r * np.cos(-np.pi / 4.0), self.r * np.sin(-np.pi / 4.0), 1],
        ]).T

    def getSensorTransform(self):
        raise NotImplementedError

    def getBodyTransform(self):
        return np.array([
            [np.cos(self.theta), -np.sin(self.theta), self.x],
            [np.sin(self.theta), np.cos(self.theta), self.y],
            [0.0, 0.0, 1.0],
        ])

    def sense(self, G):
        k1 = 10.0
        k2 = 10.0
        P = self.getSensorTransform()
        T = self.getBodyTransform()
        n_sensors = np.dot(T, np.dot(self.p_sensors, P))
        r1 = G(n_sensors[0, 0], n_sensors[1, 0])
        r2 = G(n_sensors[0, 1], n_sensors[1, 1])
        return k1 * r1, k2 * r2

    def wrap(self, x, y):
        if x < 0:
            x = 2.0
        elif x > 2.0:
            x = 0.0
        if y < 0:
            y = 2.0
        elif y > 2.0:
            y = 0
        return x, y

    def updatePosition(self, G):
        phi_L, phi_R = self.sense(G)
        vl = (self.r / self.D) * (phi_R + phi_L)
        omega = (self.r / self.D) * (phi_R - phi_L)
        self.theta += self.ostep * omega
        self.x += self.pstep * vl * np.cos(self.theta)
        self.y += self.pstep * vl * np.sin(self.theta)
        self.x, self.y = self.wrap(self.x, self.y)
        return self.x, self.y, self.theta


class Vehicle2a(Vehicle):
    def getSensorTransform(self):
        return np.array([[1, 0], [0, 1]])


class Vehicle2b(Vehicle):
    def getSensorTransform(self):
        return np.array([[0, 1], [1, 0]])


def vehicle_path(cls, steps=100):
    sigma = 0.1
    mu = np.array([1.0, 1.0])
    G = lambda x, y: np.exp(-sigma * ((x - mu[0]) ** 2 + (y - mu[1]) ** 2))
    v = cls(0.5, 0.5, 0)
    rows = [(0.5, 0.5, 0.0)]
    for _ in range(steps):
        x, y, theta = v.updatePosition(G)
        rows.append((float(x), float(y), float(theta)))
    return rows


def write(path, rows):
    with open(path, "w") as f:
        f.write("step,id,x,y,theta\n")
        for step, (x, y, theta) in enumerate(rows):
            f.write(f"{step},0,{x!r},{y!r},{theta!r}\n")


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else "."
    os.makedirs(out, exist_ok=True)
    write(os.path.join(out, "seed_gradient.csv"), gradient_path())
    write(os.path.join(out, "seed_2a.csv"), vehicle_path(Vehicle2a))
    write(os.path.join(out, "seed_2b.csv"), vehicle_path(Vehicle2b))


if __name__ == "__main__":
    main()
