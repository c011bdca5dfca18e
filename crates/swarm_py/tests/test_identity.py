"""Stepping in Python gives the same bits as `swarm run` of the same scenario."""

import os
import re
import warnings

import numpy as np
import pytest

import swarm
from conftest import cli, path

# Every edge rule, both precisions, noise, mutual sensing, moving sources, delays, and
# point agents; groups cut so that the test stays quick.
CASES = [
    ("seed_2b.ron", {}),
    ("seed_gradient.ron", {}),
    ("swarm_1k.ron", {"steps": 30}),
    ("vehicles_as_data.ron", {"steps": 40}),
    ("moving_light.ron", {"steps": 40}),
    ("walls_reflect.ron", {"steps": 40}),
    ("zoo.ron", {"steps": 25}),
    ("mutual_100k.ron", {"steps": 3, "vehicles[0].count": 3000}),
]


def python_trajectory(scenario_file, overrides):
    scenario = swarm.load(path("scenarios", scenario_file), set=overrides)
    sim = swarm.Simulation(scenario)
    records = []

    def record():
        s = sim.state()
        records.append(
            np.stack(
                [
                    np.full(len(s["id"]), sim.step_count, dtype=np.float64),
                    s["id"].astype(np.float64),
                    s["x"].astype(np.float64),
                    s["y"].astype(np.float64),
                    s["theta"].astype(np.float64),
                ],
                axis=1,
            )
        )

    record()
    for _ in range(scenario.steps):
        sim.step()
        record()
    return scenario, np.stack(records)


@pytest.mark.parametrize("scenario_file,overrides", CASES)
def test_python_stepping_matches_the_command_line(scenario_file, overrides, tmp_path, swarm_bin):
    scenario, ours = python_trajectory(scenario_file, overrides)
    out = tmp_path / "cli"
    args = ["--quiet", "run", path("scenarios", scenario_file), "--out", str(out), "--no-frames"]
    for k, v in overrides.items():
        args += ["--set", f"{k}={v}"]
    code, _, err = cli(swarm_bin, *args)
    assert code == 0, err
    manifest, theirs = swarm.read_run(out)
    assert manifest["status"] == "complete"
    assert manifest["agents"] == scenario.n_agents
    assert theirs.shape == ours.shape
    # Bit for bit: the CSV holds each float in shortest round-trip form.
    assert np.array_equal(theirs, ours)
    # A point agent's heading is 0, and every heading is finite.
    assert np.isfinite(ours).all()


def test_run_writes_what_the_command_writes(tmp_path, swarm_bin):
    scenario = path("scenarios", "swarm_1k.ron")
    ours = swarm.run(scenario, out=tmp_path / "py", steps=20, threads=1, trajectory_format="npy")
    code, _, err = cli(swarm_bin, "--quiet", "run", scenario, "--out", str(tmp_path / "cli"),
                       "--steps", "20", "--threads", "2", "--trajectory-format", "npy", "--no-frames")
    assert code == 0, err
    a = open(os.path.join(ours, "trajectory.npy"), "rb").read()
    b = open(tmp_path / "cli" / "trajectory.npy", "rb").read()
    assert a == b
    m_ours, t_ours = swarm.read_run(ours)
    m_cli, t_cli = swarm.read_run(tmp_path / "cli")
    assert np.array_equal(t_ours, t_cli)
    assert t_ours.shape == (21, 1000, 5)
    assert (m_ours["settings"]["steps"], m_ours["settings"]["threads"]) == (20, 1)
    assert sorted(os.listdir(ours)) == sorted(os.listdir(tmp_path / "cli"))
    # NPY and CSV read back alike.
    csv = swarm.run(scenario, out=tmp_path / "csv", steps=20)
    assert np.array_equal(swarm.read_run(csv)[1], t_ours)


def test_threads_do_not_change_the_bits():
    scenario = swarm.load(path("scenarios", "swarm_100k.ron"), set={"steps": 3})
    a = swarm.Simulation(scenario, threads=1)
    a.step(3)
    b = swarm.Simulation(scenario)
    b.step(3)
    for key in ("x", "y", "theta"):
        assert np.array_equal(a.state()[key], b.state()[key])


def test_state_readings_and_drive():
    scenario = swarm.load(path("scenarios", "swarm_1k.ron"), set={"precision": "F32"})
    sim = swarm.Simulation(scenario)
    state = sim.state()
    assert state["x"].dtype == np.float32 and state["id"].dtype == np.uint32
    assert list(state["id"]) == list(range(1000))
    assert set(state["kind"]) == {0, 1}
    assert scenario.kinds == ["2b", "2a"]
    readings = sim.readings()
    assert readings.shape == (1000, 2) and readings.dtype == np.float32
    assert (readings > 0).all()
    # Readings are what the next step acts on: the 2b wiring crosses them onto the wheels.
    sim.step()
    drive = sim.drive()
    assert drive.shape == (1000, 2)
    assert np.array_equal(drive[:500], readings[:500, ::-1])
    assert np.array_equal(drive[500:], readings[500:])
    assert sim.step_count == 1


