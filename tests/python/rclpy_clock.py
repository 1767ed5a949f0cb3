"""rclpy on Fast DDS watching /clock (and /env/markers, as RViz would, which makes it a watcher
the simulator can wait for, subscribed once the /clock writer is found): prints "ready" once
subscribed to /clock, then, when the clock reaches
LAST seconds (or after LIMIT seconds), one JSON object: every clock seen, in seconds, with the
monotonic time it arrived.

    python rclpy_clock.py LAST LIMIT
"""

import json
import sys
import time

import rclpy
from rosgraph_msgs.msg import Clock
from visualization_msgs.msg import MarkerArray


def main():
    last, limit = float(sys.argv[1]), float(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("rclpy_clock_watcher")
    seen = []
    node.create_subscription(
        Clock, "/clock",
        lambda m: seen.append((m.clock.sec + 1e-9 * m.clock.nanosec, time.monotonic())), 100)
    print("ready", flush=True)
    deadline = time.monotonic() + limit
    # A watcher the simulator waits for only once this side has found its /clock writer (and
    # so matched it): from then on nothing it sends is dropped here.
    while time.monotonic() < deadline and node.count_publishers("/clock") == 0:
        rclpy.spin_once(node, timeout_sec=0.02)
    node.create_subscription(MarkerArray, "/env/markers", lambda m: None, 10)
    while time.monotonic() < deadline and not (seen and seen[-1][0] >= last):
        rclpy.spin_once(node, timeout_sec=0.05)
    print(json.dumps({"clock": [c for c, _ in seen], "at": [t for _, t in seen]}), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
