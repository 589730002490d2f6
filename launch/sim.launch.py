"""Launch the hybrid_sim graph (powertrain, controller, recorder) with a vehicle parameter file.

    ros2 launch hybrid_sim sim.launch.py vehicle:=prius_gen4

Plain launch_ros (the launch packages come with a ROS install; they are not on PyPI). Every node
gets ``config/<vehicle>.yaml`` from this package's share directory. Run it under the project's
isolation when on a shared machine: ``python -m hybrid_sim.isolation ros2 launch ...``.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

PACKAGE = "hybrid_sim"
EXECUTABLES = ("powertrain", "controller", "recorder")


def _nodes(context, *args, **kwargs):
    vehicle = LaunchConfiguration("vehicle").perform(context)
    params_file = os.path.join(get_package_share_directory(PACKAGE), "config", f"{vehicle}.yaml")
    return [
        Node(package=PACKAGE, executable=exe, name=exe, output="screen", parameters=[params_file])
        for exe in EXECUTABLES
    ]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("vehicle", default_value="prius_gen2",
                              description="vehicle parameter file config/<vehicle>.yaml"),
        OpaqueFunction(function=_nodes),
    ])
