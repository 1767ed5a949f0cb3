"""One mcaa episode as a PettingZoo ``ParallelEnv``.

Agents are named as ``mcaa simulate --dump`` and the ROS nodes name them: ``rover_0``, ...,
``drone_0``, ..., ``comms_0``, .... Each observes a float32 vector (quadrant densities, energy
and, where the scenario says so, its position; a drone its camera grid) and acts with three
floats: the move's x and y, then a rover's radius, a drone's height or a station's settle, each
clamped into its range as the simulator clamps it.

An agent out of energy is terminated, and leaves ``agents``; the episode ends after the
scenario's ``steps`` states, which truncates whoever is left. Rewards are the simulator's:
``"dense"`` (eq. 10), ``"increment"`` (the team fitness each state adds, to the agents it is
credited to) or ``"difference"`` (the same, a station paid only for cover no other gives). ``infos[agent]`` is empty until the last state, where it holds the episode's
``team_fitness`` and ``pois_visited``.
"""

from __future__ import annotations

import functools

import numpy as np
from gymnasium import spaces
from pettingzoo import ParallelEnv

from ._mcaa import Batch, stage_count

SPECIES = ("rover", "drone", "comms")


def parallel_env(scenario: str = "loose", **kwargs) -> "McaaParallelEnv":
    """The PettingZoo constructor convention: ``mcaa.env.parallel_env("tight-3")``."""
    return McaaParallelEnv(scenario, **kwargs)


class McaaParallelEnv(ParallelEnv):
    metadata = {"name": "mcaa_v0", "render_modes": []}

    def __init__(
        self,
        scenario: str = "loose",
        *,
        stage: int = 1,
        team: tuple[int, int, int] | None = None,
        reward: str = "dense",
        render_mode: str | None = None,
    ):
        if render_mode is not None:
            raise ValueError(
                f"render_mode {render_mode!r}: this environment draws nothing itself; "
                "record with `mcaa simulate --record` and draw with `mcaa replay`"
            )
        self.render_mode = None
        self.scenario = scenario
        self.stage = stage
        self.stages = stage_count(scenario)
        # One episode of the Rust simulator; its buffers, seen as numpy views.
        self.batch = Batch(scenario, 1, stage=stage, team=team, reward=reward)
        counts = dict(zip(SPECIES, self.batch.team))
        self._where = {}
        for s in SPECIES:
            for i in range(counts[s]):
                self._where[f"{s}_{i}"] = (s, i)
        self.possible_agents = self.batch.agent_ids()
        self.agents = []
        self._obs = {s: self.batch.obs(s) for s in SPECIES}
        self._act = {s: self.batch.actions(s) for s in SPECIES}
        self._reward = {s: self.batch.reward(s) for s in SPECIES}
        self._observation_spaces = {}
        self._action_spaces = {}
        for a, (s, _) in self._where.items():
            dim = self.batch.obs_dim(s)
            self._observation_spaces[a] = spaces.Box(0.0, np.inf, (dim,), np.float32)
            low, high = self.batch.action_bounds(s)
            self._action_spaces[a] = spaces.Box(
                np.array(low, np.float32), np.array(high, np.float32), dtype=np.float32
            )
        self._episode = 0

    # The spaces are fixed per agent: the same object on every call, as PettingZoo asks.
    def observation_space(self, agent: str) -> spaces.Box:
        return self._observation_spaces[agent]

    def action_space(self, agent: str) -> spaces.Box:
        return self._action_spaces[agent]

    @property
    def num_steps(self) -> int:
        """T, the episode's length in steps."""
        return self.batch.steps

    def reset(self, seed: int | None = None, options: dict | None = None):
        """A new episode on ``seed`` (the scenario's episode seed; 0 when absent), as
        ``mcaa simulate --seed`` plays its first episode."""
        if seed is None:
            seed = self._episode
        self._seed = int(seed)
        self._episode += 1
        self.batch.reset([self._seed])
        self.agents = list(self.possible_agents)
        return self._observations(), {a: {} for a in self.agents}

    def _observations(self):
        return {a: self._obs[s][0, i].copy() for a, (s, i) in self._where.items() if a in self.agents}

    def step(self, actions: dict):
        if not self.agents:
            raise RuntimeError("the episode is over: reset the environment")
        for a, act in actions.items():
            if a not in self._where:
                raise KeyError(f"no agent {a!r}; the agents are {', '.join(self.possible_agents)}")
            s, i = self._where[a]
            act = np.asarray(act, dtype=np.float32)
            if act.shape != (3,):
                raise ValueError(f"the action of {a} has shape {act.shape}, not (3,)")
            self._act[s][0, i] = act
        live = list(self.agents)
        self.batch.step()
        active = {s: self.batch.active(s)[0] for s in SPECIES}
        obs = {a: self._obs[s][0, i].copy() for a, (s, i) in ((a, self._where[a]) for a in live)}
        rewards = {a: float(self._reward[s][0, i]) for a, (s, i) in ((a, self._where[a]) for a in live)}
        over = self.batch.done
        terminations = {a: not bool(active[self._where[a][0]][self._where[a][1]]) for a in live}
        truncations = {a: over and not terminations[a] for a in live}
        infos = {a: {} for a in live}
        if over:
            score = self.batch.score(0)
            for a in live:
                infos[a] = {"team_fitness": score["team_fitness"], "pois_visited": score["pois_visited"]}
        self.agents = [a for a in live if not (terminations[a] or truncations[a])]
        return obs, rewards, terminations, truncations, infos

    def state_json(self) -> str:
        """The current state as JSON: the fields of a line of ``mcaa simulate --dump``."""
        return self.batch.state_json(0, 0)

    def score(self) -> dict:
        """The episode's team fitness and POIs visited so far."""
        return self.batch.score(0)

    def render(self):
        return None

    def close(self):
        pass
