"""Sphinx directive ``mct-automodules``: one section and ``automodule`` per module of a package.

``.. mct-automodules:: mocaptensor.features`` followed by module names (``spec heading ...``)
documents the package's own docstring, then the named submodules in that (pipeline) order, then
any other submodule, alphabetically, so that a module added later is documented without an edit
here. A named module that does not exist is an error. Private modules (``_name``) are skipped.
"""

from __future__ import annotations

import importlib
import pkgutil

from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from sphinx.util.nodes import nested_parse_with_titles


def submodules(package: str, order: list) -> list:
    """The full names of ``package``'s public submodules, ``order`` first."""
    pkg = importlib.import_module(package)
    found = sorted(m.name for m in pkgutil.iter_modules(pkg.__path__) if not m.name.startswith("_"))
    missing = [name for name in order if name not in found]
    if missing:
        raise ValueError(f"mct-automodules {package}: no submodule {missing} (found {found})")
    return [f"{package}.{name}" for name in order + [n for n in found if n not in order]]


class AutoModules(Directive):
    required_arguments = 1
    has_content = True

    def run(self):
        package = self.arguments[0]
        order = " ".join(self.content).split()
        rst = [f".. automodule:: {package}", ""]
        for name in submodules(package, order):
            title = f"``{name}``"
            rst += [title, "-" * len(title), "", f".. automodule:: {name}", "   :members:", ""]
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(rst, package), container)
        return container.children


def setup(app):
    app.add_directive("mct-automodules", AutoModules)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
