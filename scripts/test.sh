#!/usr/bin/env bash
# The whole test suite: C tests (ctest) and Python tests (pytest), after set-up.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
bash scripts/setup.sh
# PoCL keeps compiled kernels here, so a second run does not compile them again.
export POCL_CACHE_DIR="$PWD/build/pocl-cache"
# OpenBLAS's idle worker threads spin after each call and slow the next PoCL
# kernel on a 2-core machine; the library's small LAPACK calls gain nothing from them.
export OPENBLAS_NUM_THREADS=${OPENBLAS_NUM_THREADS:-1}
mkdir -p "$POCL_CACHE_DIR"
cmake -S . -B build/c -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/c -j"$(nproc)" >/dev/null
(cd build/c && ctest --output-on-failure)
if [ -d tests/python ] && [ -f pyproject.toml ]; then
  "$PYTHON" -m pip install --quiet --disable-pip-version-check --no-build-isolation .
  # run from the tests folder so the installed package, not python/, is imported
  rc=0
  (cd tests/python && "$PYTHON" -m pytest -q -p no:cacheprovider .) || rc=$?
  [ "$rc" -eq 5 ] && { echo "pytest collected no tests"; rc=1; }
  exit "$rc"
fi
