#!/usr/bin/env python3
"""An rclpy node beside an mcaa team: it watches /env/state and drives one rover itself.

Run the team with that slot left out, then this node (in a ROS 2 Jazzy shell with mcaa_msgs
built, see docs/ROS.md):

    mcaa launch --scenario loose --bundle team.safetensors --external rover_0 --episodes 3
    python3 examples/rclpy_rover.py --ros-args -p agent_id:=rover_0

The rover follows a plain rule on its own observation: head for the quadrant where the POI
densities are highest, with the radius its energy affords. It answers every observation with the
same `step` (and stamp), as the lockstep requires; repeated observations of one step get the same
answer. The same exchange over Cyclone DDS, without rclpy, is what the test suite runs
(tests/python/peer.py).
"""

import math
import os
import pathlib

# Fast DDS (rclpy's default middleware) on loopback only, unless the user chose a profile: the
# repository's profile pins 127.0.0.1, no multicast. ROS_AUTOMATIC_DISCOVERY_RANGE stays unset
# for it: with it set, Fast DDS opens sockets on every interface.
os.environ.setdefault(
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    str(pathlib.Path(__file__).resolve().parent.parent / "ros" / "fastdds_loopback.xml"),
)

import rclpy  # noqa: E402 (after the profile is chosen)
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from mcaa_msgs.msg import AgentAction, AgentObservation, EnvState

# The interface's QoS on every topic: reliable, volatile, keep-last 10.
QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
)

# Quadrants NE, NW, SW, SE as unit headings; channels 3, 4, 5 of each are the POI densities.
HEADINGS = [(1, 1), (-1, 1), (-1, -1), (1, -1)]
CHANNELS = 6


class Rover(Node):
    def __init__(self) -> None:
        super().__init__("mcaa_rclpy_rover")
        self.agent_id = self.declare_parameter("agent_id", "rover_0").value
        self.pub = self.create_publisher(AgentAction, f"/{self.agent_id}/action", QOS)
        self.create_subscription(
            AgentObservation, f"/{self.agent_id}/observation", self.on_observation, QOS
        )
        self.create_subscription(EnvState, "/env/state", self.on_state, QOS)
        self.answered: dict[tuple[int, int, int], list[float]] = {}

    def on_state(self, msg: EnvState) -> None:
        if msg.step == 0:
            self.get_logger().info(f"episode {msg.episode} starts")
        if msg.step > 0 and msg.step % 20 == 0:
            captured = sum(p.best_score > 0 for p in msg.pois)
            self.get_logger().info(
                f"episode {msg.episode} step {msg.step}: team fitness {msg.team_fitness:.1f}, "
                f"{captured}/{len(msg.pois)} POIs captured"
            )

    def on_observation(self, obs: AgentObservation) -> None:
        if obs.done or len(obs.data) < 4 * CHANNELS + 1:
            return  # the last state expects no answer; a malformed one gets none
        key = (obs.header.stamp.sec, obs.header.stamp.nanosec, obs.step)
        if key not in self.answered:
            self.answered = {key: self.decide(list(obs.data))}
        action = AgentAction()
        action.header = obs.header
        action.agent_id = self.agent_id
        action.step = obs.step
        action.data = self.answered[key]
        self.pub.publish(action)

    def decide(self, data: list[float]) -> list[float]:
        poi = [sum(data[q * CHANNELS + c] for c in (3, 4, 5)) for q in range(4)]
        energy = data[4 * CHANNELS]
        q = max(range(4), key=lambda k: poi[k])
        if poi[q] <= 0.0:
            q = 0  # nothing sensed: sweep north-east
        dx, dy = HEADINGS[q]
        # 2 units a step along the diagonal, within the [-2, 2] box.
        step = 2.0 / math.sqrt(2.0)
        radius = 3.0 + 4.0 * max(0.0, min(1.0, energy))  # widen while energy lasts
        return [dx * step, dy * step, min(10.0, radius)]


def main() -> None:
    rclpy.init()
    node = Rover()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
