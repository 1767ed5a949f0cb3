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

A whole `mcaa experiment` runs on the cluster too, a Ray task a shard of its runs
(`mcaa.ray.experiment(["loose", "--seeds", "3", "--minutes", "15", "--out", "runs/exp"])`): the
same summary, byte for byte, as the command run in one process.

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


# This worker's copies of the policies it was sent, by content hash: a policy a later
# generation's pool holds again is not fetched again.
_POLICIES: dict[str, bytes] = {}


def _pool(pool: list) -> list[bytes]:
    """The pool's policies from (hash, object ref) pairs: those this worker lacks fetched from
    the object store, the rest from its own copies."""
    missing = [(h, r) for h, r in pool if h not in _POLICIES]
    if missing:
        for (h, _), data in zip(missing, ray.get([r for _, r in missing])):
            _POLICIES[h] = data
    policies = [_POLICIES[h] for h, _ in pool]
    # Kept: this pool's, and not many more (a pool changes a little each generation).
    if len(_POLICIES) > 2 * len(pool) + 64:
        keep = {h for h, _ in pool}
        for h in [h for h in _POLICIES if h not in keep]:
            del _POLICIES[h]
    return policies


@ray.remote(max_retries=3)
def _run_item(version: str, context: bytes, item: bytes, pool: list | None = None) -> bytes:
    # A worker of another mcaa refuses the work by name (as the Rust side refuses a context).
    if version != _mcaa.work_version():
        raise RuntimeError(
            f"this worker runs mcaa work {_mcaa.work_version()}, the driver {version}: "
            "install one mcaa version on every node"
        )
    fault = os.environ.get("MCAA_RAY_FAULT")
    if fault:
        _fault(fault)
    return _mcaa.run_work(context, item, None if pool is None else _pool(pool))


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
    it); by default the cluster's CPUs. The policies of a generation's pool go to the object
    store each by itself, addressed by its content's hash, once for as long as some pool holds
    it: most of a generation's pool is the last one's, and a validated team's policies are in
    it too. `bytes_sent` counts what went in.
    """

    # The learner sends contexts without their pool, and the pool's policies apart.
    takes_pool = True

    def __init__(self, parallelism: int | None = None):
        if not ray.is_initialized():
            raise RuntimeError("start Ray first: mcaa.ray.init_local(), or ray.init(address=...)")
        self.parallelism = int(parallelism or ray.cluster_resources().get("CPU", 1))
        self._context_hash = None
        self._context_ref = None
        self._policies = {}  # content hash -> object ref, the policies in the object store
        self.bytes_sent = 0
        self.bytes_received = 0
        self.items = 0

    def run(self, context: bytes, items: list[bytes], pool: list[bytes] | None = None):
        digest = hashlib.sha256(context).hexdigest()
        if digest != self._context_hash:
            # Once per batch of work: every item reads the context from the object store.
            self._context_ref = ray.put(context)
            self._context_hash = digest
            self.bytes_sent += len(context)
        pooled = None
        if pool:
            live = {}
            pooled = []
            for policy in pool:
                h = hashlib.sha256(policy).hexdigest()
                ref = live.get(h) or self._policies.get(h)
                if ref is None:
                    ref = ray.put(policy)
                    self.bytes_sent += len(policy)
                live[h] = ref
                pooled.append((h, ref))
            # The newest last; the oldest leave the store with their last reference once the
            # store holds a few pools' worth (a validated team's policies are the last
            # generation's, and the next step's generations keep most of them).
            for h, ref in live.items():
                self._policies.pop(h, None)
                self._policies[h] = ref
            while len(self._policies) > 4 * max(len(live), 64):
                self._policies.pop(next(iter(self._policies)))
        version = _mcaa.work_version()
        refs = [_run_item.remote(version, self._context_ref, item, pooled) for item in items]
        results = ray.get(refs)
        self.items += len(items)
        self.bytes_sent += sum(len(i) for i in items)
        self.bytes_received += sum(len(r) for r in results)
        return results


# ---- whole experiments: one Ray task a shard ----------------------------------------------

# `mcaa experiment --methods`'s default, in its order; merl-mu reads the mcaa runs' composition.
_ALL_METHODS = ["mcaa", "paper", "merl", "merl-mu", "malthusian", "icm"]


def _flag(args: list[str], name: str) -> str | None:
    """The value of `name` in `args` (`--name V` or `--name=V`), the last one given."""
    value = None
    for k, a in enumerate(args):
        if a == name and k + 1 < len(args):
            value = args[k + 1]
        elif a.startswith(name + "="):
            value = a[len(name) + 1 :]
    return value


def _with_flag(args: list[str], name: str, value: str) -> list[str]:
    """`args` with every `name` taken out and `name value` put at the end."""
    kept, skip = [], False
    for a in args:
        if skip:
            skip = False
        elif a == name:
            skip = True
        elif not a.startswith(name + "="):
            kept.append(a)
    return kept + [name, value]


def _read_tree(root: str) -> dict[str, bytes]:
    files = {}
    for d, _, names in os.walk(root):
        for n in names:
            p = os.path.join(d, n)
            with open(p, "rb") as f:
                files[os.path.relpath(p, root)] = f.read()
    return files


def _write_tree(root: str, files: dict[str, bytes]):
    for rel, data in files.items():
        p = os.path.join(root, rel)
        os.makedirs(os.path.dirname(p), exist_ok=True)
        # Written beside, then renamed: a reader of the tree never sees half a file.
        tmp = p + ".part"
        with open(tmp, "wb") as f:
            f.write(data)
        os.replace(tmp, p)


@ray.remote(max_retries=3)
def _run_shard(version: str, args: list[str], shard: str, given: dict, config: bytes | None):
    # A worker of another mcaa refuses the shard by name.
    if version != _mcaa.work_version():
        raise RuntimeError(
            f"this worker runs mcaa work {_mcaa.work_version()}, the driver {version}: "
            "install one mcaa version on every node"
        )
    import tempfile

    with tempfile.TemporaryDirectory(prefix="mcaa-shard-") as scratch:
        out = os.path.join(scratch, "out")
        _write_tree(out, given)
        args = _with_flag(args, "--out", out)
        if config is not None:
            path = os.path.join(scratch, "config.toml")
            with open(path, "wb") as f:
                f.write(config)
            args = _with_flag(args, "--config", path)
        _mcaa.experiment(args + ["--shard", shard])
        # Only what this shard wrote or changed goes back.
        return {k: v for k, v in _read_tree(out).items() if given.get(k) != v}


def experiment(args: list[str], shards: int | None = None) -> str:
    """Runs `mcaa experiment ARGS` on the Ray cluster and returns the summary's path.

    The runs are dealt to `shards` Ray tasks (`--shard i/N`; by default as many as the cluster
    has CPUs). Each task runs on a scratch directory of its worker's, seeded with what `--out`
    already holds (so finished runs are kept and cut ones resumed, as the command does), and
    sends back the files it wrote; the driver puts them in `--out`. merl-mu, which trains on the
    composition the mcaa runs learnt, goes out once they are all back. Then `--merge` writes the
    tables, curves and figures here: the same, byte for byte, as the experiment run in one
    process (the runs are the same runs, each a pure function of its seed). A task whose worker
    dies is run again by Ray from the same inputs. `--config` is read here and sent along, so no
    node needs the driver's files.
    """
    args = [str(a) for a in args]
    out = _flag(args, "--out")
    if out is None:
        raise ValueError("experiment: give --out DIR, where the runs and the summary go")
    n = int(shards or ray.cluster_resources().get("CPU", 1))
    if n < 1:
        raise ValueError(f"experiment: shards must be at least 1, not {n}")
    config_path = _flag(args, "--config")
    config = None
    if config_path is not None:
        with open(config_path, "rb") as f:
            config = f.read()
    methods = (_flag(args, "--methods") or ",".join(_ALL_METHODS)).split(",")
    if "merl-mu" in methods and "mcaa" not in methods:
        raise ValueError("--methods: merl-mu runs with the composition mcaa learns; add mcaa")
    # merl-mu's shards go out once every mcaa run is back (the mcaa runs, finished, are kept).
    phases = [[m for m in methods if m != "merl-mu"]]
    if "merl-mu" in methods:
        phases.append(["mcaa", "merl-mu"])
    version = _mcaa.work_version()
    for phase in phases:
        if not phase:
            continue
        given = _read_tree(out) if os.path.isdir(out) else {}
        given_ref = ray.put(given)
        phase_args = _with_flag(args, "--methods", ",".join(phase))
        refs = [
            _run_shard.remote(version, phase_args, f"{i}/{n}", given_ref, config)
            for i in range(n)
        ]
        for files in ray.get(refs):
            _write_tree(out, files)
    _mcaa.experiment(args + ["--merge"])
    return os.path.join(out, "summary.md")
