"""rosdep-complete packages: every third-party import of a package (its modules, launch files
and scripts) is a dependency in its package.xml, under a rosdep key that rosdistro or
tools/rosdep/l3.yaml defines; an optional one (Ray) is a conditional dependency (REP 149);
what the suite imports (tests/, l3_bringup's test/) is l3_bringup's test or run dependency.

The module -> key table below is written from rosdistro's python.yaml, base.yaml and the ROS
package names (and, for the libraries rosdistro lacks, from tools/rosdep/l3.yaml), not read
from the package files.
"""

from __future__ import annotations

import ast
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[1]
ROSDEP_FILE = ROOT / "tools" / "rosdep" / "l3.yaml"
MODULE_KEYS = {
    "numpy": "python3-numpy",
    "scipy": "python3-scipy",
    "yaml": "python3-yaml",
    "jsonschema": "python3-jsonschema",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "numba": "python3-numba",
    "pybullet": "python3-pybullet-pip",
    "pybullet_utils": "python3-pybullet-pip",
    "rosbags": "python3-rosbags-pip",
    "mcap": "python3-mcap-pip",
    "rclpy": "rclpy",
    "rcl_interfaces": "rcl_interfaces",
    "action_msgs": "action_msgs",
    "unique_identifier_msgs": "unique_identifier_msgs",
    "ament_index_python": "ament_index_python",
    "std_msgs": "std_msgs",
    "sensor_msgs": "sensor_msgs",
    "geometry_msgs": "geometry_msgs",
    "visualization_msgs": "visualization_msgs",
    "launch": "launch",
    "launch_ros": "launch_ros",
    "pytest": "python3-pytest",
    "hypothesis": "python3-hypothesis",
    "gymnasium": "python3-gymnasium-pip",
    "foxglove": "python3-foxglove-sdk-pip",
    "websockets": "python3-websockets-pip",
    "google": "python3-protobuf",  # google.protobuf: test_live decodes the live scene with it
}
# optional dependencies: imported only by the commands that need them, declared with a condition
OPTIONAL = {"ray": "python3-ray-pip"}  # --ray ADDRESS (L3_WITH_RAY=1 rosdep install ...)
CUSTOM_KEYS = {"python3-pybullet-pip", "python3-rosbags-pip", "python3-mcap-pip", "python3-gymnasium-pip",
               "python3-ray-pip", "python3-foxglove-sdk-pip", "python3-websockets-pip"}  # fmt: skip
PYTHON_PACKAGES = ["l3_common", "l3_sim", "l3_agent", "l3_casebase", "l3_mapper", "l3_bringup"]
OWN = {*PYTHON_PACKAGES, "l3_msgs"}


def _imported(paths) -> set[str]:
    """Top-level modules imported by the files ``paths`` (import statements and
    ``pytest.importorskip("name")``), without the standard library."""
    names = set()
    for path in paths:
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names.add(node.module.split(".")[0])
            elif (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "importorskip" and node.args
                  and isinstance(node.args[0], ast.Constant)):  # fmt: skip
                names.add(str(node.args[0].value).split(".")[0])
    return {n for n in names if n not in sys.stdlib_module_names and n != "__future__"}


def _imports(package: str) -> set[str]:
    """Everything a package's Python files import: its modules, launch files, scripts (not the
    build script setup.py, whose setuptools is the build tool)."""
    files = [p for p in (ROOT / "src" / package).rglob("*.py") if p.name != "setup.py"]
    return _imported(files)


def _manifest(package: str) -> ET.Element:
    return ET.parse(ROOT / "src" / package / "package.xml").getroot()


def _deps(root: ET.Element, *kinds: str) -> set[str]:
    return {e.text for kind in kinds for e in root.findall(kind)}


@pytest.mark.parametrize("package", PYTHON_PACKAGES)
def test_every_import_is_a_declared_dependency(package):
    root = _manifest(package)
    declared = {e.text for kind in ("exec_depend", "depend") for e in root.findall(kind) if not e.get("condition")}
    conditional = {e.text for kind in ("exec_depend", "depend") for e in root.findall(kind) if e.get("condition")}
    missing = {}
    for module in sorted(_imports(package) - {package}):
        if module in OPTIONAL:
            assert OPTIONAL[module] in conditional, f"{package} imports {module} (optional): declare " \
                f"<exec_depend condition=...>{OPTIONAL[module]}</exec_depend>"  # fmt: skip
            continue
        key = module if module in OWN else MODULE_KEYS.get(module)
        assert key is not None, f"{package} imports {module}: add it to this test's table with its rosdep key"
        if key not in declared:
            missing[module] = key
    assert not missing, f"{package}/package.xml lacks exec_depend for {missing}"


def test_what_the_suite_imports_is_a_test_dependency_of_l3_bringup():
    """tests/ is l3_bringup's test/ (colcon test runs it): its third-party imports are
    l3_bringup's test or run dependencies, or another L3 package's run dependencies."""
    local = {p.stem for p in (ROOT / "tests").glob("*.py")}
    root = _manifest("l3_bringup")
    declared = _deps(root, "test_depend", "exec_depend", "depend")
    missing = {}
    for module in sorted(_imported((ROOT / "tests").glob("*.py")) - local - OWN):
        key = MODULE_KEYS.get(module) or OPTIONAL.get(module)  # (the suite tests the optional ones too)
        assert key is not None, f"the suite imports {module}: add it to this test's table with its rosdep key"
        runs_with = any(key in _deps(_manifest(p), "exec_depend", "depend") for p in PYTHON_PACKAGES)
        if key not in declared and not runs_with:
            missing[module] = key
    assert not missing, f"l3_bringup/package.xml lacks test_depend for {missing}"


def test_action_users_depend_on_action_msgs():
    for package in ("l3_msgs", "l3_agent", "l3_mapper"):
        assert "action_msgs" in _deps(_manifest(package), "exec_depend", "depend"), package


def test_custom_rosdep_keys_are_defined_and_packages_are_complete():
    defined = yaml.safe_load(ROSDEP_FILE.read_text())
    assert set(defined) == CUSTOM_KEYS
    for key, rules in defined.items():
        assert rules["ubuntu"]["pip"]["packages"], key
    for package in [*PYTHON_PACKAGES, "l3_msgs"]:
        root = _manifest(package)
        assert root.get("format") == "3" and root.findtext("name") == package
        assert (
            root.findtext("version")
            and root.findtext("license") == "Apache-2.0"
            and root.find("maintainer") is not None
        )
        used = _deps(root, "exec_depend", "depend", "test_depend")
        assert not {k for k in used if k.endswith("-pip")} - CUSTOM_KEYS, package


def test_colcon_test_runs_the_suite():
    """`colcon test` runs pytest in each package that declares a pytest test dependency: the
    composing package l3_bringup does, and its test folder is this suite."""
    setup = (ROOT / "src" / "l3_bringup" / "setup.py").read_text()
    assert '"test": ["pytest"' in setup
    assert (ROOT / "src" / "l3_bringup" / "test").resolve() == ROOT / "tests"
    assert "python3-pytest" in _deps(_manifest("l3_bringup"), "test_depend")
