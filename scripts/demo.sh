#!/usr/bin/env bash
# The main job: install (if needed), then run the demo on the embedded synthetic corpus.
set -euo pipefail
source "$(dirname "$0")/env.sh"
bash scripts/setup.sh
"$PYTHON" -m pip install --quiet --disable-pip-version-check --no-build-isolation .
"$PYTHON" -m mocaptensor demo --out "${1:-demo-output}"
