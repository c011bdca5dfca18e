"""swarm in Python: Braitenberg-vehicle swarms on swarm's Rust engine.

    import swarm
    sim = swarm.Simulation(swarm.load("scenarios/seed_2b.ron"))
    sim.step(100); print(sim.state()["x"])

* ``load`` / ``Scenario.from_str`` read and check a scenario as ``swarm run`` does, and
  raise ``SwarmError`` with the command's message (file, line:column, field path).
* ``run`` runs ``swarm run`` itself and ``read_run`` reads what it wrote.
* ``Simulation`` steps one world from Python, with numpy state, readings and drives;
  vehicles under ``controller: External`` take their wheel drives from ``set_drive``.
* ``VecEnv`` steps many independent copies of a scenario in one call, in parallel.
  ``swarm.gym`` and ``swarm.pettingzoo`` adapt it to Gymnasium and PettingZoo.
"""

from __future__ import annotations

import json
import os
import warnings
from typing import Any, Callable, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from . import _swarm
from ._swarm import Scenario, SwarmError

__all__ = [
    "Scenario",
    "Simulation",
    "SwarmError",
    "VecEnv",
    "load",
    "main",
    "read_run",
    "run",
]

__version__ = _swarm.__version__

PathLike = Union[str, "os.PathLike[str]"]


