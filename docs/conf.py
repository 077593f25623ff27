"""Sphinx configuration of the mocaptensor documentation.

Build (from the repository root, with the package installed: autodoc imports it)::

    sphinx-build -W -b html docs build/docs

``-W`` turns every warning into an error; ``tests/python/test_docs.py`` runs the same build.
The Markdown pages (design, benchmarks, results) stay Markdown, readable on GitHub, and are read
as they are by myst-parser; the API pages come from the installed package's numpydoc docstrings,
the CLI page from the argparse parser (``_ext/cli_help.py``) and the C API page from the comments
of ``lib/mocaptensor.h`` (``_ext/c_header.py``).
"""

from __future__ import annotations

import os
import sys

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "_ext"))

project = "mocaptensor"
author = "the mocaptensor authors"
copyright = "2026, the mocaptensor authors"
try:
    from mocaptensor import __version__ as release
except ImportError:  # autodoc will fail with the reason; keep the configuration loadable
    release = "unknown"
version = release

extensions = [
    "sphinx.ext.autodoc",
    "numpydoc",
    "myst_parser",
    "automodules",  # _ext/: one automodule per submodule, in pipeline order
    "cli_help",  # _ext/: the argparse --help of every verb
    "c_header",  # _ext/: lib/mocaptensor.h's comments as C-domain entries
]

source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
root_doc = "index"
# results-tables.md is the scratch target of `mocaptensor evaluate --markdown` in docs/results.md
exclude_patterns = ["_build", "_ext", "results-tables.md"]

# autodoc: members in source order (the modules are written in the order of their steps);
# type hints stay in the signature, the docstrings' Parameters sections describe them.
autodoc_member_order = "bysource"
autodoc_typehints = "signature"

# numpydoc: class members are documented by autodoc's :members:, so numpydoc does not add its
# own member tables (they would need autosummary stub pages and repeat every method).
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
# No numpydoc_validation_checks: the build fails on what Sphinx and docutils warn about
# (markup that does not parse, unknown sections), not on numpydoc's style checks (GL01, SA01 ...),
# which the house style does not require.

# myst: anchors for the Markdown pages' headings, so `[...](benchmarks.md#the-recognizer)` works.
myst_heading_anchors = 3

html_theme = "alabaster"
html_title = f"mocaptensor {release}"
html_static_path: list = []

# Suppressed warnings: none by category (add one per object with its reason, never globally).
# What is left out instead: the scikit-learn members below, the one source of warnings today.
suppress_warnings: list = []


def _skip_sklearn_members(app, what, name, obj, skip, options):
    """Leave out the methods scikit-learn writes into our estimators' classes.

    ``BaseEstimator.__init_subclass__`` adds ``set_fit_request`` / ``set_score_request`` ... to
    every estimator class (``recognition/estimator.py``'s ``MotionRecognizer`` ...); autodoc sees
    them as the class's own members, and their docstrings refer to scikit-learn's glossary
    (``:term:`meta-estimator```, ``:ref:`metadata_routing```), which these pages do not have, so
    the build would warn. They are scikit-learn's API, documented there.
    """
    if getattr(obj, "__module__", None) and obj.__module__.startswith("sklearn."):
        return True
    return None


def setup(app):
    app.connect("autodoc-skip-member", _skip_sklearn_members)
