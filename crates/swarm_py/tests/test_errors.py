"""Bad input of any kind raises swarm.SwarmError with the command line's own message."""

import numpy as np
import pytest

import swarm
from conftest import cli, path


def cli_error(swarm_bin, *args):
    code, _, err = cli(swarm_bin, *args)
    assert code == 2, err
    assert err.startswith("error: "), err
    return err[len("error: "):].strip()


def test_swarm_error_is_a_value_error():
    assert issubclass(swarm.SwarmError, ValueError)


@pytest.mark.parametrize(
    "text",
    [
        "(steps: 1, seed: 1, vehicles: [(kind: \"2x\", count: 3)])",
        "(steps: 1, seed: 1, vehicles: [(kind: \"2b\", count: 3, colour: 1)])",
        "(steps: 1, seed: 1,\n vehicles: [(kind: \"2b\", pose: (x: 0.5, y: 0.5, theta: inf))])",
        "(steps: 1, seed: 1, vehicles: [(kind: \"gradient\", count: 2, controller: External)])",
        "(steps: 1, seed: 1, vehicles: [(kind: \"2b\", count: 2, controller: Remote)])",
        "(steps: 1, seed: 1, vehicles: [",
        "",
    ],
)
def test_bad_text_gives_the_command_lines_message(text, tmp_path, swarm_bin):
    file = tmp_path / "bad.ron"
    file.write_text(text)
    expected = cli_error(swarm_bin, "validate", str(file))
    with pytest.raises(swarm.SwarmError) as from_file:
        swarm.load(str(file))
    assert str(from_file.value) == expected
    with pytest.raises(swarm.SwarmError) as from_text:
        swarm.Scenario.from_str(text, name=str(file))
    assert str(from_text.value) == expected


def test_messages_name_file_line_column_and_field(tmp_path):
    file = tmp_path / "bad.ron"
    file.write_text("(steps: 1, seed: 1,\n vehicles: [(kind: \"2b\", count: 3, colour: 1)])")
    with pytest.raises(swarm.SwarmError, match=r"bad\.ron:2:\d+: .*colour.*vehicles\[0\]"):
        swarm.load(file)
    # A value that parses but is refused names where the file writes it, too.
    text = "(steps: 1, seed: 1, vehicles: [(kind: \"2x\", count: 3)])"
    column = text.index('"2x"') + 1
    with pytest.raises(swarm.SwarmError, match=rf"<string>:1:{column}: vehicles\[0\]\.kind: unknown kind"):
        swarm.Scenario.from_str(text)


@pytest.mark.parametrize(
    "overrides",
    [{"nope": 1}, {"steps": -1}, {"vehicles[0].count": 1e12}, {"vehicles[3].kind": "2a"}],
)
def test_bad_overrides_give_the_command_lines_message(overrides, swarm_bin):
    scenario = path("scenarios", "seed_2b.ron")
    args = ["validate", scenario]
    for k, v in overrides.items():
        args += ["--set", f"{k}={v}"]
    expected = cli_error(swarm_bin, *args)
    with pytest.raises(swarm.SwarmError) as caught:
        swarm.load(scenario, set=overrides)
    assert str(caught.value) == expected


def test_missing_file_and_directory(tmp_path, swarm_bin):
    for target in [tmp_path / "missing.ron", tmp_path]:
        expected = cli_error(swarm_bin, "validate", str(target))
        with pytest.raises(swarm.SwarmError) as caught:
            swarm.load(target)
        assert str(caught.value) == expected


def test_run_refuses_what_the_command_refuses(tmp_path, swarm_bin):
    out = tmp_path / "run"
    out.mkdir()
    (out / "mine.txt").write_text("not a run")
    scenario = path("scenarios", "seed_2b.ron")
    expected = cli_error(swarm_bin, "run", scenario, "--out", str(out), "--no-frames")
    with pytest.raises(swarm.SwarmError) as caught:
        swarm.run(scenario, out=out)
    assert str(caught.value) == expected
    assert (out / "mine.txt").read_text() == "not a run"
    with pytest.raises(swarm.SwarmError, match="--set values"):
        swarm.run(scenario, out=tmp_path / "x", set={"steps": [1]})


