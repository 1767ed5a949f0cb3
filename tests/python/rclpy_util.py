"""What the rclpy test scripts share: the interface's QoS, /rosout's, and a service call that
survives discovery."""

import time

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

# The interface's QoS on every topic: reliable, volatile, keep-last 10.
QOS = QoSProfile(reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.VOLATILE,
                 history=HistoryPolicy.KEEP_LAST, depth=10)

# /rosout as rcl offers it: reliable and transient local, so that a node's log from before the
# probe matched still arrives.
ROSOUT_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


def call(node, client, request, limit=20.0):
    """One call, resent while unanswered (a request before the match can be lost)."""
    deadline = time.monotonic() + limit
    while time.monotonic() < deadline:
        if not client.wait_for_service(timeout_sec=1.0):
            continue
        future = client.call_async(request)
        rclpy.spin_until_future_complete(node, future, timeout_sec=2.0)
        if future.done():
            return future.result()
    raise SystemExit(f"no answer from {client.srv_name}")
