"""rclpy on Fast DDS reading /env/state with the mcaa_msgs types built by rosidl: prints "ready"
once up, subscribes (with the interface's QoS) once it has found the /env/state writer, which
makes it a watcher the simulator can wait for, then, after COUNT states (or LIMIT seconds), one
JSON object: every state received, every field of EnvState, AgentState and PoiState.

    python rclpy_state.py COUNT LIMIT
"""

import json
import sys
import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from mcaa_msgs.msg import EnvState

# The interface's QoS (reliable, volatile), with a history deep enough for every state of the
# run: an unpaced run publishes faster than a loaded Python takes, and a keep-last-10 reader
# then drops the oldest states it has not taken yet.
QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=1000,
)

AGENT = ["agent_id", "species", "x", "y", "z", "radius", "energy", "settled", "active"]
POI = ["id", "timed", "low_power", "x", "y", "value", "coupling", "detected", "best_score"]


def decoded(m: EnvState) -> dict:
    # float32 fields come out as Python floats, widened exactly.
    return {
        "stamp": [m.header.stamp.sec, m.header.stamp.nanosec],
        "frame_id": m.header.frame_id,
        "episode": m.episode,
        "step": m.step,
        "agents": [{f: getattr(a, f) for f in AGENT} for a in m.agents],
        "pois": [{f: getattr(p, f) for f in POI} for p in m.pois],
        "team_fitness": m.team_fitness,
    }


def main():
    count, limit = int(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("rclpy_state_listener")
    seen = []
    print("ready", flush=True)
    deadline = time.monotonic() + limit
    # A watcher the simulator waits for only once this side has found its /env/state writer
    # (and so matched it): from then on nothing it sends is dropped here.
    while time.monotonic() < deadline and node.count_publishers("/env/state") == 0:
        rclpy.spin_once(node, timeout_sec=0.02)
    node.create_subscription(EnvState, "/env/state", seen.append, QOS)
    while time.monotonic() < deadline and len(seen) < count:
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"states": [decoded(m) for m in seen]}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
