#!/usr/bin/env python3
"""One robot of a fleet as an rclpy node: a kinematic base that publishes nav_msgs/Odometry and
takes geometry_msgs/Twist, in wall time, as `mcaa fleet-sim`'s robots do. `mcaa fleet` drives it
beside the others; the robot reaches the fleet through Fast DDS (Jazzy's default middleware)
while mcaa runs on RustDDS.

    mcaa fleet-sim --fleet lab.yaml --except rover0     # prints rover0's start pose
    python3 examples/rclpy_fleet_robot.py --ros-args -p name:=rover0 -p x:=2.3 -p y:=2.6
    mcaa fleet --fleet lab.yaml --policy greedy

Parameters: `name` (its topics are /<name>/odom and /<name>/cmd_vel), `x`, `y`, `yaw` (its start
pose in `frame_id`, metres and radians), `base` (`unicycle` or `holonomic`), `frame_id` (`map`),
`odom_rate` (Hz, 50), `duration` (seconds before it leaves, 0: until Ctrl-C), `print_commands`
(each command received on stdout as one JSON line: linear x, y and angular z); `estop_at` and
`release_at` (seconds after the first command that moves it: call the fleet's `/fleet/emergency_stop`
service, std_srvs/SetBool, with true, then false; 0: never).

Its motion is the same as the Rust robots': a unicycle integrates exact arcs, a holonomic base
its body-frame velocity; it holds the last command until a new one comes.
"""

import json
import math
import os
import pathlib
import time

# Fast DDS on loopback only, unless the user chose a profile (see examples/rclpy_rover.py).
os.environ.setdefault(
    "FASTRTPS_DEFAULT_PROFILES_FILE",
    str(pathlib.Path(__file__).resolve().parent.parent / "ros" / "fastdds_loopback.xml"),
)

import rclpy  # noqa: E402
from rclpy.executors import ExternalShutdownException  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402

from geometry_msgs.msg import Twist  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from std_srvs.srv import SetBool  # noqa: E402

QOS = QoSProfile(
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
)


class Robot(Node):
    def __init__(self):
        super().__init__("fleet_robot")
        self.name = self.declare_parameter("name", "rover0").value
        self.x = float(self.declare_parameter("x", 0.0).value)
        self.y = float(self.declare_parameter("y", 0.0).value)
        self.yaw = float(self.declare_parameter("yaw", 0.0).value)
        self.base = self.declare_parameter("base", "unicycle").value
        self.frame_id = self.declare_parameter("frame_id", "map").value
        rate = float(self.declare_parameter("odom_rate", 50.0).value)
        self.duration = float(self.declare_parameter("duration", 0.0).value)
        self.print_commands = bool(self.declare_parameter("print_commands", False).value)
        self.estop_at = float(self.declare_parameter("estop_at", 0.0).value)
        self.release_at = float(self.declare_parameter("release_at", 0.0).value)
        self.estop = self.create_client(SetBool, "/fleet/emergency_stop")
        self.first_command = None
        self.estop_calls = []
        self.cmd = (0.0, 0.0, 0.0)
        self.commands = 0
        self.start = time.monotonic()
        self.last = self.start
        self.odom = self.create_publisher(Odometry, f"/{self.name}/odom", QOS)
        self.create_subscription(Twist, f"/{self.name}/cmd_vel", self.on_cmd, QOS)
        self.create_timer(1.0 / rate, self.tick)

    def on_cmd(self, msg):
        self.advance()
        self.cmd = (msg.linear.x, msg.linear.y, msg.angular.z)
        self.commands += 1
        # The calls count from the team's first move (before it, the fleet sends zeros while
        # it waits for every robot's first pose).
        moving = msg.linear.x != 0.0 or msg.linear.y != 0.0 or msg.angular.z != 0.0
        if self.first_command is None and moving:
            self.first_command = time.monotonic()
        if self.print_commands:
            print(json.dumps({"linear": [msg.linear.x, msg.linear.y], "angular": msg.angular.z}), flush=True)

    def advance(self):
        now = time.monotonic()
        dt, self.last = now - self.last, now
        vx, vy, w = self.cmd
        if self.base == "holonomic":
            c, s = math.cos(self.yaw), math.sin(self.yaw)
            self.x += (c * vx - s * vy) * dt
            self.y += (s * vx + c * vy) * dt
            self.yaw += w * dt
        elif abs(w) < 1e-9:
            self.x += vx * math.cos(self.yaw) * dt
            self.y += vx * math.sin(self.yaw) * dt
        else:
            yaw2 = self.yaw + w * dt
            self.x += vx / w * (math.sin(yaw2) - math.sin(self.yaw))
            self.y -= vx / w * (math.cos(yaw2) - math.cos(self.yaw))
            self.yaw = yaw2
        self.yaw = math.atan2(math.sin(self.yaw), math.cos(self.yaw))

    def call_estop(self, on):
        def done(future):
            r = future.result()
            print(json.dumps({"estop": on, "success": r.success, "message": r.message}), flush=True)

        self.estop_calls.append(on)
        self.estop.call_async(SetBool.Request(data=on)).add_done_callback(done)

    def tick(self):
        self.advance()
        if self.first_command is not None:
            since = time.monotonic() - self.first_command
            if self.estop_at > 0 and since > self.estop_at and True not in self.estop_calls:
                self.call_estop(True)
            if self.release_at > 0 and since > self.release_at and False not in self.estop_calls:
                self.call_estop(False)
        m = Odometry()
        m.header.stamp = self.get_clock().now().to_msg()
        m.header.frame_id = self.frame_id
        m.child_frame_id = f"{self.name}/base_link"
        m.pose.pose.position.x = self.x
        m.pose.pose.position.y = self.y
        m.pose.pose.orientation.z = math.sin(self.yaw / 2)
        m.pose.pose.orientation.w = math.cos(self.yaw / 2)
        m.twist.twist.linear.x, m.twist.twist.linear.y, m.twist.twist.angular.z = self.cmd
        self.odom.publish(m)
        if self.duration > 0 and time.monotonic() - self.start > self.duration:
            raise SystemExit(0)


def main():
    rclpy.init()
    node = Robot()
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException, SystemExit):
        pass
    finally:
        print(json.dumps({"done": True, "commands": node.commands, "pose": [node.x, node.y, node.yaw]}), flush=True)
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    main()
