#!/usr/bin/env bash
# Installs Chromium from Debian's packages for the explorer's browser test
# (tests/python/test_explorer_browser.py, driven by Playwright from PyPI; scripts/python_env.sh
# installs Playwright, and the test points it at this Chromium with `executable_path`, so no
# browser build is downloaded). Idempotent: a Chromium already on PATH is left alone.
# Needs root (apt-get); CI runs as root.
# Usage: scripts/install_chromium.sh      (prints the browser's path on its last line)
set -euo pipefail

for name in chromium chromium-browser; do
    if command -v "$name" >/dev/null 2>&1; then
        echo "install_chromium.sh: $(command -v "$name") already installed ($("$name" --version 2>/dev/null || echo 'version unknown'))"
        exit 0
    fi
done

if ! command -v apt-get >/dev/null 2>&1; then
    echo "install_chromium.sh: apt-get not found; install Chromium by hand (Debian/Ubuntu package 'chromium')" >&2
    exit 2
fi
if [ "$(id -u)" -ne 0 ]; then
    echo "install_chromium.sh: apt-get needs root; run as root or install the 'chromium' package by hand" >&2
    exit 2
fi

export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends chromium fonts-dejavu-core >/dev/null
echo "install_chromium.sh: installed $(command -v chromium) ($(chromium --version 2>/dev/null || echo 'version unknown'))"
