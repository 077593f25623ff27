"""Sphinx directive ``mct-cli-help``: the ``--help`` text of the ``mocaptensor`` command line.

``.. mct-cli-help::`` emits one section per verb (and one for the command itself) with the
argparse parser's ``format_help()`` as a literal block, so the page is the parser and cannot
drift from it. The parser is ``mocaptensor.cli.build_parser()`` when the module has one; else it
is caught from ``mocaptensor.cli.main`` by stopping ``parse_args`` before it parses anything.
"""

from __future__ import annotations

import argparse
import importlib
import os

from docutils import nodes
from docutils.parsers.rst import Directive


class _Caught(Exception):
    def __init__(self, parser):
        super().__init__("parser caught")
        self.parser = parser


def cli_parser() -> argparse.ArgumentParser:
    """The top-level parser of ``mocaptensor.cli``."""
    cli = importlib.import_module("mocaptensor.cli")
    if hasattr(cli, "build_parser"):
        return cli.build_parser()
    original = argparse.ArgumentParser.parse_args

    def stop(self, *args, **kwargs):
        raise _Caught(self)

    argparse.ArgumentParser.parse_args = stop
    try:
        cli.main([])
    except _Caught as caught:
        return caught.parser
    finally:
        argparse.ArgumentParser.parse_args = original
    raise RuntimeError("mocaptensor.cli.main returned without calling parse_args")


def verbs(parser: argparse.ArgumentParser) -> dict:
    """Verb name -> its subparser, in the order they were added."""
    for action in parser._actions:  # argparse has no public accessor for subparsers
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _help(parser: argparse.ArgumentParser) -> str:
    """``format_help()`` wrapped at 100 columns whatever the terminal (a stable page)."""
    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "100"  # argparse's formatter reads the terminal width from it
    try:
        return parser.format_help()
    finally:
        if old is None:
            del os.environ["COLUMNS"]
        else:
            os.environ["COLUMNS"] = old


class CliHelp(Directive):
    has_content = False

    def run(self):
        parser = cli_parser()
        out = []
        entries = [("mocaptensor", parser)]
        entries += [(f"mocaptensor {name}", sub) for name, sub in verbs(parser).items()]
        for title, sub in entries:
            section = nodes.section(ids=[nodes.make_id("cli " + title)])
            section += nodes.title(text=title)
            text = _help(sub)
            section += nodes.literal_block(text, text, language="text")
            out.append(section)
        return out


def setup(app):
    app.add_directive("mct-cli-help", CliHelp)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
