#!/usr/bin/env bash
# One-time set-up on a fresh machine: .venv with CPU torch first (a plain `torch` would pull a
# multi-GB CUDA build), then the project with all extras, then the CPU Vulkan driver.
# Open3D (the camera extra) needs libusb from apt at import; it is installed when missing.
set -euo pipefail
cd "$(dirname "$0")/.."
if ! ldconfig -p | grep -q "libusb-1.0.so.0"; then
  as_root=(); [ "$(id -u)" = 0 ] || as_root=(sudo)
  echo "[setup] installing libusb-1.0-0 (needed by Open3D)" >&2
  "${as_root[@]}" apt-get update -qq && "${as_root[@]}" apt-get install -y -qq libusb-1.0-0
fi
PYTHON="${PYTHON:-python3}"
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q "torch==2.13.0"
.venv/bin/python -m pip install -q -e ".[all,dev]"
bash scripts/setup_vulkan.sh
touch .venv/.installed
echo "[setup] done" >&2
