#!/usr/bin/env bash
# Installs everything mocaptensor needs on a fresh Debian 12 machine (idempotent):
# the Debian packages (PoCL, OpenCL headers and ICD loader, LAPACKE/OpenBLAS, the
# toolchain) and the Python packages. Run as root or with sudo available.
set -euo pipefail
PYTHON=${PYTHON:-python3}
DEB_PACKAGES="build-essential cmake pkg-config pocl-opencl-icd ocl-icd-opencl-dev opencl-headers
clinfo liblapacke-dev libopenblas-dev valgrind"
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
PIP_PACKAGES="numpy pybind11 scikit-build-core pytest tensorly pyopencl mako tqdm matplotlib dask[distributed]"
if ! "$PYTHON" -c "import numpy, pybind11, scikit_build_core, pytest, tensorly, pyopencl, mako, tqdm, matplotlib, distributed" 2>/dev/null; then
  echo "setup: installing Python packages"
  "$PYTHON" -m pip install --quiet --disable-pip-version-check $PIP_PACKAGES
fi
