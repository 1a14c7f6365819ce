# ACRV re-entry GNC on a full ROS 2 Jazzy install (ros2 CLI, ros2 launch, ros2 bag).
#   docker build -f docker/Dockerfile -t acrv .
#   docker run --rm -it acrv ./acrv run
#   docker run --rm -it acrv ros2 launch acrv_sim entry.launch.py
FROM ros:jazzy-ros-base

ARG DEBIAN_FRONTEND=noninteractive
RUN apt-get update && apt-get install -y --no-install-recommends \
        python3-pip python3-numpy python3-scipy python3-yaml python3-pytest \
        ros-jazzy-rosbag2-storage-mcap \
    && rm -rf /var/lib/apt/lists/*

WORKDIR /acrv
COPY . /acrv

# Python packages that Debian/ROS do not ship, at the pins of requirements.txt (numpy and scipy
# stay Debian's, which the ROS message packages are built against).
RUN grep -E '^(rosbags|mcap|mcap-ros2-support|numba|llvmlite|matplotlib|dask|distributed|pyarrow|ruff|mypy|pytest-xdist|execnet)==' requirements.txt \
        > /tmp/extra-requirements.txt \
    && grep -E '^(mkdocs|mkdocstrings|mkdocstrings-python|mkdocs-autorefs|mkdocs-get-deps|griffe|griffecli|griffelib|Markdown|pymdown-extensions|mergedeep|ghp-import|pyyaml_env_tag|watchdog|platformdirs|colorama)==' requirements.txt \
        >> /tmp/extra-requirements.txt \
    && pip3 install --no-cache-dir --break-system-packages -r /tmp/extra-requirements.txt

# System dependencies of the workspace, then the build (./acrv uses the sourced install).
RUN . /opt/ros/jazzy/setup.sh \
    && rosdep update --rosdistro jazzy \
    && rosdep install --from-paths ros2_ws/src --ignore-src -y --rosdistro jazzy \
        --skip-keys "python3-numba" \
    && ./acrv setup

COPY docker/entrypoint.sh /entrypoint.sh
ENTRYPOINT ["/entrypoint.sh"]
CMD ["bash"]
