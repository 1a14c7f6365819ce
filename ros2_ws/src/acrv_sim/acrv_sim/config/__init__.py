"""Scenario files (`scenario`: the plant's part) and run configurations (`run_config`: scenario +
flight software + seed, --set overrides, ROS parameters). May import models and errors.
"""
