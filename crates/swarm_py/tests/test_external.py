"""`controller: External`: the wiring is skipped and the wheels take the drives set from Python."""

import math

import numpy as np

import swarm
from conftest import cli, path

MIXED = """(
    steps: 50,
    seed: 4,
    world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Torus),
    sources: [(position: (x: 1.0, y: 1.0), field: Gaussian(sigma: 2.0))],
    kinds: [
        (name: "remote", sensors: [(position: (x: 0.05, y: 0.0), gain: 1.0)],
         wiring: [[1.0, 1.0]], controller: External),
    ],
    vehicles: [
        (kind: "2b", count: 3, controller: External),
        (kind: "2b", count: 3),
        (kind: "remote", pose: (x: 0.5, y: 0.5, theta: 0.0)),
    ],
)"""


def test_equal_drives_go_straight_and_unequal_ones_turn():
    scenario = swarm.Scenario.from_str(MIXED)
    assert scenario.external
    sim = swarm.Simulation(scenario)
    start = sim.state()
    drive = np.zeros((7, 2))
    drive[0] = [4.0, 4.0]  # straight on
    drive[1] = [0.0, 0.1]  # turns left
    drive[2] = [0.0, 0.0]  # stands
    drive[3:6] = 1e6  # rows of wired vehicles are not used
    drive[6] = [2.0, 2.0]
    assert sim.set_drive(drive) == 4
    sim.step()
    now = sim.state()
    assert np.array_equal(sim.drive()[[0, 1, 2, 6]], drive[[0, 1, 2, 6]])
    # The seed's body: forward r/D (left + right) pstep = 0.5 * 8 * 0.005.
    dx, dy = now["x"][0] - start["x"][0], now["y"][0] - start["y"][0]
    assert math.isclose(math.hypot(dx, dy), 0.02, rel_tol=1e-12)
    assert now["theta"][0] == start["theta"][0]
    # A right wheel faster than the left turns the vehicle counter-clockwise.
    # ostep r/D (right - left) = 4 * 0.5 * 0.1.
    assert math.isclose(now["theta"][1] - start["theta"][1], 0.2, rel_tol=1e-12)
    assert (now["x"][2], now["y"][2], now["theta"][2]) == (start["x"][2], start["y"][2], start["theta"][2])
    # The wired vehicles drove on their readings, as ever.
    wired = sim.drive()[3:6]
    assert (wired > 0).all() and (wired < 100).all()
    # Drives hold until set again.
    sim.step(3)
    assert np.array_equal(sim.drive()[[0, 1, 2, 6]], drive[[0, 1, 2, 6]])


def test_external_vehicles_match_the_same_drives_given_by_wiring():
    """A bias-only wired kind and an External kind given that bias move alike, bit for bit."""
    base = """(
        steps: 30, seed: 9,
        world: (min: (x: 0.0, y: 0.0), max: (x: 2.0, y: 2.0), boundary: Torus),
        sources: [(position: (x: 1.0, y: 1.0), field: Gaussian(sigma: 2.0))],
        kinds: [(name: "k", sensors: [(position: (x: 0.05, y: 0.0), gain: 1.0)],
                 wiring: [[0.0, 0.0]], bias: [1.5, 2.5]%s)],
        vehicles: [(kind: "k", count: 40)],
    )"""
    wired = swarm.Simulation(swarm.Scenario.from_str(base % ""))
    remote = swarm.Simulation(swarm.Scenario.from_str(base % ", controller: External"))
    remote.set_drive(np.tile([1.5, 2.5], (40, 1)))
    wired.step(30)
    remote.step(30)
    for key in ("x", "y", "theta"):
        assert np.array_equal(wired.state()[key], remote.state()[key])


def test_a_run_from_a_file_leaves_external_vehicles_standing(tmp_path, swarm_bin):
    scenario = path("examples", "python", "light_seekers.ron")
    code, _, err = cli(swarm_bin, "--quiet", "run", scenario, "--out", str(tmp_path / "r"),
                       "--steps", "20", "--no-frames")
    assert code == 0, err
    _, trajectory = swarm.read_run(tmp_path / "r")
    assert np.array_equal(trajectory[0, :, 2:], trajectory[-1, :, 2:])
