"""A random-team episode through the PettingZoo environment, against `mcaa simulate --dump`.

Usage: mcaa_random_episode.py SCENARIO STAGE SEED DUMP.jsonl

Plays one episode of `mcaa.env.parallel_env(SCENARIO, stage=STAGE)` on SEED with the built-in
random team (`mcaa.Script("random", SEED)`, as `simulate --policy random --seed SEED` seeds it),
its actions passed through `env.step` as a PettingZoo user passes them, and holds every state,
reward and action equal to the dump's line. Prints one JSON line: states compared, agents
terminated, the team fitness.
"""

import json
import sys

import numpy as np

import mcaa
import mcaa.env

scenario, stage, seed, dump = sys.argv[1], int(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
lines = [json.loads(x) for x in open(dump)]
env = mcaa.env.parallel_env(scenario, stage=stage)
team = mcaa.Script("random", seed)
obs, infos = env.reset(seed=seed)
team.reset(env.batch)
ids = env.possible_agents


def state_of(line):
    return {k: v for k, v in line.items() if k not in ("actions", "reward", "credit")}


def check(t, rewards=None, actions=None):
    mine = json.loads(env.state_json())
    theirs = state_of(lines[t])
    assert mine == theirs, f"state {t} differs:\n{json.dumps(mine)[:600]}\n{json.dumps(theirs)[:600]}"
    if rewards is not None:
        for a, r in rewards.items():
            # The dump writes f32 rewards as JSON numbers; both sides are the same f32.
            want = lines[t]["reward"][ids.index(a)]
            assert np.float32(r) == np.float32(want), f"state {t}, {a}: reward {r} != {want}"
    if actions is not None:
        for a, act in actions.items():
            want = np.array(lines[t]["actions"][ids.index(a)], np.float32)
            assert np.array_equal(act, want), f"state {t}, {a}: action {act} != {want}"


check(0)
t = 0
terminated = 0
while env.agents:
    team.act(env.batch)
    # The script wrote into the batch's action buffers; a PettingZoo user hands them in.
    actions = {}
    for a in env.agents:
        s, i = a.rsplit("_", 1)
        actions[a] = env.batch.actions(s)[0, int(i)].copy()
    obs, rewards, terms, truncs, infos = env.step(actions)
    t += 1
    check(t, rewards, actions)
    terminated += sum(terms.values())
assert t == len(lines) - 1, f"{t} steps played, the dump holds {len(lines) - 1}"
print(json.dumps({"states": t + 1, "terminated": terminated, "team_fitness": env.score()["team_fitness"]}))
