# The environment shared by scripts/setup.sh, demo.sh and test.sh; sourced, not run:
#   source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
# Afterwards the current folder is the repository root and PYTHON is the interpreter that the
# scripts install into and run. Every setting keeps a value that the caller already exported.
cd "$(dirname "${BASH_SOURCE[0]}")/.."

# PoCL keeps compiled kernels here, so a second run does not compile them again.
export POCL_CACHE_DIR="${POCL_CACHE_DIR:-$PWD/build/pocl-cache}"
mkdir -p "$POCL_CACHE_DIR"
# OpenBLAS's idle worker threads spin after each call and slow the next PoCL
# kernel on a 2-core machine; the library's small LAPACK calls gain nothing from them.
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
# The real corpora (tests skip without them): an installed package cannot find ../shared itself.
if [ -z "${MOCAPTENSOR_DATA:-}" ] && [ -d ../shared/data ]; then
  MOCAPTENSOR_DATA="$(cd ../shared/data && pwd)"
  export MOCAPTENSOR_DATA
fi

# PYTHON: as given; else python3, unless that is a distribution's Python that pip must not
# install into (PEP 668, Debian 12's /usr/bin/python3) or there is none yet: then the virtual
# environment build/venv, which scripts/setup.sh creates from the system python3.
if [ -z "${PYTHON:-}" ]; then
  if [ -x build/venv/bin/python ]; then
    PYTHON="$PWD/build/venv/bin/python"
  elif command -v python3 >/dev/null && python3 -c 'import os, sys, sysconfig
stdlib = sysconfig.get_path("stdlib")
managed = os.path.exists(os.path.join(stdlib, "EXTERNALLY-MANAGED"))
sys.exit(managed and sys.prefix == sys.base_prefix)'; then
    PYTHON=python3
  else
    PYTHON="$PWD/build/venv/bin/python"
  fi
fi
export PYTHON
