from glob import glob

from setuptools import find_packages, setup

PACKAGE = "l3_agent"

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
    description="CB-HARL learners (SARSA(lambda), Q-learning, Q(lambda), SARSA; HA and L3 heuristics) over CMAC tile coding, and the agent node that drives the simulator, case base and mapper.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["agent_node = l3_agent.node:main"]},
)
