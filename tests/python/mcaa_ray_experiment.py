"""A whole `mcaa experiment` on Ray, a task a shard, against the command run in one process.

Usage: mcaa_ray_experiment.py OUT CONFIG SHARDS ARGS...

Runs `mcaa.ray.experiment(ARGS + ["--config", CONFIG, "--out", OUT], shards=SHARDS)` on a local
Ray (127.0.0.1, usage reporting and the dashboard off, two CPUs), so that each shard runs in a
worker's own scratch directory and only the files it wrote come back. Then checks that a worker
of another mcaa version refuses a shard and a work item by name. Prints one JSON line.
"""

import json
import os
import sys

os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"

import ray  # noqa: E402

import mcaa  # noqa: E402
import mcaa.ray  # noqa: E402

out, config, shards = sys.argv[1], sys.argv[2], int(sys.argv[3])
args = sys.argv[4:] + ["--config", config, "--out", out]

mcaa.ray.init_local(num_cpus=2)
try:
    summary = mcaa.ray.experiment(args, shards=shards)

    # A worker of another version refuses, naming both (the task bodies, run here).
    refusals = []
    for body, call in [
        (mcaa.ray._run_shard, lambda f: f("0.0.1+work0", args, "0/1", {}, None)),
        (mcaa.ray._run_item, lambda f: f("0.0.1+work0", b"", b"")),
    ]:
        try:
            call(body._function)
            refusals.append(None)
        except RuntimeError as e:
            refusals.append(str(e))
finally:
    ray.shutdown()

print(json.dumps({"summary": summary, "refusals": refusals, "version": mcaa._mcaa.work_version()}))
