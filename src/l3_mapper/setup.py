from glob import glob

from setuptools import find_packages, setup

PACKAGE = "l3_mapper"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="L3 transfer learning on ROS 2 (see package.xml)",
    license="Apache-2.0",
    entry_points={"console_scripts": ["mapper_node = l3_mapper.node:main"]},
)
