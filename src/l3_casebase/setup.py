from glob import glob

from setuptools import find_packages, setup

PACKAGE = "l3_casebase"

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
    description="L3 case bases: constructions from a learned agent, similarity retrieval (Eqs. 8, 11, 14), SQLite persistence, and the case-base service node.",
    license="Apache-2.0",
    entry_points={"console_scripts": ["casebase_node = l3_casebase.node:main"]},
)
