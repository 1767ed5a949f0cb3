"""The simulator and a whole team: `mcaa launch` as a ROS 2 launch file.

    ros2 launch launch/team.launch.py bundle:=team.safetensors episodes:=3 agents:=host

`mcaa launch` starts the simulator node (`/mcaa_sim`) in its own process and spawns the team
itself (an agent process per slot, or one team host), each agent in its slot's namespace
(`/rover_3/mcaa_agent` on `/rover_3/observation` and `/rover_3/action`). The launch ends when
the run does. For agents started elsewhere (robots: launch/robot.launch.py), name their slots in
`external` (`external:=rover_0,drone_1`).

Runs with launch and launch_ros of Jazzy. The executable is `mcaa` on PATH unless
`mcaa:=/path/to/mcaa` says otherwise: no package lookup in the ament index.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction, Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

# Name, default (None: required), description; `choices` where the command line has them.
ARGUMENTS = [
    ('scenario', 'loose', 'a preset (loose, tight, ...) or a scenario TOML file'),
    ('bundle', None, 'the frozen team bundle (safetensors) the agents run'),
    ('episodes', '1', 'episodes to play'),
    ('seed', '', "run seed: episode i uses seed + i (empty: the scenario's)"),
    ('rate', '0', 'states a second of wall-clock time; 0: as fast as the team answers'),
    ('agents', 'process', 'process: a process per agent; host: one process, a node per slot'),
    ('external', '', 'slots served by agents started elsewhere, comma-separated'),
    ('step_timeout', '2', "seconds the simulator waits for the agents' actions on a state"),
    ('start_timeout', '30', 'seconds it waits for every agent on the first state'),
    ('watchers', '0', 'subscribers of /env/state or /env/markers to wait for before starting'),
    ('dump', '', 'write every state as JSON lines to this file (empty: none)'),
    ('record', '', 'record the run to this bag directory (empty: none)'),
    ('json', 'false', 'print the report as one JSON object instead of the table'),
    ('mcaa', 'mcaa', 'the mcaa executable: a path, or a name on PATH'),
]
CHOICES = {'agents': ['process', 'host'], 'json': ['false', 'true']}


def launch_arguments(cfg):
    """`mcaa launch`'s own arguments for the launch configurations `cfg` (name -> string)."""
    args = ['launch', '--scenario', cfg['scenario'], '--bundle', cfg['bundle']]
    args += ['--episodes', cfg['episodes'], '--agents', cfg['agents']]
    args += ['--step-timeout', cfg['step_timeout'], '--start-timeout', cfg['start_timeout']]
    if cfg['seed']:
        args += ['--seed', cfg['seed']]
    if float(cfg['rate']) > 0:
        args += ['--rate', cfg['rate']]
    if int(cfg['watchers']) > 0:
        args += ['--watchers', cfg['watchers']]
    for slot in cfg['external'].split(','):
        if slot.strip():
            args += ['--external', slot.strip()]
    if cfg['dump']:
        args += ['--dump', cfg['dump']]
    if cfg['record']:
        args += ['--record', cfg['record']]
    if cfg['json'].lower() == 'true':
        args.append('--json')
    return args


def simulator(context):
    cfg = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    return [
        Node(
            executable=cfg['mcaa'],
            name='mcaa_sim',
            arguments=launch_arguments(cfg),
            output='screen',
            # The run is the launch: when it ends, so does the launch.
            on_exit=Shutdown(reason='mcaa launch ended'),
        )
    ]


def generate_launch_description():
    declared = []
    for name, default, description in ARGUMENTS:
        extra = {} if default is None else {'default_value': default}
        if name in CHOICES:
            extra['choices'] = CHOICES[name]
        declared.append(DeclareLaunchArgument(name, description=description, **extra))
    return LaunchDescription(declared + [OpaqueFunction(function=simulator)])
