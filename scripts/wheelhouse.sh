#!/usr/bin/env bash
# Fill a folder with every wheel the Docker image installs, so that
#   docker build --build-arg WHEELHOUSE=wheels .
# installs offline (pip --no-index): for machines whose builds cannot reach a package index.
# Usage: scripts/wheelhouse.sh [DIR]          (DIR defaults to wheels/, inside the build context)
# Environment: PYTHON (a CPython 3.11 on Linux x86_64, like the image's), EXTRAS (default
# server,vision, as the Dockerfile), TORCH_VERSION (2.13.0), TORCH_INDEX_URL (the PyTorch CPU
# index; empty = only the indexes pip is configured with, e.g. a local mirror).
set -euo pipefail
cd "$(dirname "$0")/.."
dest=${1:-wheels}
python=${PYTHON:-python3}
extras=${EXTRAS:-server,vision}
torch_version=${TORCH_VERSION:-2.13.0}
torch_index=${TORCH_INDEX_URL-https://download.pytorch.org/whl/cpu}

"$python" - <<'PY' || { echo "wheelhouse: PYTHON=$python must be CPython 3.11 on Linux x86_64 (the image's interpreter), so the wheels fit" >&2; exit 2; }
import platform, sys
sys.exit(0 if sys.version_info[:2] == (3, 11) and platform.system() == "Linux" and platform.machine() == "x86_64" else 1)
PY

mkdir -p "$dest"
# torch alone first, from its own index (its variant: cpu, cu124, ...); the second step finds
# it in the folder, so the project's range cannot pull another build from PyPI.
index_args=()
[[ -n $torch_index ]] && index_args=(--extra-index-url "$torch_index")
"$python" -m pip download --quiet --dest "$dest" --no-deps --only-binary=:all: "${index_args[@]}" "torch==${torch_version}"
# Binary wheels only: an sdist would need its own build dependencies inside the offline build.
# setuptools is the project's build backend (pip builds the project itself in the image).
"$python" -m pip download --quiet --dest "$dest" --find-links "$dest" --only-binary=:all: \
    "torch==${torch_version}" ".[${extras}]" "setuptools>=68" wheel
rm -f "$dest"/bi_adapt-*  # the project itself is built from the copied sources, never from here
echo "wheelhouse: $(ls "$dest" | wc -l) files, $(du -sh "$dest" | cut -f1) in $dest"
