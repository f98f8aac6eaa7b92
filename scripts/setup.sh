#!/usr/bin/env bash
# Installs everything the project needs on a fresh Debian machine: system libraries, the virtualenv,
# the pinned Python packages. Safe to run again.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3.11}"

# System libraries: Drake's headless VTK renderer (EGL/GL), the Rerun viewer's software Vulkan (its headless
# screenshots), libusb for pyrealsense2, headless Chromium (the test that renders eval's report.html).
need=()
for pkg in libegl1 libgl1 libgomp1 libx11-6 libxt6 libusb-1.0-0 libvulkan1 mesa-vulkan-drivers chromium-headless-shell; do
  dpkg -s "$pkg" >/dev/null 2>&1 || need+=("$pkg")
done
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ]; then
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${need[@]}" >/dev/null
  else
    echo "missing Debian packages: ${need[*]} (run: sudo apt-get install ${need[*]})" >&2
  fi
fi

[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
# torch is pinned to the CPU build that pip finds on this kind of machine (see shared STACK.md).
.venv/bin/python -m pip install -q -e '.[dev]'
.venv/bin/rerun analytics disable >/dev/null 2>&1 || true
