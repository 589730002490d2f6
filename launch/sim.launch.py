"""Launch the hybrid_sim graph: powertrain, controller and (``record:=true``) the recorder.

    ros2 launch hybrid_sim sim.launch.py vehicle:=prius_gen4 cycle:=hwfet
    ros2 launch hybrid_sim sim.launch.py --show-args

Plain launch_ros (the launch packages come with a ROS install; they are not on PyPI). What is
started with which parameters is ``hybrid_sim.nodes.launch_plan.graph_plan`` (tests run the same
processes without launch). The launch ends when the controller has driven its cycle (the bag is
finished on the way out). Run it under the project's isolation on a shared machine:
``python -m hybrid_sim.isolation ros2 launch ...``.
"""

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, LogInfo, OpaqueFunction, RegisterEventHandler
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from hybrid_sim.nodes.launch_plan import ARGUMENT_DEFAULTS, PACKAGE, default_bag_dir, graph_plan


def _nodes(context, *args, **kwargs):
    arguments = {name: LaunchConfiguration(name).perform(context) for name in ARGUMENT_DEFAULTS}
    actions = []
    nodes = {}
    for plan in graph_plan(arguments, get_package_share_directory(PACKAGE)):
        parameters = ([plan.params_file] if plan.params_file else []) + [plan.parameters]
        nodes[plan.name] = Node(package=PACKAGE, executable=plan.executable, name=plan.name, output="screen",
                                parameters=parameters)
        actions.append(nodes[plan.name])
        if plan.name == "recorder":
            actions.append(LogInfo(msg=f"hybrid_sim: recording the bag into {plan.parameters['bag_dir']}"))
    actions.append(RegisterEventHandler(OnProcessExit(
        target_action=nodes["controller"],
        on_exit=[EmitEvent(event=Shutdown(reason="the controller has ended (cycle done)"))])))
    return actions


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("vehicle", default_value="prius_gen2",
                              description="vehicle parameter set: prius_gen2, prius_gen4 or a vehicle YAML path"),
        DeclareLaunchArgument("params_file", default_value="",
                              description="ROS parameter file for every node (empty: config/<vehicle>.yaml "
                                          "of this package)"),
        DeclareLaunchArgument("cycle", default_value="udds",
                              description="drive cycle of the controller: udds, hwfet, nedc, wltc, accel_0_100, "
                                          "cruise_120, reverse or a CSV path"),
        DeclareLaunchArgument("mode", default_value="lockstep", choices=["lockstep", "realtime"],
                              description="powertrain pacing: lockstep (as fast as the graph answers, "
                                          "deterministic) or realtime (wall clock)"),
        DeclareLaunchArgument("strategy", default_value="",
                              description="energy-management strategy of the controller (empty: its default)"),
        DeclareLaunchArgument("use_sim_time", default_value="true", choices=["true", "false"],
                              description="every node and the recorder use /clock (the powertrain's sim time): "
                                          "the bag's times start at 0"),
        DeclareLaunchArgument("record", default_value="true", choices=["true", "false"],
                              description="record every topic into a rosbag2 MCAP bag (in lockstep the graph "
                                          "waits for the recorder, so the bag starts at t = 0)"),
        DeclareLaunchArgument("bag_dir", default_value="",
                              description=f"folder that receives the bag folder (empty: {default_bag_dir()}, "
                                          "i.e. $ROS_HOME/hybrid_sim/bags)"),
        OpaqueFunction(function=_nodes),
    ])
