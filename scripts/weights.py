#!/usr/bin/env python3
"""How large a team bundle's networks are: per species, the root mean square of each layer's
weights and the mean log std, averaged over the bundle's distinct policies.

    python3 scripts/weights.py runs/loose-s0/team.safetensors [more.safetensors ...]

A new network's action head starts near 0.003 and PPO alone keeps it near 0.05; weights near
0.4 in every layer are the mutation's noise added up along a lineage (docs/RESULTS.md, *What
the weights say*). Reads the safetensors file directly (an 8-byte header length, a JSON header,
little-endian f32 data): only the standard library.
"""

import json
import math
import struct
import sys
from array import array


def load(path):
    """The bundle's metadata (`mcaa.bundle`) and its tensors by name, as flat f32 arrays."""
    with open(path, "rb") as f:
        raw = f.read()
    (n,) = struct.unpack("<Q", raw[:8])
    header = json.loads(raw[8 : 8 + n])
    meta = header.pop("__metadata__", {})
    tensors = {}
    for name, info in header.items():
        if info["dtype"] != "F32":
            raise SystemExit(f"{path}: tensor {name} is {info['dtype']}, not F32")
        start, end = info["data_offsets"]
        values = array("f")
        values.frombytes(raw[8 + n + start : 8 + n + end])
        if sys.byteorder != "little":
            values.byteswap()
        tensors[name] = values
    if "mcaa.bundle" not in meta:
        raise SystemExit(f"{path}: no mcaa.bundle metadata (not a team bundle)")
    return json.loads(meta["mcaa.bundle"]), tensors


def rms(values):
    return math.sqrt(sum(x * x for x in values) / len(values)) if values else 0.0


def main(paths):
    if not paths:
        raise SystemExit(__doc__)
    for path in paths:
        bundle, tensors = load(path)
        rows = {}
        seen = set()
        for i, policy in enumerate(bundle["policies"]):
            layers = len(policy["hidden"]) + 1
            weights = [tensors[f"policy.{i}.actor.{l}.weight"] for l in range(layers)]
            log_std = tensors[f"policy.{i}.log_std"]
            key = tuple(w.tobytes() for w in weights) + (log_std.tobytes(),)
            if key in seen:
                continue
            seen.add(key)
            row = [rms(w) for w in weights] + [sum(log_std) / len(log_std)]
            rows.setdefault(policy["species"], []).append(row)
        print(path)
        for species, policies in rows.items():
            n = len(policies)
            mean = [sum(p[j] for p in policies) / n for j in range(len(policies[0]))]
            layers = " ".join(f"{x:.3f}" for x in mean[:-1])
            print(f"  {species:6} {n:2} distinct: layer rms {layers}, mean log std {mean[-1]:.2f}")


if __name__ == "__main__":
    main(sys.argv[1:])
