from glob import glob

from setuptools import find_packages, setup

package_name = "acrv_sim"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["models/data/*", "config/*.yaml"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/launch", glob("launch/*.launch.py")),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ACRV GNC team",
    maintainer_email="gnc@acrv.dev",
    description="ACRV 6-DOF plant, run orchestration, recording and analysis.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "plant_node = acrv_sim.nodes.plant_node:main",
            "recorder_node = acrv_sim.nodes.recorder_node:main",
            "replay_plant_node = acrv_sim.nodes.replay_plant_node:main",
            "foxglove_bridge_node = acrv_sim.nodes.foxglove_bridge_node:main",
        ],
    },
)
