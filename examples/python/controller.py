"""A controller written in numpy drives vehicles through `controller: External`.

Sixteen vehicles stand round a light on a torus. Their wiring is skipped; each step this
script reads their sensors, computes crossed excitatory drives with a forward bias (Braitenberg's
vehicle 2b, by hand) and hands them to the simulation. It prints the mean distance to the
light as it falls, and fails unless the vehicles close in on the light.

    python examples/python/controller.py
"""

import os

import numpy as np

import swarm

HERE = os.path.dirname(os.path.abspath(__file__))
LIGHT = np.array([1.0, 1.0])
SIZE = 2.0


def distance_to_light(state):
    d = np.stack([state["x"], state["y"]], axis=1) - LIGHT
    d -= SIZE * np.round(d / SIZE)  # the nearest image on the torus
    return np.hypot(d[:, 0], d[:, 1])


def controller(readings):
    """Crossed wires (left sensor to right wheel) and a small forward bias."""
    left, right = readings[:, 0], readings[:, 1]
    return np.stack([1.0 + 2.0 * right, 1.0 + 2.0 * left], axis=1)


def main():
    scenario = swarm.load(os.path.join(HERE, "light_seekers.ron"))
    sim = swarm.Simulation(scenario)
    start = distance_to_light(sim.state()).mean()
    print(f"step   0: mean distance to the light {start:.3f}")
    for step in range(1, 201):
        drive = controller(sim.readings())
        sim.set_drive(drive)
        sim.step()
        if step % 50 == 0:
            print(f"step {step:3d}: mean distance to the light {distance_to_light(sim.state()).mean():.3f}")
    end = distance_to_light(sim.state()).mean()
    if not np.array_equal(sim.drive(), drive):
        raise SystemExit("the wheels did not take the drives the controller set")
    if not end < 0.5 * start:
        raise SystemExit(f"the controller did not bring the vehicles to the light: {start:.3f} -> {end:.3f}")
    print(f"the hand-written controller brought the vehicles from {start:.3f} to {end:.3f} of the light")


if __name__ == "__main__":
    main()