def test_bad_arrays_and_arguments():
    scenario = swarm.load(path("examples", "python", "light_seekers.ron"))
    sim = swarm.Simulation(scenario)
    with pytest.raises(swarm.SwarmError, match=r"shape \(16, 2\)"):
        sim.set_drive(np.zeros((15, 2)))
    with pytest.raises(swarm.SwarmError, match="not finite"):
        sim.set_drive(np.full((16, 2), np.nan))
    with pytest.raises(swarm.SwarmError, match="threads"):
        swarm.Simulation(scenario, threads=0)
    env = swarm.VecEnv(scenario, num_envs=3)
    with pytest.raises(swarm.SwarmError, match=r"shape \(3, 16, 2\)"):
        env.step(np.zeros((3, 16, 3)))
    bad = np.zeros((3, 16, 2))
    bad[2, 5, 1] = np.inf
    with pytest.raises(swarm.SwarmError, match=r"actions\[2, 5, 1\] is inf"):
        env.step(bad)
    with pytest.raises(swarm.SwarmError, match="num_envs"):
        swarm.VecEnv(scenario, num_envs=0)
    with pytest.raises(swarm.SwarmError, match="unknown reward term"):
        swarm.VecEnv(scenario, num_envs=1, reward={"happiness": 1.0})
    with pytest.raises(swarm.SwarmError, match="contacts.*not built in"):
        swarm.VecEnv(scenario, num_envs=1, reward={"contacts": -1.0})
    with pytest.raises(swarm.SwarmError, match="max_steps"):
        swarm.VecEnv(scenario, num_envs=1, max_steps=0)
    big = swarm.load(path("examples", "python", "light_seekers.ron"), set={"vehicles[0].count": 1000})
    with pytest.raises(swarm.SwarmError, match="more than"):
        swarm.VecEnv(big, num_envs=1 << 20)
    moving = swarm.load(path("scenarios", "moving_light.ron"))
    with pytest.raises(swarm.SwarmError, match="batched=True"):
        swarm.VecEnv(moving, num_envs=2, batched=True)
    with pytest.raises(swarm.SwarmError, match="reward function must return"):
        swarm.VecEnv(scenario, num_envs=2, reward=lambda s: np.zeros(3)).step(np.zeros((2, 16, 2)))
    # Nothing above broke the environment.
    obs, *_ = env.step(np.zeros((3, 16, 2)))
    assert obs.shape == (3, 16, 2)


def test_a_seed_that_leaves_no_room_is_refused(tmp_path):
    # Room only in a strip 0.0015 wide at the region's right edge (bodies of diameter 0.1):
    # 1000 draws miss it under about one seed in five.
    file = tmp_path / "narrow.ron"
    file.write_text(
        "(steps: 5, seed: 0, obstacles: [Box(min: (x: -1.0, y: -1.0), max: (x: 0.9485, y: 3.0))],"
        " vehicles: [(kind: \"2b\", count: 1, region: (min: (x: 0.0, y: 0.0), max: (x: 1.0, y: 1.0)))])"
    )

    def loads(seed):
        try:
            return swarm.load(file, set={"seed": seed})
        except swarm.SwarmError:
            return None

    scenario = next(s for s in map(loads, range(100)) if s is not None)
    bad = next(seed for seed in range(1000) if loads(seed) is None)
    with pytest.raises(swarm.SwarmError, match=f"found no spot clear of the obstacles in 1000 draws under seed {bad};"):
        scenario.with_seed(bad)
    # A VecEnv whose copy would start inside the box says which copy and episode.
    env_seed = next(s for s in range(1000) if loads(swarm.VecEnv.episode_seed(s, 0, 0)) is None)
    inner = swarm.VecEnv.episode_seed(env_seed, 0, 0)
    with pytest.raises(swarm.SwarmError, match=f"environment 0, episode 0: .*under seed {inner};"):
        swarm.VecEnv(scenario, num_envs=1, seed=env_seed)
    ok = next(s for s in range(1000) if loads(swarm.VecEnv.episode_seed(s, 0, 0)) is not None)
    env = swarm.VecEnv(scenario, num_envs=1, seed=ok)
    assert env.state()["x"][0, 0] >= 0.9985
    # A copy whose next episode cannot be placed fails the step that would reset it, and
    # the next step again, leaving the copy where it was.
    seed = next(s for s in range(1000)
                if loads(swarm.VecEnv.episode_seed(s, 0, 0)) is not None
                and loads(swarm.VecEnv.episode_seed(s, 0, 1)) is None)
    for batched in (True, False):
        env = swarm.VecEnv(scenario, num_envs=1, seed=seed, max_steps=1, batched=batched)
        drive = np.ones((1, 1, 2))
        assert env.step(drive)[3].all()
        before = env.state()
        for _ in range(2):
            with pytest.raises(swarm.SwarmError, match="environment 0, episode 1: .*under seed"):
                env.step(drive)
        after = env.state()
        assert all(np.array_equal(before[k], after[k]) for k in before)
