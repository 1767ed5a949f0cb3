"""MCAA's work on a Ray cluster.

An ecological step's islands candidates (PPO and their evaluation rollouts) and the mainland's
team evaluations leave the driver as pure work items: each carries its seeds, and what a batch
of items shares (the scenario's stage, the config, the islands' partner team, the pool of
policies the teams draw from) travels once, as the batch's context, put in Ray's object store
and addressed by its hash. Every item is a Ray task that calls the Rust code
(`mcaa._mcaa.run_work`); results come back in item order, so a run is the same bit for bit for
any number of workers or nodes, and equal to the threaded run. A task whose worker dies is run
again by Ray (`max_retries`), with the same result, since nothing else feeds it.

    import mcaa, mcaa.ray
    mcaa.ray.init_local(num_cpus=2)                  # or ray.init(address=...) on a cluster
    run = mcaa.Mcaa("loose", None, seed=0)
    ex = mcaa.ray.RayExecutor()
    for _ in range(10):
        run.step(executor=ex)

Network: `init_local` starts Ray on 127.0.0.1 with its usage reporting and dashboard off
(docs/SCALE.md lists what a Ray node listens on and how a cluster user closes it).
"""

from __future__ import annotations

import hashlib
import os

import ray

from . import _mcaa


def init_local(num_cpus: int | None = None, **kwargs):
    """Ray on this machine alone: loopback only, no usage reporting, no dashboard."""
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    return ray.init(
        num_cpus=num_cpus,
        _node_ip_address="127.0.0.1",
        include_dashboard=False,
        **kwargs,
    )


@ray.remote(max_retries=3)
def _run_item(version: str, context: bytes, item: bytes) -> bytes:
    # A worker of another mcaa refuses the work by name (as the Rust side refuses a context).
    if version != _mcaa.work_version():
        raise RuntimeError(
            f"this worker runs mcaa work {_mcaa.work_version()}, the driver {version}: "
            "install one mcaa version on every node"
        )
    fault = os.environ.get("MCAA_RAY_FAULT")
    if fault:
        _fault(fault)
    return _mcaa.run_work(context, item)


def _fault(spec: str):
    """Test hook, `kill-once:PATH`: the first task to claim PATH kills its own worker process
    mid-item, as a machine lost mid-step would, so that Ray runs the item again elsewhere."""
    kind, _, path = spec.partition(":")
    if kind != "kill-once" or not path:
        raise RuntimeError(f"MCAA_RAY_FAULT={spec!r}: expected kill-once:PATH")
    try:
        fd = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
    except FileExistsError:
        return
    os.write(fd, str(os.getpid()).encode())
    os.close(fd)
    os._exit(1)


class RayExecutor:
    """Runs a step's work items as Ray tasks, results in item order.

    `parallelism` is how finely the mainland's evaluations are sliced (no result depends on
    it); by default the cluster's CPUs.
    """

    def __init__(self, parallelism: int | None = None):
        if not ray.is_initialized():
            raise RuntimeError("start Ray first: mcaa.ray.init_local(), or ray.init(address=...)")
        self.parallelism = int(parallelism or ray.cluster_resources().get("CPU", 1))
        self._context_hash = None
        self._context_ref = None
        self.bytes_sent = 0
        self.bytes_received = 0
        self.items = 0

    def run(self, context: bytes, items: list[bytes]) -> list[bytes]:
        digest = hashlib.sha256(context).hexdigest()
        if digest != self._context_hash:
            # Once per batch of work: every item reads the context from the object store.
            self._context_ref = ray.put(context)
            self._context_hash = digest
            self.bytes_sent += len(context)
        version = _mcaa.work_version()
        refs = [_run_item.remote(version, self._context_ref, item) for item in items]
        results = ray.get(refs)
        self.items += len(items)
        self.bytes_sent += sum(len(i) for i in items)
        self.bytes_received += sum(len(r) for r in results)
        return results
