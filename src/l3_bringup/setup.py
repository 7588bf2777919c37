from glob import glob

from setuptools import find_packages, setup

PACKAGE = "l3_bringup"

setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test"]),
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml")),
        (f"share/{PACKAGE}/config/params", glob("config/params/*.yaml")),
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    # colcon test: pytest runs in this package's folder, whose test/ is the workspace suite (tests/)
    extras_require={"test": ["pytest", "hypothesis", "gymnasium"]},
    zip_safe=True,
    description="L3 transfer learning on ROS 2 (see package.xml)",
    license="Apache-2.0",
    entry_points={"console_scripts": ["l3 = l3_bringup.cli:main"]},
)
