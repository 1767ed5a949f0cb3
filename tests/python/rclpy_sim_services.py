"""A real ROS 2 Jazzy client (rclpy on Fast DDS, mcaa_msgs built with rosidl) calls the services
of `mcaa sim --serve` while a team plays: start_episode on seed 7, a second start (refused: one
runs), stop_episode once STOP_AT states of it have gone by, stop again (refused: none runs),
reset_episode with seed 9 (starts it), then stop it too. Prints one JSON object.

    python rclpy_sim_services.py STOP_AT
"""

import json
import sys
import time

import rclpy
from rclpy_util import QOS, ROSOUT_QOS, call  # noqa: F401 (the scripts share them)
from mcaa_msgs.msg import EnvState
from mcaa_msgs.srv import StartEpisode, StopEpisode

def plain(r):
    return {k: getattr(r, k) for k in r.get_fields_and_field_types()}


def main():
    stop_at = int(sys.argv[1])
    rclpy.init()
    node = rclpy.create_node("rclpy_sim_probe")
    states = []
    node.create_subscription(EnvState, "/env/state",
                             lambda m: states.append([m.episode, m.step]), QOS)
    start = node.create_client(StartEpisode, "/mcaa_sim/start_episode")
    reset = node.create_client(StartEpisode, "/mcaa_sim/reset_episode")
    stop = node.create_client(StopEpisode, "/mcaa_sim/stop_episode")
    seen = {}

    def until(pred, limit=60.0):
        deadline = time.monotonic() + limit
        while not pred() and time.monotonic() < deadline:
            rclpy.spin_once(node, timeout_sec=0.01)

    seen["start"] = plain(call(node, start, StartEpisode.Request(seed=7, use_seed=True)))
    seen["start_again"] = plain(call(node, start, StartEpisode.Request(seed=8, use_seed=True)))
    until(lambda: sum(1 for e, _ in states if e == 0) >= stop_at)
    seen["stop"] = plain(call(node, stop, StopEpisode.Request()))
    # Idle longer than the agents' idle timeout: the serving simulator's sign of life keeps them.
    time.sleep(3.0)
    seen["stop_again"] = plain(call(node, stop, StopEpisode.Request()))
    seen["reset"] = plain(call(node, reset, StartEpisode.Request(seed=9, use_seed=True)))
    until(lambda: sum(1 for e, _ in states if e == 1) >= stop_at)
    seen["stop_reset"] = plain(call(node, stop, StopEpisode.Request()))
    end = time.monotonic() + 0.5
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    seen["states"] = states
    print(json.dumps(seen), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
