#!/usr/bin/env bash
# Create .venv with the pinned dependencies of requirements.txt (idempotent: the Makefile
# only calls this when requirements.txt or this script changed).
#
# Two modes:
#  * ROS_DISTRO=jazzy already sourced (Ubuntu 24.04 + apt ROS): the venv sees the system
#    site-packages (rclpy, rosidl) and gets only the non-ROS Python dependencies.
#  * otherwise: ROS 2 Jazzy comes from the PyPI wheels. Those wheels were built under the
#    prefix /opt/python/cp311-cp311 and carry it in their CMake/ament files, so we rewrite
#    it to this venv (Python include dir, numpy include dir, then the bare prefix).
set -euo pipefail
cd "$(dirname "$0")/.."
venv=.venv
python=${PYTHON:-python3.11}
command -v "$python" >/dev/null || python=python3

if [ "${ROS_DISTRO:-}" = "jazzy" ]; then
  [ -x "$venv/bin/python" ] || "$python" -m venv --system-site-packages "$venv"
  grep -v '^ros-jazzy-' requirements.txt > "$venv/requirements-nonros.txt"
  "$venv/bin/pip" install --disable-pip-version-check -q -r "$venv/requirements-nonros.txt"
else
  [ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
  "$venv/bin/pip" install --disable-pip-version-check -q -r requirements.txt
  "$venv/bin/python" tools/fix_wheel_prefix.py "$venv"
fi
touch "$venv/.installed"