def _spec(value: Any) -> str:
    """A Python value as ``--set`` spells it."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, str)):
        return str(value)
    raise SwarmError(f"--set values must be numbers, booleans or strings; got {value!r}")


def _specs(set: Optional[Mapping[str, Any]]) -> list:
    if set is None:
        return []
    if not isinstance(set, Mapping):
        raise SwarmError(f"set must be a dict of field path to value; got {type(set).__name__}")
    return [f"{path}={_spec(value)}" for path, value in set.items()]


def load(path: PathLike, set: Optional[Mapping[str, Any]] = None) -> Scenario:
    """Loads and checks the scenario file ``path``, with ``set`` overrides such as
    ``{"steps": 50, "vehicles[0].count": 100}``, as ``swarm run PATH --set …`` does."""
    return Scenario.load(os.fspath(path), _specs(set))


def main(args: Sequence[str]) -> int:
    """Runs the ``swarm`` command line with ``args`` (without the program name); raises
    ``SwarmError`` where the command exits 2."""
    return _swarm.main([os.fspath(a) for a in args])


def run(
    scenario: PathLike,
    out: Optional[PathLike] = None,
    steps: Optional[int] = None,
    threads: Optional[int] = None,
    seed: Optional[int] = None,
    set: Optional[Mapping[str, Any]] = None,
    force: bool = False,
    trajectory_format: Optional[str] = None,
    frames: bool = False,
    args: Sequence[str] = (),
) -> str:
    """Runs ``swarm run`` on the scenario file: writes the same run directory (``out``, or
    ``out/<scenario name>`` as the command does) and returns its path. ``args`` passes
    further flags of ``swarm run``. Frames are off unless ``frames`` is true."""
    argv = ["--quiet", "run", os.fspath(scenario)]
    if out is not None:
        argv += ["--out", os.fspath(out)]
    else:
        stem = os.path.splitext(os.path.basename(os.fspath(scenario)))[0] or "run"
        out = os.path.join("out", stem)
    if steps is not None:
        argv += ["--steps", str(int(steps))]
    if threads is not None:
        argv += ["--threads", str(int(threads))]
    if seed is not None:
        argv += ["--seed", str(int(seed))]
    for spec in _specs(set):
        argv += ["--set", spec]
    if force:
        argv.append("--force")
    if trajectory_format is not None:
        argv += ["--trajectory-format", str(trajectory_format)]
    if not frames:
        argv.append("--no-frames")
    argv += [os.fspath(a) for a in args]
    code = _swarm.main(argv)
    if code != 0:
        raise KeyboardInterrupt(
            f"swarm run stopped part way (exit code {code}); `swarm resume {out}` continues it"
        )
    return os.fspath(out)


def read_run(dir: PathLike) -> Tuple[dict, np.ndarray]:
    """The manifest (``run.json``) of the run in ``dir`` as a dict, and its trajectory from
    ``trajectory.csv`` or ``trajectory.npy`` as float64 of shape (records, vehicles, 5):
    step, id, x, y, theta."""
    manifest, trajectory = _swarm.read_run(os.fspath(dir))
    return json.loads(manifest), trajectory


class Simulation(_swarm.Simulation):
    """One world of a scenario, stepped from Python on the engine of ``swarm run``.

    ``Simulation(scenario)`` takes a ``Scenario`` or a path. ``step(n)`` runs n updates with
    the GIL released; ``state()`` is a dict of numpy arrays ``id``, ``kind``, ``x``, ``y``,
    ``theta`` in the scenario's precision; ``readings()`` is (agents, sensors) and
    ``drive()`` (agents, 2). ``set_drive(array)`` sets the drives of vehicles under
    ``controller: External`` until set again.
    """

    def __new__(cls, scenario: Union[Scenario, PathLike], threads: Optional[int] = None):
        if not isinstance(scenario, Scenario):
            scenario = load(scenario)
        return super().__new__(cls, scenario, threads)

    def __init__(self, scenario: Union[Scenario, PathLike], threads: Optional[int] = None):
        self._float = np.float32 if self.precision == "f32" else np.float64
        if self.start_warning is not None:
            warnings.warn(self.start_warning, stacklevel=2)

    def state(self, out: Optional[dict] = None) -> dict:
        """Every living agent in id order: ``id``, ``kind`` (-1 for point agents), ``x``,
        ``y``, ``theta``. ``out``, a dict from an earlier call with as many agents, is
        refilled in place and returned."""
        if out is None:
            # numpy's allocator asks the kernel for huge pages, so fresh arrays fault less.
            n = self.n_agents
            out = {
                "id": np.empty(n, np.uint32),
                "kind": np.empty(n, np.int32),
                "x": np.empty(n, self._float),
                "y": np.empty(n, self._float),
                "theta": np.empty(n, self._float),
            }
        return super().state(out)

    def set_drive(self, drive: Any) -> int:
        return super().set_drive(np.ascontiguousarray(drive, dtype=np.float64))


RewardFn = Callable[[dict], Any]


class VecEnv:
    """``num_envs`` independent copies of a scenario, stepped in parallel in one call.

    ``reset()`` returns observations (num_envs, n_agents, n_sensors), float32: what each
    vehicle's sensors read. ``step(actions)`` takes wheel drives (num_envs, n_agents, 2) for
    the vehicles under ``controller: External`` and returns observations, rewards
    (num_envs, n_agents), terminations and truncations (num_envs,).

    ``reset()`` starts every copy's next episode; ``reset(seed)`` starts again from episode 0
    under ``seed``. Copy ``e``'s episode ``k`` places its vehicles as the scenario does under
    seed ``VecEnv.episode_seed(seed, e, k)``.

    ``reward`` is either a dict weighing the built-in terms (``source_distance``,
    ``approach``, ``speed``; see ``VecEnv.reward_terms()``), or a callable given ``state()``
    after each step, returning rewards of shape (num_envs, n_agents). A copy whose episode
    ended is reset by the next ``step``, which returns its first observation and zero reward
    (gymnasium's next-step autoreset).
    """

    def __init__(
        self,
        scenario: Union[Scenario, PathLike],
        num_envs: int,
        seed: int = 0,
        threads: Optional[int] = None,
        reward: Union[None, Mapping[str, float], RewardFn] = None,
        max_steps: Optional[int] = None,
        goal_radius: Optional[float] = None,
        batched: Optional[bool] = None,
    ):
        if not isinstance(scenario, Scenario):
            scenario = load(scenario)
        self.scenario = scenario
        self._reward_fn = reward if callable(reward) else None
        weights = None if callable(reward) or reward is None else dict(reward)
        if self._reward_fn is not None:
            weights = {}
        self._env = _swarm.VecEnv(
            scenario, int(num_envs), int(seed), threads, weights, max_steps, goal_radius, batched
        )
        self.num_envs = self._env.num_envs
        self.n_agents = self._env.n_agents
        self.n_sensors = self._env.n_sensors
        self.max_steps = self._env.max_steps
        self._resetting = np.zeros(self.num_envs, dtype=bool)

    @property
    def backend(self) -> str:
        """``"batched"``: every copy's vehicles share one simulation, which steps them all at
        once on every core (chosen when copies cannot affect each other and the world does
        not depend on the clock: no carried sources, no proximity sensors, no contacts, no
        moving or switching sources, no delays); ``"per_copy"``: one simulation per copy."""
        return self._env.backend

    @staticmethod
    def episode_seed(seed: int, env: int, episode: int) -> int:
        """The seed with which copy ``env`` places its vehicles in episode ``episode``."""
        return _swarm.VecEnv.episode_seed(seed, env, episode)

    @staticmethod
    def reward_terms() -> list:
        """The built-in reward terms, as (name, meaning)."""
        return _swarm.VecEnv.reward_terms()

    def reset(self, seed: Optional[int] = None) -> np.ndarray:
        self._resetting[:] = False
        return self._env.reset(None if seed is None else int(seed))

    def step(self, actions: Any):
        actions = np.ascontiguousarray(actions, dtype=np.float64)
        obs, reward, terminated, truncated = self._env.step(actions)
        if self._reward_fn is not None:
            reward = np.asarray(self._reward_fn(self._env.state()), dtype=np.float32)
            if reward.shape != (self.num_envs, self.n_agents):
                raise SwarmError(
                    f"the reward function must return shape ({self.num_envs}, {self.n_agents}); "
                    f"got {reward.shape}"
                )
            # Copies reset by this step start a new episode: nothing to reward yet.
            reward = np.where(self._resetting[:, None], np.float32(0), reward)
        self._resetting = terminated | truncated
        return obs, reward, terminated, truncated

    def state(self) -> dict:
        """Every copy's vehicles: ``x``, ``y``, ``theta`` (num_envs, n_agents) and the
        episode's ``step`` (num_envs,)."""
        return self._env.state()
