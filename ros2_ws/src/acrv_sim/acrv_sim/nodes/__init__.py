"""The ROS 2 nodes of acrv_sim (plant, recorder, replay plant): thin rclpy shells around models,
config, campaigns and recording; started as processes by engines.runner or `ros2 launch`.
"""
