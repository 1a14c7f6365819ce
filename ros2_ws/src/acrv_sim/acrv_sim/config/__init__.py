"""Scenario files (`scenario`: the plant's part, read into a frozen `Scenario` record) and run
configurations (`run_config`: scenario + flight software + seed, --set overrides, ROS
parameters, as a frozen `RunConfig`). May import errors and terminal (and acrv_gnc).
"""
