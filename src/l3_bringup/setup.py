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
        (f"share/{PACKAGE}/launch", glob("launch/*.py")),
    ],
    install_requires=["setuptools"],
    zip_safe=True,
    description="Composes the L3 nodes: experiments (in-process and through the graph), the l3 command line, reproduction commands, metrics and plots.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["l3 = l3_bringup.cli:main"]},
)
