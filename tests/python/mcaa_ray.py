"""The learner's work on Ray, against the threaded run.

Usage: mcaa_ray.py WORKDIR CONFIG

A 2-step training run on threads is the reference. The same run with its work items on Ray must
give the same checkpoint bit for bit (`checkpoint_bytes(wall_clock=False)`): 1 worker; 2 and 3
workers; a fake two-node cluster on loopback (`ray.cluster_utils.Cluster`); and 2 workers one
of which is killed in the middle of an item (`MCAA_RAY_FAULT`), whose item Ray runs again.
Every Ray start pins 127.0.0.1, with usage reporting and the dashboard off. Prints one JSON line:
the listening sockets Ray opened, and the bytes a step moved.
"""

import json
import os
import re
import subprocess
import sys
import time

os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
# Ray turns a loopback address given to ray.init(address=...) into this host's network address
# (resolve_ip_for_localhost) unless told that this is no multi-host cluster; read on import.
os.environ["RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER"] = "0"

import ray  # noqa: E402
from ray.cluster_utils import Cluster  # noqa: E402

import mcaa  # noqa: E402
import mcaa.ray  # noqa: E402

work = sys.argv[1]
os.makedirs(work, exist_ok=True)
CONFIG = open(sys.argv[2]).read()  # the suite's tiny training config (tests/cli/train.rs)
STEPS = 2


def listening():
    """Listening TCP and UDP sockets on this machine: (local address, process) pairs."""
    out = subprocess.run(["ss", "-ltunpH"], capture_output=True, text=True, check=True).stdout
    found = set()
    for line in out.splitlines():
        cols = line.split()
        if len(cols) < 5:
            continue
        proc = re.search(r'users:\(\("([^"]+)"', line)
        found.add((cols[0], cols[4], proc.group(1) if proc else "?"))
    return found


def threaded():
    run = mcaa.Mcaa("loose", CONFIG, seed=4, threads=2)
    for _ in range(STEPS):
        run.step()
    return run.checkpoint_bytes(wall_clock=False)


def on_ray(parallelism):
    run = mcaa.Mcaa("loose", CONFIG, seed=4, threads=1)
    ex = mcaa.ray.RayExecutor(parallelism=parallelism)
    for _ in range(STEPS):
        run.step(executor=ex)
    return run.checkpoint_bytes(wall_clock=False), ex


reference = threaded()
report = {}

before = listening()
mcaa.ray.init_local(num_cpus=1)
got, ex = on_ray(1)
assert got == reference, "Ray, 1 worker: the checkpoint differs from the threaded run's"
opened = sorted(listening() - before)
report["ray_listening"] = [{"proto": p, "address": a, "process": n} for p, a, n in opened]
report["bytes_per_step"] = (ex.bytes_sent + ex.bytes_received) / STEPS
report["items_per_step"] = ex.items / STEPS
ray.shutdown()

for workers in (2, 3):
    mcaa.ray.init_local(num_cpus=workers)
    got, _ = on_ray(workers)
    assert got == reference, f"Ray, {workers} workers: the checkpoint differs"
    ray.shutdown()

# Two nodes, each its own raylet and object store, on loopback.
cluster = Cluster(
    initialize_head=True,
    head_node_args={"num_cpus": 1, "node_ip_address": "127.0.0.1", "include_dashboard": False},
)
cluster.add_node(num_cpus=1, node_ip_address="127.0.0.1")
ray.init(address=cluster.address, _node_ip_address="127.0.0.1")
cluster.wait_for_nodes()
assert len([n for n in ray.nodes() if n["Alive"]]) == 2
got, _ = on_ray(2)
assert got == reference, "Ray, two nodes: the checkpoint differs"
ray.shutdown()
cluster.shutdown()

# A worker killed mid-item: Ray runs the item again, and the run is the same.
marker = os.path.join(work, f"killed-{os.getpid()}")
os.environ["MCAA_RAY_FAULT"] = f"kill-once:{marker}"
mcaa.ray.init_local(num_cpus=2)
got, _ = on_ray(2)
ray.shutdown()
del os.environ["MCAA_RAY_FAULT"]
assert os.path.exists(marker), "no worker was killed"
assert got == reference, "Ray, a worker killed: the checkpoint differs"
report["killed_worker_pid"] = int(open(marker).read())
print(json.dumps(report))
