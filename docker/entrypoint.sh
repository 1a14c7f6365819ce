#!/usr/bin/env bash
# Source ROS 2 Jazzy and the ACRV workspace, then run the command.
set -e
source /opt/ros/jazzy/setup.bash
source /acrv/ros2_ws/install/setup.bash
exec "$@"
