"""ros2 launch acrv_sim entry.launch.py [params_file:=PATH] [scenario_file:=PATH] [record:=true]

The nominal ACRV entry on a full ROS 2 Jazzy install: the six nodes (same executables, topics and
parameters as `./acrv run`) and, unless record:=false, the recorder writing a rosbag2 MCAP bag.
`params_file` defaults to the package's config/entry_params.yaml; a run directory's params.yaml
(written by `./acrv run`) works too.
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

NODES = {
    "plant": ("acrv_sim", "plant_node"),
    "navigation": ("acrv_gnc", "navigation_node"),
    "guidance": ("acrv_gnc", "guidance_node"),
    "reference": ("acrv_gnc", "reference_node"),
    "attitude_controller": ("acrv_gnc", "attitude_controller_node"),
    "modulator": ("acrv_gnc", "modulator_node"),
}


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory("acrv_sim")
    params_file = LaunchConfiguration("params_file")
    arguments = [
        DeclareLaunchArgument(
            "params_file",
            default_value=os.path.join(share, "config", "entry_params.yaml"),
            description="ROS 2 parameter file for all ACRV nodes",
        ),
        DeclareLaunchArgument("record", default_value="true", description="record a bag"),
        DeclareLaunchArgument(
            "bag_path", default_value="acrv_bag", description="bag directory to write"
        ),
    ]
    nodes = [
        Node(
            package=package,
            executable=executable,
            name=name,
            namespace="acrv",
            parameters=[params_file, {"use_sim_time": True}],
            output="screen",
        )
        for name, (package, executable) in NODES.items()
    ]
    recorder = Node(
        package="acrv_sim",
        executable="recorder_node",
        name="recorder",
        namespace="acrv",
        parameters=[{"bag_path": LaunchConfiguration("bag_path")}],
        condition=IfCondition(LaunchConfiguration("record")),
        output="screen",
    )
    return LaunchDescription([*arguments, recorder, *nodes])
