"""ros2 launch acrv_sim entry.launch.py [params_file:=PATH] [record:=true|false]
[realtime_factor:=1.0] [bag_path:=acrv_bag]

The nominal ACRV entry on a full ROS 2 Jazzy install: the six nodes (same executables, topics and
parameters as `./acrv run`) and, unless record:=false, the recorder writing a rosbag2 MCAP bag.
`params_file` defaults to the package's config/entry_params.yaml; a run directory's params.yaml
(written by `./acrv run`) works too. The flight is paced at `realtime_factor` (default 1.0: real
time; 0 = as fast as possible). The launch ends when the flight does: the plant's exit shuts it
down (the other nodes get SIGINT). Which nodes start with which overrides is
`acrv_sim.engines.launch_plan`. The launch takes the lock of its ROS_DOMAIN_ID as `./acrv run`
does, and refuses a domain another run holds.
"""

from __future__ import annotations

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchContext, LaunchDescription
from launch.actions import (
    DeclareLaunchArgument,
    EmitEvent,
    LogInfo,
    OpaqueFunction,
    RegisterEventHandler,
)
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from acrv_sim.engines.launch_plan import (
    DEFAULT_REALTIME_FACTOR,
    entry_launch_plan,
    hold_launch_domain,
)

#: the domain lock, held by the launch process for as long as it lives
_DOMAIN_LOCK = []


def _nodes(context: LaunchContext) -> list:
    if not _DOMAIN_LOCK:
        _DOMAIN_LOCK.append(hold_launch_domain(os.environ))
    plan = entry_launch_plan(
        record=LaunchConfiguration("record").perform(context),
        realtime_factor=LaunchConfiguration("realtime_factor").perform(context),
        bag_path=LaunchConfiguration("bag_path").perform(context),
    )
    params_file = LaunchConfiguration("params_file").perform(context)
    actions: list = []
    for planned in plan.nodes:
        node = Node(
            package=planned.package,
            executable=planned.executable,
            name=planned.name,
            namespace="acrv",
            parameters=[params_file, planned.overrides],
            output="screen",
        )
        actions.append(node)
        if planned.name == plan.ends_with:
            actions.append(
                RegisterEventHandler(
                    OnProcessExit(
                        target_action=node,
                        on_exit=[
                            LogInfo(msg=f"acrv: /acrv/{planned.name} exited: the flight is over"),
                            EmitEvent(event=Shutdown(reason="the flight is over")),
                        ],
                    )
                )
            )
    return actions


def generate_launch_description() -> LaunchDescription:
    share = get_package_share_directory("acrv_sim")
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
        DeclareLaunchArgument(
            "realtime_factor",
            default_value=str(DEFAULT_REALTIME_FACTOR),
            description="pace of the flight against the wall clock (1.0 real time, 0 unpaced)",
        ),
    ]
    return LaunchDescription([*arguments, OpaqueFunction(function=_nodes)])
