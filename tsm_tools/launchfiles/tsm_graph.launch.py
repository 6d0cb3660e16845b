"""ros2 launch tsm_tools tsm_graph.launch.py [scenario:=NAME] [namespace:=/NS] [mode:=...] [duration:=S]
[seed:=N] [params:=FILE] [bag:=DIR]

The whole simulated graph: plant, estimator, controller and recorder, with the
scenario's parameters (the same nodes and parameter file as tsm-launch).
The nodes come from tsm_tools.ros2_launch.graph_nodes, which needs no launch package.
"""

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from tsm_tools.ros2_launch import ARGUMENTS, graph_nodes

SHAPE = 'graph'


def _nodes(context, *args, **kwargs):
    values = {name: LaunchConfiguration(name).perform(context) for name, _, _ in ARGUMENTS}
    return [Node(package=n.package, executable=n.executable, name=n.name, namespace=n.namespace,
                 parameters=[n.parameters], remappings=list(n.remappings), additional_env=n.env,
                 output='screen')
            for n in graph_nodes(SHAPE, values)]


def generate_launch_description() -> LaunchDescription:
    defaults = {'mode': 'realtime'} if SHAPE == 'loop' else {}
    return LaunchDescription([
        *[DeclareLaunchArgument(name, default_value=defaults.get(name, default), description=doc)
          for name, default, doc in ARGUMENTS],
        OpaqueFunction(function=_nodes),
    ])
