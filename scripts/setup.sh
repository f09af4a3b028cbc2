#!/usr/bin/env bash
# Make .venv from nothing: Debian's libusb for Open3D, pinned wheels, the five packages.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
    echo "setup: installing Debian's libusb-1.0-0 (needed by open3d-cpu)"
    if [ "$(id -u)" -eq 0 ]; then SUDO=""; else SUDO="sudo"; fi
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libusb-1.0-0 >/dev/null
fi

PYTHON="${PYTHON:-}"
if [ -z "$PYTHON" ]; then
    for candidate in python3.11 python3.12 python3; do
        if command -v "$candidate" >/dev/null 2>&1; then PYTHON="$candidate"; break; fi
    done
fi
version=$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
case "$version" in
    3.11|3.12) ;;
    *) echo "setup: holefill needs Python 3.11 or 3.12 (the ROS 2 Jazzy wheels), found $version at $PYTHON" >&2; exit 1 ;;
esac

if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q -r requirements.txt
.venv/bin/python -m pip install -q --no-deps \
    -e src/holefill -e src/hole_detector -e src/scan_area_planner -e src/gtsp_solver -e src/uav_sim_bridge
.venv/bin/python -c "import open3d, rclpy, sensor_msgs.msg, holefill" >/dev/null
touch .venv/.installed
echo "setup: .venv ready ($(.venv/bin/python --version))"
