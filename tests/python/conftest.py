"""Test setup: make the pure-Python modules of python/mocaptensor importable.

If no ``mocaptensor`` is importable (not installed), the source folder ``python/`` goes first on
``sys.path``. The data tests import the modules directly (``mocaptensor.mocap.bvh`` ...), never the
compiled ``mocaptensor._core``.
"""

import importlib.util
import sys
from pathlib import Path

_PYTHON = Path(__file__).resolve().parents[2] / "python"

if importlib.util.find_spec("mocaptensor") is None and str(_PYTHON) not in sys.path:
    sys.path.insert(0, str(_PYTHON))
