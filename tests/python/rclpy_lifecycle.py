"""A real ROS 2 Jazzy client (rclpy on Fast DDS) drives a managed mcaa agent through its
lifecycle, as `ros2 lifecycle set` does: a configure that fails (its bundle parameter names a
missing file), one that succeeds, activate; then, while a team plays, deactivate once /clock
reads DEACTIVATE_AT seconds and shutdown once it reads SHUTDOWN_AT (simulation time, not a
count of messages: the first few can go out before this reader matched). Prints one JSON line
{"active": true} once the node is active, and one JSON object with what it saw at the end.

    python rclpy_lifecycle.py /rover_0/mcaa_agent BUNDLE DEACTIVATE_AT SHUTDOWN_AT
"""

import json
import sys
import time

import rclpy
from rclpy_util import QOS, ROSOUT_QOS, call  # noqa: F401 (the scripts share them)
from lifecycle_msgs.msg import Transition, TransitionEvent
from lifecycle_msgs.srv import ChangeState, GetAvailableTransitions, GetState
from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import SetParameters
from rosgraph_msgs.msg import Clock

def main():
    target, bundle = sys.argv[1], sys.argv[2]
    deactivate_at, shutdown_at = int(sys.argv[3]), int(sys.argv[4])
    rclpy.init()
    node = rclpy.create_node("rclpy_lifecycle_probe")
    events, logs, clocks = [], [], []
    node.create_subscription(
        TransitionEvent, f"{target}/transition_event",
        lambda m: events.append([m.transition.id, m.start_state.id, m.goal_state.id]), QOS)
    rosout_qos = ROSOUT_QOS
    node.create_subscription(
        Log, "/rosout", lambda m: logs.append({"name": m.name, "msg": m.msg, "level": m.level}),
        rosout_qos)
    node.create_subscription(Clock, "/clock", lambda m: clocks.append(m.clock.sec), QOS)
    get_state = node.create_client(GetState, f"{target}/get_state")
    change = node.create_client(ChangeState, f"{target}/change_state")
    available = node.create_client(GetAvailableTransitions,
                                   f"{target}/get_available_transitions")
    set_params = node.create_client(SetParameters, f"{target}/set_parameters")
    seen = {}

    def state():
        return call(node, get_state, GetState.Request()).current_state.label

    def transition(label):
        # By label, as `ros2 lifecycle set NODE configure` sends it once it has the id; the
        # id 0 with a label is rcl's lookup by label.
        req = ChangeState.Request()
        req.transition = Transition(id=0, label=label)
        return call(node, change, req).success

    def set_bundle(path):
        req = SetParameters.Request()
        req.parameters = [Parameter(name="bundle", value=ParameterValue(
            type=ParameterType.PARAMETER_STRING, string_value=path))]
        return call(node, set_params, req).results[0].successful

    seen["initial"] = state()
    # The answer proves the node found this participant; give its event writer a moment to
    # match this reader too (a volatile event before the match is lost).
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    seen["set_missing"] = set_bundle("/nonexistent/team.safetensors")
    seen["configure_missing"] = transition("configure")
    seen["after_failed_configure"] = state()
    seen["set_good"] = set_bundle(bundle)
    seen["configure"] = transition("configure")
    seen["after_configure"] = state()
    seen["offered_inactive"] = [
        d.transition.id
        for d in call(node, available, GetAvailableTransitions.Request()).available_transitions
    ]
    seen["activate"] = transition("activate")
    seen["activate_twice"] = transition("activate")
    seen["after_activate"] = state()
    print(json.dumps({"active": True}), flush=True)

    deadline = time.monotonic() + 120.0
    def now():
        return clocks[-1] if clocks else -1

    while now() < deactivate_at and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.01)
    seen["clock_at_deactivate"] = now()
    seen["deactivate"] = transition("deactivate")
    seen["after_deactivate"] = state()
    while now() < shutdown_at and time.monotonic() < deadline:
        rclpy.spin_once(node, timeout_sec=0.01)
    seen["clock_at_shutdown"] = now()
    seen["shutdown"] = transition("shutdown")
    # The events of the last transition may still be on their way.
    end = time.monotonic() + 1.0
    while time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.05)
    seen["events"] = events
    seen["rosout"] = [l for l in logs if l["name"].endswith("mcaa_agent")]
    print(json.dumps(seen), flush=True)
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
