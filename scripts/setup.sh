#!/usr/bin/env bash
# Installs everything mocaptensor needs on a fresh Debian 12 machine (idempotent):
# the Debian packages (PoCL, OpenCL headers and ICD loader, LAPACKE/OpenBLAS, the
# toolchain, Python's headers and venv) and the Python packages: those that build and run
# mocaptensor, and with --test those the tests need too. Run as root or with sudo available.
# The Python is scripts/env.sh's PYTHON (build/venv, made here, where python3 is the system's).
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/env.sh"
DEB_PACKAGES="build-essential cmake pkg-config pocl-opencl-icd ocl-icd-opencl-dev opencl-headers
clinfo liblapacke-dev libopenblas-dev valgrind python3 python3-dev python3-venv"
if [ "${1:-}" = "--test" ]; then  # the HTML report's tests open it in headless Chromium
  DEB_PACKAGES="$DEB_PACKAGES chromium chromium-driver"
fi
missing=""
for p in $DEB_PACKAGES; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing="$missing $p"
done
if [ -n "$missing" ]; then
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  echo "setup: installing Debian packages:$missing"
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get update -qq
  $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends $missing >/dev/null
fi
if [ "$PYTHON" = "$PWD/build/venv/bin/python" ] && [ ! -x "$PYTHON" ]; then
  echo "setup: creating build/venv (pip must not install into the system's python3)"
  python3 -m venv build/venv
fi
PIP_PACKAGES="numpy scikit-learn pybind11 scikit-build-core tqdm matplotlib dask distributed"
MODULES="numpy, sklearn, pybind11, scikit_build_core, tqdm, matplotlib, dask, distributed"
if [ "${1:-}" = "--test" ]; then
  PIP_PACKAGES="$PIP_PACKAGES pytest tensorly pyopencl mako c3d sphinx numpydoc myst-parser mypy selenium"
  MODULES="$MODULES, pytest, tensorly, pyopencl, mako, c3d, sphinx, numpydoc, myst_parser, mypy, selenium"
fi
if ! "$PYTHON" -c "import $MODULES" 2>/dev/null; then
  echo "setup: installing Python packages into $("$PYTHON" -c 'import sys; print(sys.prefix)')"
  "$PYTHON" -m pip install --quiet --disable-pip-version-check $PIP_PACKAGES
fi
