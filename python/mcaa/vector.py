"""Many episodes per call: the simulator's own buffers as numpy arrays."""

from __future__ import annotations

import numpy as np

from ._mcaa import Batch, episode_seed

SPECIES = ("rover", "drone", "comms")


class VecEnv:
    """``num_envs`` episodes of one scenario stepped together, in Rust, without the GIL.

    Observations, actions and rewards are dicts by species of numpy arrays shaped
    ``(num_envs, agents, width)`` (rewards ``(num_envs, agents)``). They are views of the
    simulator's buffers, not copies: ``reset`` and ``step`` write into them in place, so keep a
    copy (``arr.copy()``) of what must outlive a step. Write actions into ``env.actions[s]``
    and call ``step()``, or pass a dict of arrays to ``step``, which copies them in.

    Seeds follow ``mcaa simulate``: ``reset(seed=S)`` plays episode i on seed S + i.
    """

    def __init__(
        self,
        scenario: str,
        num_envs: int,
        *,
        stage: int = 1,
        team: tuple[int, int, int] | None = None,
        reward: str = "dense",
    ):
        self.batch = Batch(scenario, num_envs, stage=stage, team=team, reward=reward)
        self.num_envs = num_envs
        self.team = dict(zip(SPECIES, self.batch.team))
        self.species = tuple(s for s in SPECIES if self.team[s] > 0)
        self.obs = {s: self.batch.obs(s) for s in SPECIES}
        self.actions = {s: self.batch.actions(s) for s in SPECIES}
        self.rewards = {s: self.batch.reward(s) for s in SPECIES}
        self.steps = self.batch.steps

    def reset(self, seed: int = 0, seeds=None):
        """Starts every episode: episode i on ``seeds[i]``, or on ``seed + i``."""
        if seeds is None:
            seeds = [episode_seed(seed, i) for i in range(self.num_envs)]
        self.batch.reset([int(s) for s in seeds])
        return self.obs

    def step(self, actions=None):
        """One step of every episode: (obs, rewards, done), all views but ``done``."""
        if actions is not None:
            for s, a in actions.items():
                np.copyto(self.actions[s], a, casting="same_kind")
        self.batch.step()
        return self.obs, self.rewards, self.batch.done

    def active(self, species: str) -> np.ndarray:
        """Which agents of ``species`` still act, shaped (num_envs, agents)."""
        return self.batch.active(species)

    def score(self, e: int) -> dict:
        """Episode ``e``'s team fitness and POIs visited so far."""
        return self.batch.score(e)

    @property
    def t(self) -> int:
        return self.batch.t

    @property
    def done(self) -> bool:
        return self.batch.done
