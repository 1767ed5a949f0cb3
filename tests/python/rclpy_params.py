"""A real ROS 2 Jazzy client (rclpy on Fast DDS) against an mcaa agent node: finds the node in
the graph by namespace and name, reads its parameters, sets one, tries to set a read-only one,
reads what the node logged on /rosout, and each of the node's topics' type hash as rmw reads
it from the endpoint's USER_DATA. Prints one JSON object on stdout.

    python rclpy_params.py /robot7/mcaa_agent
"""

import json
import sys
import time

import rclpy
from rclpy_util import QOS, ROSOUT_QOS, call  # noqa: F401 (the scripts share them)
from rcl_interfaces.msg import Log, Parameter, ParameterType, ParameterValue
from rcl_interfaces.srv import GetParameters, ListParameters, SetParameters


def plain(v):
    """A ParameterValue as a JSON value."""
    return {
        ParameterType.PARAMETER_BOOL: lambda: v.bool_value,
        ParameterType.PARAMETER_INTEGER: lambda: v.integer_value,
        ParameterType.PARAMETER_DOUBLE: lambda: v.double_value,
        ParameterType.PARAMETER_STRING: lambda: v.string_value,
        ParameterType.PARAMETER_STRING_ARRAY: lambda: list(v.string_array_value),
    }.get(v.type, lambda: None)()


def main():
    target = sys.argv[1]
    namespace, _, name = target.rpartition("/")
    namespace = namespace or "/"
    rclpy.init()
    node = rclpy.create_node("rclpy_params_probe")
    logs = []
    # /rosout as rcl offers it: reliable and transient local, so the node's last log before
    # this probe matched still arrives.
    rosout_qos = ROSOUT_QOS
    node.create_subscription(
        Log, "/rosout", lambda m: logs.append({"name": m.name, "msg": m.msg, "level": m.level}),
        rosout_qos)
    found = []
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline:
        found = node.get_node_names_and_namespaces()
        if (name, namespace) in found:
            break
        rclpy.spin_once(node, timeout_sec=0.2)
    else:
        raise SystemExit(f"{target} not in the graph: {found}")

    listed = call(node, node.create_client(ListParameters, f"{target}/list_parameters"),
                  ListParameters.Request())
    get = node.create_client(GetParameters, f"{target}/get_parameters")
    names = ["bundle", "slot", "idle_timeout", "use_sim_time"]
    before = call(node, get, GetParameters.Request(names=names))

    setter = node.create_client(SetParameters, f"{target}/set_parameters")

    def set_one(pname, value):
        p = Parameter(name=pname, value=value)
        r = call(node, setter, SetParameters.Request(parameters=[p]))
        return {"successful": r.results[0].successful, "reason": r.results[0].reason}

    set_idle = set_one(
        "idle_timeout", ParameterValue(type=ParameterType.PARAMETER_DOUBLE, double_value=42.5))
    set_slot = set_one(
        "slot", ParameterValue(type=ParameterType.PARAMETER_STRING, string_value="rover_9"))
    after = call(node, get, GetParameters.Request(names=["idle_timeout", "slot"]))
    deadline = time.monotonic() + 10.0
    while time.monotonic() < deadline and not any(l["name"] != "rclpy_params_probe" for l in logs):
        rclpy.spin_once(node, timeout_sec=0.1)

    # Each endpoint's type hash, as rmw reads it from the endpoint's USER_DATA (REP-2011):
    # RIHS01_<hex>, or version -1 where an endpoint announces none.
    hashes = {}
    deadline = time.monotonic() + 10.0
    wanted = (f"{target.rpartition('/')[0]}/observation", f"{target.rpartition('/')[0]}/action")
    wanted += ("/rosout", "/parameter_events")
    while time.monotonic() < deadline and not all(t in hashes for t in wanted):
        for topic, _types in node.get_topic_names_and_types():
            infos = (node.get_publishers_info_by_topic(topic)
                     + node.get_subscriptions_info_by_topic(topic))
            for info in infos:
                if (info.node_namespace, info.node_name) == (namespace, name):
                    h = info.topic_type_hash
                    hashes[topic] = {"type": info.topic_type,
                                     "hash": f"RIHS{h.version:02d}_{h.value.hex()}"}
        rclpy.spin_once(node, timeout_sec=0.1)

    print(json.dumps({
        "type_hashes": hashes,
        "nodes": sorted(f"{ns.rstrip('/')}/{n}" for n, ns in found),
        "listed": sorted(listed.result.names),
        "before": dict(zip(names, map(plain, before.values))),
        "set_idle_timeout": set_idle,
        "set_slot": set_slot,
        "after": dict(zip(["idle_timeout", "slot"], map(plain, after.values))),
        "rosout": logs,
    }))
    node.destroy_node()
    rclpy.shutdown()


if __name__ == "__main__":
    main()
