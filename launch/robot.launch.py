"""One robot's agent: `mcaa agent --slot SLOT` as the node `/<robot>/mcaa_agent`.

    ros2 launch launch/robot.launch.py slot:=rover_3 bundle:=team.safetensors robot:=robot7

The node serves the bundle's slot `slot` on `/<robot>/observation` and `/<robot>/action`
(`robot` defaults to the slot, the names the simulator uses). For a robot of another name the
simulator's topics are remapped to it:

    mcaa sim --scenario loose --bundle team.safetensors \\
        --ros-args -r /rover_3/observation:=/robot7/observation -r /rover_3/action:=/robot7/action

(or `mcaa launch ... --external rover_3 --ros-args -r ...` with the rest of the team).

`managed:=true` starts a managed (lifecycle) node, unconfigured: `configure` loads the `bundle`
parameter, `activate` starts the answers (`ros2 lifecycle set /robot7/mcaa_agent configure`,
then `activate`). It is a plain launch_ros Node here, not a LifecycleNode: that one would
configure and activate it from the launch through events (launch_ros has no autostart for it),
and launch_ros is not on PyPI to test it with.

The executable is `mcaa` on PATH unless `mcaa:=...` names another: `mcaa`, or the lean
`mcaa-agent` a robot runs (then without the `agent` subcommand).
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# Name, default (None: required), description.
ARGUMENTS = [
    ('slot', None, 'the bundle slot this robot serves (rover_3, drone_0, comms_1, ...)'),
    ('bundle', None, 'the frozen team bundle (safetensors) the policy comes from'),
    ('robot', None, "the robot's namespace: /<robot>/mcaa_agent (default: the slot)"),
    ('idle_timeout', '10.0', 'seconds without an observation after which the agent exits'),
    ('start_timeout', '60.0', 'seconds to wait for the first observation'),
    ('managed', 'false', 'a managed (lifecycle) node: starts unconfigured'),
    ('mcaa', 'mcaa', 'the mcaa (or mcaa-agent) executable: a path, or a name on PATH'),
]
CHOICES = {'managed': ['false', 'true']}
# Arguments whose default is another argument's value.
DEFAULT_FROM = {'robot': 'slot'}


def agent_arguments(cfg):
    """The agent's own arguments for the launch configurations `cfg` (name -> string)."""
    name = os.path.basename(cfg['mcaa'])
    args = [] if name.startswith('mcaa-agent') else ['agent']
    args += ['--slot', cfg['slot']]
    if cfg['managed'].lower() == 'true':
        args.append('--managed')
    return args


def agent_parameters(cfg):
    """The node's parameters (launch_ros passes them in a params file for the node)."""
    return {
        'bundle': cfg['bundle'],
        'idle_timeout': float(cfg['idle_timeout']),
        'start_timeout': float(cfg['start_timeout']),
    }


def agent(context):
    cfg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    return [
        Node(
            executable=cfg['mcaa'],
            name='mcaa_agent',
            namespace=cfg['robot'],
            arguments=agent_arguments(cfg),
            parameters=[agent_parameters(cfg)],
            output='screen',
        )
    ]


def generate_launch_description():
    declared = []
    for name, default, description in ARGUMENTS:
        extra = {} if default is None else {'default_value': default}
        if name in DEFAULT_FROM:
            extra['default_value'] = LaunchConfiguration(DEFAULT_FROM[name])
        if name in CHOICES:
            extra['choices'] = CHOICES[name]
        declared.append(DeclareLaunchArgument(name, description=description, **extra))
    return LaunchDescription(declared + [OpaqueFunction(function=agent)])
