"""Batched stepping from Python against the same simulator stepped natively, side by side.

    python python/bench/step.py [--episodes 256] [--scenario loose] [--seconds 5]

Beside them, when `vmas` (and torch) import, VMAS on CPU stepping its `discovery` scenario (agents
that find targets, the nearest of its scenarios to this domain) with 20 agents and 24 targets,
random actions, the same batch sizes, in the same process.

Native: `Script("random").play(batch)`, acting and stepping in Rust with no Python between
steps. Python: a loop that writes numpy random actions into the batch's action views and calls
`step()`, as a Python learner would. Both over the same batch size and team (loose: 10 rovers,
6 drones, 4 comms, as `cargo bench -p env_sim --bench step`). Prints agent-steps per second and
their ratio; `--json` prints one JSON line.
"""

import argparse
import json
import time

import numpy as np

import mcaa


def native(batch, seconds):
    team = mcaa.Script("random", seed=1)
    agent_steps, start, seed = 0, time.perf_counter(), 0
    agents = sum(batch.team) * batch.episodes
    while time.perf_counter() - start < seconds:
        batch.reset([seed + e for e in range(batch.episodes)])
        team.reset(batch)
        agent_steps += team.play(batch) * agents
        seed += batch.episodes
    return agent_steps / (time.perf_counter() - start)


def python_loop(env, seconds):
    rng = np.random.default_rng(1)
    bounds = {s: [np.array(b, np.float32) for b in env.batch.action_bounds(s)] for s in env.species}
    agents = sum(env.team.values()) * env.num_envs
    agent_steps, start, seed = 0, time.perf_counter(), 0
    while time.perf_counter() - start < seconds:
        env.reset(seed=seed)
        seed += env.num_envs
        while not env.done:
            for s in env.species:
                a = env.actions[s]
                rng.random(out=a, dtype=np.float32)
                low, high = bounds[s]
                a *= high - low
                a += low
            env.step()
            agent_steps += agents
    return agent_steps / (time.perf_counter() - start)


def vmas_loop(n, seconds):
    import torch
    import vmas

    torch.set_num_threads(1)
    env = vmas.make_env(
        "discovery", num_envs=n, device="cpu", continuous_actions=True, seed=0,
        n_agents=20, n_targets=24, max_steps=60,
    )
    agents = len(env.agents)
    agent_steps, start = 0, time.perf_counter()
    env.reset()
    steps = 0
    while time.perf_counter() - start < seconds:
        actions = [torch.rand(n, env.get_agent_action_size(a)) * 2 - 1 for a in env.agents]
        env.step(actions)
        steps += 1
        agent_steps += agents * n
        if steps % 60 == 0:
            env.reset()
    return agent_steps / (time.perf_counter() - start)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="loose")
    p.add_argument("--episodes", type=int, nargs="+", default=[32, 256])
    p.add_argument("--seconds", type=float, default=5.0)
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    team = (10, 6, 4) if a.scenario == "loose" else None
    rows = []
    for n in a.episodes:
        env = mcaa.VecEnv(a.scenario, n, team=team)
        nat = native(mcaa.Batch(a.scenario, n, team=team), a.seconds)
        py = python_loop(env, a.seconds)
        row = {"scenario": a.scenario, "episodes": n, "native": nat, "python": py, "ratio": py / nat}
        try:
            row["vmas"] = vmas_loop(n, a.seconds)
        except ImportError:
            pass
        rows.append(row)
    if a.json:
        print(json.dumps(rows))
        return
    vmas = all("vmas" in r for r in rows)
    print("| episodes | native agent-steps/s | Python loop agent-steps/s | ratio |" + (" VMAS (CPU, 1 thread) | Python loop / VMAS |" if vmas else ""))
    print("|---|---|---|---|" + ("---|---|" if vmas else ""))
    for r in rows:
        line = f"| {r['episodes']} | {r['native'] / 1e6:.2f} M | {r['python'] / 1e6:.2f} M | {r['ratio']:.2f} |"
        if vmas:
            line += f" {r['vmas'] / 1e6:.3f} M | {r['python'] / r['vmas']:.1f} |"
        print(line)


if __name__ == "__main__":
    main()
