#!/usr/bin/env bash
# One-time set-up on a fresh machine: .venv with CPU torch first (a plain `torch` would pull a
# multi-GB CUDA build), then the project with all extras, then the CPU Vulkan driver.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON="${PYTHON:-python3}"
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install -q --upgrade pip
.venv/bin/python -m pip install -q "torch==2.13.0"
.venv/bin/python -m pip install -q -e ".[all,dev]"
bash scripts/setup_vulkan.sh
touch .venv/.installed
echo "[setup] done" >&2
