from glob import glob

from setuptools import find_packages, setup

package_name = "acrv_gnc"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    package_data={package_name: ["guidance/data/*"]},
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
        ("share/" + package_name + "/config", glob("config/*.yaml")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ACRV GNC team",
    maintainer_email="gnc@acrv.dev",
    description="ACRV flight software: navigation, guidance, reference, attitude control, modulator.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "navigation_node = acrv_gnc.nodes.navigation_node:main",
            "guidance_node = acrv_gnc.nodes.guidance_node:main",
            "reference_node = acrv_gnc.nodes.reference_node:main",
            "attitude_controller_node = acrv_gnc.nodes.attitude_controller_node:main",
            "modulator_node = acrv_gnc.nodes.modulator_node:main",
        ],
    },
)