def test_stepping_releases_the_gil():
    """Another Python thread runs while a step is under way."""
    import threading

    scenario = swarm.load(path("scenarios", "swarm_100k.ron"), set={"steps": 1000})
    sim = swarm.Simulation(scenario)
    started, done = threading.Event(), threading.Event()

    def step():
        started.set()
        sim.step(40)
        done.set()

    worker = threading.Thread(target=step)
    worker.start()
    started.wait()
    spins = 0
    while not done.is_set():
        spins += 1
    worker.join()
    assert sim.step_count == 40
    # Holding the GIL, the step would let this loop run only at the interpreter's switch
    # interval (5 ms); released, it spins freely the whole time.
    assert spins > 10_000


def test_state_into_earlier_arrays():
    scenario = swarm.load(path("scenarios", "zoo.ron"))
    sim = swarm.Simulation(scenario)
    assert sim.precision == "f64"
    out = sim.state()
    sim.step(3)
    again = sim.state(out=out)
    assert again is out
    fresh = sim.state()
    for key in ("id", "kind", "x", "y", "theta"):
        assert np.array_equal(out[key], fresh[key]) and out[key].dtype == fresh[key].dtype
    assert (fresh["kind"] == -1).any() and (fresh["kind"] >= 0).any()
    with pytest.raises(swarm.SwarmError, match="rows"):
        sim.state(out={k: v[:-1].copy() for k, v in out.items()})
    with pytest.raises(swarm.SwarmError, match="float64"):
        sim.state(out={**out, "x": out["x"].astype(np.float32)})
    with pytest.raises(swarm.SwarmError, match="no \"theta\""):
        sim.state(out={k: v for k, v in out.items() if k != "theta"})


def test_ctrl_c_stops_a_run_resumably(tmp_path, swarm_bin):
    """Ctrl-C during `swarm.run` stops the run at the end of a step, as it stops the command:
    Python sees KeyboardInterrupt, and run.json says interrupted at a step part way."""
    import json
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "run"
    script = (
        "import swarm, sys\n"
        "try:\n"
        f"    swarm.run({path('scenarios', 'swarm_1k.ron')!r}, out={str(out)!r}, steps=200000,\n"
        "              args=['--record-every', '100000', '--checkpoint-every', '500'])\n"
        "except KeyboardInterrupt:\n"
        "    sys.exit(3)\n"
    )
    child = subprocess.Popen([sys.executable, "-c", script], stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while not (out / "checkpoint.bin").exists():
        assert time.time() < deadline and child.poll() is None, child.stderr.read()
        time.sleep(0.05)
    child.send_signal(signal.SIGINT)
    _, err = child.communicate(timeout=120)
    assert child.returncode == 3, err
    manifest = json.loads((out / "run.json").read_text())
    assert manifest["status"] == "interrupted", manifest
    assert 0 < manifest["step"] < 200000


def test_a_crowded_start_warns_as_the_command_line_does(tmp_path, swarm_bin):
    # Two groups of 600 on the same 4 x 4 torus: the second runs out of room for some.
    group = '(kind: "wanderer", count: 600, region: (min: (x: 0.0, y: 0.0), max: (x: 4.0, y: 4.0)))'
    text = (
        "(steps: 1, seed: 2, world: (min: (x: 0.0, y: 0.0), max: (x: 4.0, y: 4.0), boundary: Torus),"
        ' kinds: [(name: "wanderer", sensors: [(position: (x: 0.05, y: 0.0), gain: 0.0)],'
        " wiring: [[0.0, 0.0]], bias: [1.0, 1.0])],"
        f" vehicles: [{group}, {group}], contacts: (iterations: 4))"
    )
    file = tmp_path / "shared.ron"
    file.write_text(text)
    code, _, err = cli(swarm_bin, "run", str(file), "--out", str(tmp_path / "cli"), "--no-frames")
    assert code == 0, err
    said = re.search(r"warning: (\d+) vehicles found no spot clear of the others in 1000 draws", err)
    assert said, err
    with pytest.warns(UserWarning, match=f"^{said.group(1)} vehicles found no spot clear"):
        sim = swarm.Simulation(file)
    assert sim.overlapping_start == int(said.group(1)) > 0
    # One group alone finds room for every vehicle, and nothing is said.
    file.write_text(text.replace(f"{group}, {group}", group))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert swarm.Simulation(file).overlapping_start == 0
