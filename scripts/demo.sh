#!/usr/bin/env bash
# The main job: install (if needed), then run the demo on the embedded synthetic corpus.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
bash scripts/setup.sh
export POCL_CACHE_DIR="${POCL_CACHE_DIR:-$PWD/build/pocl-cache}"
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
mkdir -p "$POCL_CACHE_DIR"
"$PYTHON" -m pip install --quiet --disable-pip-version-check --no-build-isolation .
"$PYTHON" -m mocaptensor demo --out "${1:-demo-output}"
