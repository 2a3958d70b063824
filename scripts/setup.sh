#!/usr/bin/env bash
# One command that installs everything fvs-rsi needs on a fresh Debian machine with Python 3.11:
# the system library pyrealsense2 loads (libusb-1.0-0), then the package with its test extras.
set -euo pipefail
cd "$(dirname "$0")/.."
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
if ! ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then
    $SUDO apt-get update -qq
    $SUDO apt-get install -y -qq --no-install-recommends libusb-1.0-0
fi
python3 -m pip install --quiet --upgrade pip
python3 -m pip install --quiet -e '.[test]'
python3 -c "import pyrealsense2, uvloop, lxml; print('fvs-rsi installed; pyrealsense2', pyrealsense2.__version__)"
