#!/usr/bin/env bash
# Creates the Python venv of the scoring benchmark's baseline: .venv-bench at the repository
# root (git-ignored) with pinned numpy (its dense BLAS product, the OpenBLAS its wheel ships)
# and scipy (its sparse product), both from PyPI. `cargo bench -p navchain-core --bench scoring`
# times them on the same matrices as navchain (crates/core/benches/scoring_baseline.py) when
# this venv exists, and prints only navchain's figures when it does not. Separate from
# scripts/python_env.sh so that the interop tests' venv stays small. Idempotent: a venv that
# already has the pinned versions is left alone. The pins are the newest releases for Python 3.11
# (the machine's python3): numpy 2.5 and scipy 1.18 need Python 3.12.
# Usage: scripts/bench_env.sh            (VENV=/other/path scripts/bench_env.sh to relocate;
#        the bench then needs NAVCHAIN_BENCH_PYTHON=/other/path/bin/python)
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${VENV:-$ROOT/.venv-bench}"
PYTHON="${PYTHON:-python3}"
NUMPY_VERSION="2.4.6"
SCIPY_VERSION="1.17.1"

if ! command -v "$PYTHON" >/dev/null 2>&1; then
    echo "bench_env.sh: $PYTHON not found; install Python 3.11+ (with the venv module)" >&2
    exit 2
fi

if [ ! -x "$VENV/bin/python" ]; then
    "$PYTHON" -m venv "$VENV"
fi

if "$VENV/bin/python" - "$NUMPY_VERSION" "$SCIPY_VERSION" <<'PY' 2>/dev/null; then
import sys
from importlib.metadata import version
sys.exit(0 if (version("numpy"), version("scipy")) == tuple(sys.argv[1:3]) else 1)
PY
    echo "bench_env.sh: $VENV already has numpy==$NUMPY_VERSION scipy==$SCIPY_VERSION"
    exit 0
fi

"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check \
    "numpy==$NUMPY_VERSION" "scipy==$SCIPY_VERSION"
"$VENV/bin/python" -c "import numpy, scipy; print('bench_env.sh: ready:', '$VENV', 'numpy', numpy.__version__, 'scipy', scipy.__version__)"
