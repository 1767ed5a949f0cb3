"""mcaa from Python: Multiagent Coevolution for Asymmetric Agents.

The simulator, the built-in teams, frozen team bundles and the learner are the Rust code's own
(the extension module ``mcaa._mcaa``); this package arranges them as Python users meet them:

- ``mcaa.env.parallel_env(scenario)``: one episode as a PettingZoo ``ParallelEnv``
  (needs ``pettingzoo`` and ``gymnasium``: ``pip install "./python[pettingzoo]"``);
- ``mcaa.VecEnv(scenario, num_envs)``: many episodes per call, observations and rewards as
  numpy views of the simulator's buffers, no copies, stepped without the GIL;
- ``mcaa.Script(kind, seed)``: the built-in teams (random, greedy, greedy-basic, oracle);
- ``mcaa.TeamBundle.load(path)``: a trained team, ``act(obs, step)`` agent by agent as the ROS
  agent node runs it, or ``controller(batch)`` for a whole batch;
- ``mcaa.Mcaa(scenario, config)``: the learner, ``step()``, ``save_checkpoint`` and
  ``Mcaa.load_checkpoint``; ``mcaa.train(...)`` is ``mcaa train``.

Every result is the Rust code's: an episode stepped from Python equals ``mcaa simulate`` on the
same seed, and a bundle acts with the same bits as the Rust controller.
"""

from ._mcaa import (
    Batch,
    Controller,
    Mcaa,
    Script,
    TeamBundle,
    __version__,
    episode_seed,
    presets,
    scenario_toml,
    stage_count,
    train,
)
from .vector import VecEnv

SPECIES = ("rover", "drone", "comms")

__all__ = [
    "SPECIES",
    "Batch",
    "Controller",
    "Mcaa",
    "Script",
    "TeamBundle",
    "VecEnv",
    "__version__",
    "episode_seed",
    "presets",
    "scenario_toml",
    "stage_count",
    "train",
]
