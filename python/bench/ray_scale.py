"""An ecological step on Ray workers against the threaded step, side by side, and the bytes a
step moves.

    python python/bench/ray_scale.py [--scenario loose] [--steps 3] [--workers 1 2] [--config F]

Each row is the same run (seed 0) from scratch: `--steps` ecological steps on one thread, then
on Ray with each worker count (a local Ray on 127.0.0.1, usage reporting and dashboard off).
Prints seconds per step, the ratio to 1 worker, the items and bytes (context, items and
results) a step moves, and checks that every row's checkpoint is the same.
"""

import argparse
import json
import os
import time

os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")

import ray  # noqa: E402

import mcaa  # noqa: E402
import mcaa.ray  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--scenario", default="loose")
    p.add_argument("--steps", type=int, default=3)
    p.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    p.add_argument("--config", default=None)
    p.add_argument("--json", action="store_true")
    a = p.parse_args()
    rows = []
    run = mcaa.Mcaa(a.scenario, a.config, seed=0, threads=1)
    t = time.perf_counter()
    for _ in range(a.steps):
        run.step()
    rows.append({"executor": "threads, 1", "seconds_per_step": (time.perf_counter() - t) / a.steps})
    reference = run.checkpoint_bytes(wall_clock=False)
    for w in a.workers:
        mcaa.ray.init_local(num_cpus=w)
        run = mcaa.Mcaa(a.scenario, a.config, seed=0, threads=1)
        ex = mcaa.ray.RayExecutor(parallelism=w)
        t = time.perf_counter()
        for _ in range(a.steps):
            run.step(executor=ex)
        seconds = (time.perf_counter() - t) / a.steps
        same = run.checkpoint_bytes(wall_clock=False) == reference
        ray.shutdown()
        rows.append({
            "executor": f"Ray, {w} worker{'s' if w > 1 else ''}",
            "seconds_per_step": seconds,
            "items_per_step": ex.items / a.steps,
            "mb_per_step": (ex.bytes_sent + ex.bytes_received) / a.steps / 1e6,
            "mb_sent_per_step": ex.bytes_sent / a.steps / 1e6,
            "same_checkpoint": same,
        })
    one = next(r for r in rows if r["executor"] == "Ray, 1 worker")["seconds_per_step"] if 1 in a.workers else None
    if a.json:
        print(json.dumps(rows))
        return
    print("| executor | s / step | speed-up on Ray, 1 worker | items / step | MB / step (sent) | same checkpoint |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        up = f"{one / r['seconds_per_step']:.2f}" if one and r["executor"].startswith("Ray") else "-"
        print(
            f"| {r['executor']} | {r['seconds_per_step']:.2f} | {up} | {r.get('items_per_step', '-')} | "
            f"{r.get('mb_per_step', 0):.1f} ({r.get('mb_sent_per_step', 0):.1f}) | {r.get('same_checkpoint', '-')} |"
        )


if __name__ == "__main__":
    main()
