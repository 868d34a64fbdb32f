#!/usr/bin/env bash
# Creates the Python venv used by the interop tests: .venv at the repository root (git-ignored)
# with eclipse-zenoh (same protocol version as the Rust zenoh crate), mcap (the simulator's MCAP
# check), jsonschema (validates run.mcap's foxglove.* messages against Foxglove's schemas),
# websockets (the Foxglove WebSocket client of the live test), playwright (drives the Chromium of
# scripts/install_chromium.sh in the explorer's browser test; its own browser download is never
# run), rosbags (the ROS 2 interop test and the ROS 2 MCAP check) and mcap-ros2-support
# (Foxglove's ROS 2 decoder, the ROS 2 MCAP check). Idempotent: a venv that already has the
# pinned versions is left alone.
# Usage: scripts/python_env.sh            (VENV=/other/path scripts/python_env.sh to relocate)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
ZENOH_VERSION="1.10.2"
MCAP_VERSION="1.6.0"
JSONSCHEMA_VERSION="4.26.0"
WEBSOCKETS_VERSION="17.4"
PLAYWRIGHT_VERSION="1.65.2"
# rosbags: the ROS 2 type store and CDR of the ROS 2 interop test (tests/python/test_ros2.py).
ROSBAGS_VERSION="0.11.9"
# mcap-ros2-support: decodes run.ros2.mcap as Foxglove does (tests/python/test_mcap_ros2.py).
MCAP_ROS2_VERSION="0.6.0"

if ! command -v "$PYTHON" >/dev/null 2>&1; then
    echo "python_env.sh: $PYTHON not found; install Python 3.9+ (with the venv module)" >&2
    exit 2
fi

if [ ! -x "$VENV/bin/python" ]; then
    "$PYTHON" -m venv "$VENV"
fi

if "$VENV/bin/python" - "$ZENOH_VERSION" "$MCAP_VERSION" "$JSONSCHEMA_VERSION" "$WEBSOCKETS_VERSION" "$PLAYWRIGHT_VERSION" "$ROSBAGS_VERSION" "$MCAP_ROS2_VERSION" <<'PY' 2>/dev/null; then
import sys
from importlib.metadata import version
names = ("eclipse-zenoh", "mcap", "jsonschema", "websockets", "playwright", "rosbags", "mcap-ros2-support")
sys.exit(0 if tuple(version(n) for n in names) == tuple(sys.argv[1:8]) else 1)
PY
    echo "python_env.sh: $VENV already has eclipse-zenoh==$ZENOH_VERSION mcap==$MCAP_VERSION jsonschema==$JSONSCHEMA_VERSION websockets==$WEBSOCKETS_VERSION playwright==$PLAYWRIGHT_VERSION rosbags==$ROSBAGS_VERSION mcap-ros2-support==$MCAP_ROS2_VERSION"
    exit 0
fi

"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    "eclipse-zenoh==$ZENOH_VERSION" "mcap==$MCAP_VERSION" \
    "jsonschema==$JSONSCHEMA_VERSION" "websockets==$WEBSOCKETS_VERSION" \
    "playwright==$PLAYWRIGHT_VERSION" "rosbags==$ROSBAGS_VERSION" \
    "mcap-ros2-support==$MCAP_ROS2_VERSION"
"$VENV/bin/python" -c "import zenoh, mcap, rosbags, mcap_ros2; print('python_env.sh: ready:', '$VENV', 'zenoh', '$ZENOH_VERSION')"
