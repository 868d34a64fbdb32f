#!/usr/bin/env bash
# Creates the Python venv used by the interop tests: .venv at the repository root (git-ignored)
# with eclipse-zenoh (same protocol version as the Rust zenoh crate) and mcap (the simulator's
# MCAP check), jsonschema (validates run.mcap's foxglove.* messages against Foxglove's schemas) and
# websockets (the Foxglove WebSocket client of the live test) and playwright (drives the Chromium
# of scripts/install_chromium.sh in the explorer's browser test; its own browser download is never
# run). Idempotent: a venv that already
# has the pinned versions is left alone.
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

if ! command -v "$PYTHON" >/dev/null 2>&1; then
    echo "python_env.sh: $PYTHON not found; install Python 3.9+ (with the venv module)" >&2
    exit 2
fi

if [ ! -x "$VENV/bin/python" ]; then
    "$PYTHON" -m venv "$VENV"
fi

if "$VENV/bin/python" - "$ZENOH_VERSION" "$MCAP_VERSION" "$JSONSCHEMA_VERSION" "$WEBSOCKETS_VERSION" "$PLAYWRIGHT_VERSION" <<'PY' 2>/dev/null; then
import sys
from importlib.metadata import version
names = ("eclipse-zenoh", "mcap", "jsonschema", "websockets", "playwright")
sys.exit(0 if tuple(version(n) for n in names) == tuple(sys.argv[1:6]) else 1)
PY
    echo "python_env.sh: $VENV already has eclipse-zenoh==$ZENOH_VERSION mcap==$MCAP_VERSION jsonschema==$JSONSCHEMA_VERSION websockets==$WEBSOCKETS_VERSION playwright==$PLAYWRIGHT_VERSION"
    exit 0
fi

"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    "eclipse-zenoh==$ZENOH_VERSION" "mcap==$MCAP_VERSION" \
    "jsonschema==$JSONSCHEMA_VERSION" "websockets==$WEBSOCKETS_VERSION" \
    "playwright==$PLAYWRIGHT_VERSION"
"$VENV/bin/python" -c "import zenoh, mcap; print('python_env.sh: ready:', '$VENV', 'zenoh', '$ZENOH_VERSION')"
