#!/usr/bin/env python3
"""An rclpy node beside an mcaa team: it watches /env/state and drives one rover itself.

Run the team with that slot left out, then this node (in a ROS 2 Jazzy shell with mcaa_msgs
built, see docs/ROS.md):

    mcaa launch --scenario loose --bundle team.safetensors --external rover_0 --episodes 3
    python3 examples/rclpy_rover.py --ros-args -p agent_id:=rover_0

The rover follows a plain rule on its own observation: head for the quadrant where the POI
densities are highest, with the widest radius (and, when even the narrowest one would not last,
the speed) that its energy affords for the rest of the episode, so that it stays active to the
end. It answers every observation with the same `step` (and stamp), as the lockstep requires;
repeated observations of one step get the same answer. The test suite runs this node beside
`mcaa launch` (tests/cli/rclpy_msgs.rs), and the same exchange over Cyclone DDS, without rclpy
(tests/python/peer.py).

Parameters: `agent_id` (the slot driven, default rover_0); `steps` (the scenario's episode
length, default 60 as in the presets); `episodes` (leave after the last state of that many
episodes; 0, the default, runs until Ctrl-C); `print_answers` (print each answer on stdout as one
JSON line: the observation's stamp in seconds, its step and the action sent).
"""

import json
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
from rclpy.executors import ExternalShutdownException  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from mcaa_msgs.msg import AgentAction, AgentObservation, EnvState  # noqa: E402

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

# A rover's action box (speed along a diagonal within [-2, 2] on each axis; radius o) and what a
# step costs it: 0.5 o + 0.3 v of its energy, v the length of the move.
MAX_SPEED, MIN_RADIUS, MAX_RADIUS = 2.0, 3.0, 10.0


def cost(radius: float, speed: float) -> float:
    return 0.5 * radius + 0.3 * speed


class Rover(Node):
    def __init__(self) -> None:
        super().__init__("mcaa_rclpy_rover")
        self.agent_id = self.declare_parameter("agent_id", "rover_0").value
        self.steps = self.declare_parameter("steps", 60).value
        self.episodes = self.declare_parameter("episodes", 0).value
        self.print_answers = self.declare_parameter("print_answers", False).value
        self.finished = 0  # episodes whose last state (done) arrived
        self.pub = self.create_publisher(AgentAction, f"/{self.agent_id}/action", QOS)
        self.create_subscription(
            AgentObservation, f"/{self.agent_id}/observation", self.on_observation, QOS
        )
        self.create_subscription(EnvState, "/env/state", self.on_state, QOS)
        self.answered: dict[tuple[int, int, int], list[float]] = {}
        # The observation only says the fraction of its start energy left: the start energy is
        # learned from what the last step cost (None until a step has cost something).
        self.last: tuple[float, float] | None = None  # (energy fraction, cost) of the last step
        self.start_energy: float | None = None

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
        if obs.done:
            self.finished += 1  # the last state expects no answer
            return
        if len(obs.data) < 4 * CHANNELS + 1:
            return  # a malformed one gets none
        key = (obs.header.stamp.sec, obs.header.stamp.nanosec, obs.step)
        if key not in self.answered:
            self.answered = {key: self.decide(obs.step, list(obs.data))}
            if self.print_answers:
                stamp = obs.header.stamp.sec + 1e-9 * obs.header.stamp.nanosec
                line = {"stamp": stamp, "step": obs.step, "action": self.answered[key]}
                print(json.dumps(line), flush=True)
        action = AgentAction()
        action.header = obs.header
        action.agent_id = self.agent_id
        action.step = obs.step
        action.data = self.answered[key]
        self.pub.publish(action)

    def decide(self, step: int, data: list[float]) -> list[float]:
        poi = [sum(data[q * CHANNELS + c] for c in (3, 4, 5)) for q in range(4)]
        q = max(range(4), key=lambda k: poi[k])
        if poi[q] <= 0.0:
            q = 0  # nothing sensed: sweep north-east
        dx, dy = HEADINGS[q]
        energy = data[4 * CHANNELS]
        if step == 0:
            self.last = self.start_energy = None  # a new episode
        elif self.last is not None and self.last[0] > energy:
            self.start_energy = self.last[1] / (self.last[0] - energy)
        if self.start_energy is None:
            # First step: the narrowest radius; after it, energy that never drops is unlimited.
            radius, speed = (MIN_RADIUS, MAX_SPEED) if step == 0 else (MAX_RADIUS, MAX_SPEED)
        else:
            # What each step left may spend (2 % kept for rounding), on speed first.
            budget = 0.98 * energy * self.start_energy / max(1, self.steps - step)
            speed = max(0.0, min(MAX_SPEED, (budget - cost(MIN_RADIUS, 0.0)) / cost(0.0, 1.0)))
            radius = (budget - cost(0.0, speed)) / cost(1.0, 0.0)
            radius = max(MIN_RADIUS, min(MAX_RADIUS, radius))
        self.last = (energy, cost(radius, speed))
        along = speed / math.sqrt(2.0)
        return [dx * along, dy * along, radius]


def main() -> None:
    rclpy.init()
    node = Rover()
    try:
        while rclpy.ok() and not (node.episodes and node.finished >= node.episodes):
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
