#!/usr/bin/env bash
# The whole test suite: C tests (ctest) and Python tests (pytest), after set-up.
set -euo pipefail
source "$(dirname "$0")/env.sh"
bash scripts/setup.sh --test
cmake -S . -B build/c -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build/c -j"$(nproc)" >/dev/null
(cd build/c && ctest --output-on-failure)
# The C tests again under AddressSanitizer + UndefinedBehaviorSanitizer (issue 14.5; the
# suppressions in tests/c/*.supp name PoCL and LLVM frames only); valgrind cannot run them.
cmake -S . -B build/c-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DMCT_SANITIZE=ON \
  -DMCT_BUILD_BENCHMARKS=OFF -DMCT_INSTALL=OFF >/dev/null
cmake --build build/c-asan -j"$(nproc)" >/dev/null
(cd build/c-asan && OPENBLAS_NUM_THREADS=1 ctest --output-on-failure -E "valgrind" \
  --timeout 300)
if [ -d tests/python ] && [ -f pyproject.toml ]; then
  "$PYTHON" -m pip install --quiet --disable-pip-version-check --no-build-isolation \
    -Cbuild-dir=build/py .
  # run from the tests folder so the installed package, not python/, is imported
  rc=0
  (cd tests/python && "$PYTHON" -m pytest -q -p no:cacheprovider .) || rc=$?
  [ "$rc" -eq 5 ] && { echo "pytest collected no tests"; rc=1; }
  exit "$rc"
fi
