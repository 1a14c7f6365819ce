from setuptools import find_packages, setup

package_name = "acrv_example_pd"

setup(
    name=package_name,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", ["resource/" + package_name]),
        ("share/" + package_name, ["package.xml"]),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    maintainer="ACRV GNC team",
    maintainer_email="gnc@acrv.dev",
    description="A PD attitude controller flown in the ACRV graph in place of the product's.",
    license="Apache-2.0",
    entry_points={
        "console_scripts": ["pd_attitude_node = acrv_example_pd.pd_attitude_node:main"],
    },
)
