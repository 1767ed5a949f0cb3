"""A ROS 2 peer outside mcaa: Cyclone DDS for Python, with the types built from msgs/msg/*.msg.

It watches /env/state (decoding every state), and drives one agent itself: it answers each of
that agent's observations with a fixed action. It prints a JSON summary on stdout:
{"states": [[episode, step, team_fitness, x, y], ...], "answered": N}.

    python peer.py MSG_DIR AGENT_ID EPISODES DX DY U

Domain from ROS_DOMAIN_ID; CYCLONEDDS_URI must pin it to loopback (the test sets it).
"""

import json
import os
import sys
import time

from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.idl import make_idl_struct
from cyclonedds.idl import types as t
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

PRIMITIVES = {
    "bool": bool, "uint8": t.uint8, "int8": t.int8, "uint16": t.uint16, "int16": t.int16,
    "uint32": t.uint32, "int32": t.int32, "uint64": t.uint64, "int64": t.int64,
    "float32": t.float32, "float64": t.float64, "string": str,
}

# The two standard types the mcaa messages use.
TYPES = {}
TYPES["builtin_interfaces/Time"] = make_idl_struct(
    "Time_", "builtin_interfaces::msg::dds_::Time_", {"sec": t.int32, "nanosec": t.uint32})
TYPES["std_msgs/Header"] = make_idl_struct(
    "Header_", "std_msgs::msg::dds_::Header_",
    {"stamp": TYPES["builtin_interfaces/Time"], "frame_id": str})


def fields_of(path):
    """(type, name) of each field of a .msg file; constants and comments skipped."""
    out = []
    for line in open(path):
        line = line.split("#")[0].strip()
        if not line:
            continue
        ty, rest = line.split(None, 1)
        if "=" in rest:
            continue
        out.append((ty, rest.split()[0]))
    return out


def resolve(ty, package):
    seq = ty.endswith("[]")
    base = ty[:-2] if seq else ty
    if base in PRIMITIVES:
        py = PRIMITIVES[base]
    else:
        if "/" not in base:
            base = f"{package}/{base}"
        py = TYPES[base]
    return t.sequence[py] if seq else py


def build(msg_dir):
    pending = {f[:-4]: fields_of(os.path.join(msg_dir, f))
               for f in sorted(os.listdir(msg_dir)) if f.endswith(".msg")}
    while pending:
        for name, fields in list(pending.items()):
            try:
                spec = {n: resolve(ty, "mcaa_msgs") for ty, n in fields}
            except KeyError:
                continue  # a dependency not built yet
            TYPES[f"mcaa_msgs/{name}"] = make_idl_struct(
                f"{name}_", f"mcaa_msgs::msg::dds_::{name}_", spec)
            del pending[name]


def main():
    msg_dir, agent_id, episodes = sys.argv[1], sys.argv[2], int(sys.argv[3])
    action = [float(v) for v in sys.argv[4:7]]
    build(msg_dir)
    qos = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)),
              Policy.Durability.Volatile, Policy.History.KeepLast(10))
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    EnvState = TYPES["mcaa_msgs/EnvState"]
    Obs = TYPES["mcaa_msgs/AgentObservation"]
    Act = TYPES["mcaa_msgs/AgentAction"]
    states = DataReader(dp, Topic(dp, "rt/env/state", EnvState, qos=qos), qos=qos)
    obs = DataReader(dp, Topic(dp, f"rt/{agent_id}/observation", Obs, qos=qos), qos=qos)
    act = DataWriter(dp, Topic(dp, f"rt/{agent_id}/action", Act, qos=qos), qos=qos)
    seen = {}
    answered = set()
    deadline = time.time() + 90
    want = episodes * 61
    while len(seen) < want and time.time() < deadline:
        busy = False
        for s in states.take(N=64):
            busy = True
            if not isinstance(s, EnvState):
                continue  # a writer gone (InvalidSample), not a state
            me = next(a for a in s.agents if a.agent_id == agent_id)
            seen[(s.episode, s.step)] = [s.episode, s.step, s.team_fitness, me.x, me.y,
                                         len(s.agents), len(s.pois)]
        for o in obs.take(N=64):
            busy = True
            if not isinstance(o, Obs) or o.done:
                continue
            act.write(Act(header=o.header, agent_id=agent_id, step=o.step, data=action))
            answered.add((o.header.stamp.sec, o.step))
        if not busy:
            time.sleep(0.0005)
    print(json.dumps({"states": [seen[k] for k in sorted(seen)], "answered": len(answered)}))


if __name__ == "__main__":
    main()
