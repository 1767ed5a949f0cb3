"""The learner and a bundle from Python, against the Rust code's own paths.

Usage: mcaa_bundle_learner.py MCAA_BINARY WORKDIR CONFIG

- `mcaa.Mcaa` on 1 and on 2 threads gives the same checkpoint bytes; a run saved, loaded and
  stepped equals the run stepped on (resume).
- The trained bundle, its policies reading every memory feature, acts agent by agent
  (`TeamBundle.act`, as the ROS agent node does) through the PettingZoo environment with the
  very actions of `mcaa simulate --bundle --dump`, and so does its batch controller.
Prints one JSON line of what was compared.
"""

import json
import os
import subprocess
import sys

import numpy as np

import mcaa
import mcaa.env

binary, work, config_path = sys.argv[1], sys.argv[2], sys.argv[3]
os.makedirs(work, exist_ok=True)
# The suite's tiny training config (tests/cli/train.rs), its last table [ppo], and every
# memory feature on top.
config = open(config_path).read() + (
    '\nmemory = ["clock", "last-action", "previous-sensors", "trail", "locate", "reach", "served"]\n'
)

# Threads change nothing; a checkpoint resumed goes on as the run would have.
one = mcaa.Mcaa("loose", config, seed=3, threads=1)
two = mcaa.Mcaa("loose", config, seed=3, threads=2)
m1, m2 = one.step(), two.step()
assert m1["iteration"] == 1 and abs(sum(one.mu) - 1.0) < 1e-12, m1
assert one.checkpoint_bytes(wall_clock=False) == two.checkpoint_bytes(wall_clock=False), "1 and 2 threads differ"
path = os.path.join(work, "checkpoint.json")
one.save_checkpoint(path)
resumed = mcaa.Mcaa.load_checkpoint(path, threads=2)
assert resumed.iteration == 1
one.step()
resumed.step()
assert one.checkpoint_bytes(wall_clock=False) == resumed.checkpoint_bytes(wall_clock=False), "the resumed run differs"
assert len(one.history) == 2

bundle = one.best_bundle()
# The run's memory, and the exported rovers land their moves (`mainland.export_land`).
assert bundle.memory("rover") == [
    "clock", "last-action", "previous-sensors", "trail", "locate", "reach", "served", "land"
]
bundle_path = os.path.join(work, "team.safetensors")
bundle.save(bundle_path)
seed = 5000003
dump = os.path.join(work, "dump.jsonl")
subprocess.run(
    [binary, "simulate", "--scenario", "loose", "--bundle", bundle_path, "--episodes", "1",
     "--seed", str(seed), "--dump", dump, "--json"],
    check=True, stdout=subprocess.DEVNULL,
)
lines = [json.loads(x) for x in open(dump)]
loaded = mcaa.TeamBundle.load(bundle_path)
assert loaded.to_bytes() == bundle.to_bytes()

# Agent by agent, through PettingZoo.
env = mcaa.env.parallel_env("loose", team=loaded.team)
ids = env.possible_agents
obs, _ = env.reset(seed=seed)
t = 0
compared = 0
while env.agents:
    actions = loaded.act({a: obs[a] for a in env.agents}, t)
    t += 1
    for a, act in actions.items():
        want = np.array(lines[t]["actions"][ids.index(a)], np.float32)
        assert np.array_equal(act, want), f"state {t}, {a}: {act} != simulate's {want}"
        compared += 1
    obs, rewards, terms, truncs, infos = env.step(actions)
    state = {k: v for k, v in lines[t].items() if k not in ("actions", "reward", "credit")}
    assert json.loads(env.state_json()) == state, f"state {t} differs"

# The whole batch at once, by the bundle's controller.
batch = mcaa.Batch("loose", 1, team=loaded.team)
batch.reset([seed])
control = loaded.controller(batch)
t = 0
while not batch.done:
    control.act(batch)
    batch.step()
    t += 1
    assert json.loads(batch.state_json(0)) == {
        k: v for k, v in lines[t].items() if k not in ("actions", "reward", "credit")
    }, f"controller: state {t} differs"

# Refusals name what is wrong.
try:
    loaded.act({"rover_99": obs.get("rover_0", np.zeros(27, np.float32))}, 0)
    raise AssertionError("an unknown slot was accepted")
except KeyError as e:
    assert "rover_99" in str(e)
try:
    loaded.act({"rover_0": np.zeros(5, np.float32)}, 0)
    raise AssertionError("a short observation was accepted")
except ValueError as e:
    assert "rover_0" in str(e)
print(json.dumps({"actions_compared": compared, "states": t + 1, "fitness": lines[-1] and m1["best_team_fitness"]}))
