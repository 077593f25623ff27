"""Sphinx directive ``mct-c-header``: the C API reference from the comments of a header.

``.. mct-c-header:: ../lib/mocaptensor.h`` (path relative to the page) reads the header and emits
its declarations as C-domain entries (``c:function``, ``c:struct`` with ``c:member``, ``c:enum``
with ``c:enumerator``, ``c:macro``), each with the ``/** ... */`` or ``/* ... */`` comment right
above it (or, for enumerators and members, the one after it on its line). The banner comments
(``/* ----- */`` lines around a title) become sections, a free-standing comment a paragraph, and
the file's first comment the introduction. Comment text is escaped, never parsed as markup, so
no comment can make the build warn; `word` becomes ``word``.

The parser knows the header's own shapes only: preprocessor lines, ``typedef enum/struct NAME
{...} NAME;``, ``typedef struct NAME NAME;`` and prototypes ending in ``);``. Anything else is an
error naming the header's line, so that a new shape is noticed rather than dropped.
"""

from __future__ import annotations

import re
from pathlib import Path

from docutils import nodes
from docutils.parsers.rst import Directive
from docutils.statemachine import StringList
from sphinx.util.nodes import nested_parse_with_titles

_BANNER = re.compile(r"^/\*\s*-{10,}\s*\*/$")


# ---------------------------------------------------------------------------- reading the header


def _tokens(text: str, name: str):
    """(kind, text, first line, last line) for each comment, preprocessor line and declaration
    at the top level; the ``extern "C"`` guards are skipped."""
    text = re.sub(r"#ifdef __cplusplus\n.*?#endif\n", lambda m: "\n" * m.group(0).count("\n"),
                  text, flags=re.DOTALL)  # fmt: skip
    i, line, n = 0, 1, len(text)
    while i < n:
        c = text[i]
        if c == "\n":
            line += 1
            i += 1
        elif c.isspace():
            i += 1
        elif text.startswith("/*", i):
            j = _comment_end(text, i, f"{name}:{line}")
            body = text[i:j]
            yield "comment", body, line, line + body.count("\n")
            line += body.count("\n")
            i = j
        elif c == "#":
            j = text.find("\n", i)
            j = n if j < 0 else j
            while text[i:j].endswith("\\") and j < n:
                j = text.find("\n", j + 1)
                j = n if j < 0 else j
            yield "pre", text[i:j], line, line + text[i:j].count("\n")
            line += text[i:j].count("\n")
            i = j
        else:
            depth, j = 0, i
            while j < n and not (text[j] == ";" and depth == 0):
                if text.startswith("/*", j):  # a member's comment: braces in it do not count
                    j = _comment_end(text, j, f"{name}:{line + text[i:j].count(chr(10))}")
                    continue
                depth += text[j] == "{"
                depth -= text[j] == "}"
                j += 1
            if j >= n:
                raise ValueError(f"{name}:{line}: declaration without ';'")
            body = text[i : j + 1]
            yield "decl", body, line, line + body.count("\n")
            line += body.count("\n")
            i = j + 1


def _comment_end(text: str, i: int, where: str) -> int:
    """The index just past the comment that starts at text[i]."""
    j = text.find("*/", i + 2)
    if j < 0:
        raise ValueError(f"{where}: comment without its closing */")
    return j + 2


def _comment_lines(comment: str) -> list:
    """The lines of a comment without its markers and leading ``*``, keeping relative indent."""
    body = re.sub(r"^/\*\*?|\*/$", "", comment.strip())
    lines = []
    for k, raw in enumerate(body.split("\n")):
        s = raw.strip()
        if k and s.startswith("*"):  # the first line's '*' is text: "/** *out is ..."
            s = raw.lstrip()[1:]
            s = s.removeprefix(" ")
        else:
            s = raw.strip()
        lines.append(s.rstrip())
    while lines and not lines[0].strip():
        lines.pop(0)
    while lines and not lines[-1].strip():
        lines.pop()
    return lines


def _body_items(body: str, sep: str, first_line: int):
    """Items of an enum (sep ',') or struct (sep ';') body with their comments: [(text, doc)]."""
    items, pending, cur, cur_doc, last_end = [], [], "", [], -1
    i, line, n = 0, first_line, len(body)

    def finish(end_line):
        nonlocal cur, cur_doc, pending, last_end
        if cur.strip():
            items.append([" ".join(cur.split()), pending + cur_doc])
            last_end = end_line
        pending, cur, cur_doc = [], "", []

    while i < n:
        if body.startswith("/*", i):
            j = body.index("*/", i) + 2  # ends: _tokens checked every comment of the body
            comment = body[i:j]
            if cur.strip():  # after an item on its line, before its separator: its comment
                cur_doc.append(comment)
            elif line == last_end and items:  # after the separator, on the item's line
                items[-1][1].append(comment)
            else:  # on lines of its own: the next item's
                pending.append(comment)
            line += comment.count("\n")
            i = j
            continue
        c = body[i]
        if c == sep:
            finish(line)
        else:
            cur += c
        line += c == "\n"
        i += 1
    finish(line)
    return items


# ------------------------------------------------------------------------------ writing the page


def _escape(text: str) -> str:
    """Plain text as reStructuredText that shows it unchanged; `word` becomes a literal."""
    out = []
    for k, part in enumerate(re.split(r"`([^`\s][^`]*?)`", text)):
        if k % 2:
            out.append(f"``{part}``")
        else:
            out.append(re.sub(r"([\\*`_|\[\]<>:])", r"\\\1", part))
    s = "".join(out)
    return "\\" + s if s[:1] in "-+#0123456789.(=" and s else s


def _prose(comment_lines: list) -> list:
    """Paragraphs, bullet items ('- ') and indented lines (formulas) of a comment, as rST."""
    blocks, cur, bullet = [], [], False

    def close():
        nonlocal cur, bullet
        if cur:
            text = _escape(" ".join(cur))
            blocks.append(("- " + text) if bullet else text)
        cur, bullet = [], False

    for raw in comment_lines:
        s = raw.strip()
        indented = raw.startswith("  ")
        if not s:
            close()
            blocks.append("")
        elif s.startswith("- "):
            close()
            cur, bullet = [s[2:]], True
        elif bullet and indented:
            cur.append(s)
        elif indented:
            close()
            blocks.append(_escape(s))
            blocks.append("")
        else:
            if bullet:
                close()
                blocks.append("")
            cur.append(s)
    close()
    lines = []
    for b in blocks:  # blank lines between blocks, none doubled
        if b == "" and (not lines or lines[-1] == ""):
            continue
        if (
            b
            and lines
            and lines[-1] != ""
            and not (b.startswith("- ") and lines[-1].startswith("- "))
        ):
            lines.append("")
        lines.append(b)
    return lines


def _doc(comments: list, indent: str) -> list:
    out = []
    for c in comments:
        out += _prose(_comment_lines(c)) + [""]
    return [indent + s if s else "" for s in out]


def _decl_rst(decl: str, comments: list, where: str) -> list:
    """The rST of one top-level declaration."""
    flat = " ".join(decl.split())
    m = re.match(
        r"typedef (enum|struct) (\w+) \{(.*)\} (\w+);$", decl.replace("\n", " "), re.DOTALL
    )
    if m:
        kind, name = m.group(1), m.group(2)
        body = decl[decl.index("{") + 1 : decl.rindex("}")]
        out = [f".. c:{kind}:: {name}", ""] + _doc(comments, "   ")
        sub = "enumerator" if kind == "enum" else "member"
        for text, docs in _body_items(body, "," if kind == "enum" else ";", 0):
            out += [f"   .. c:{sub}:: {text}", ""] + _doc(docs, "      ")
        return out
    m = re.match(r"typedef struct (\w+) (\w+);$", flat)
    if m:
        docs = _doc(comments, "   ") or ["   An opaque handle."]
        return [f".. c:struct:: {m.group(1)}", ""] + docs
    if flat.endswith(");"):
        return [f".. c:function:: {flat[:-1]}", ""] + _doc(comments, "   ")
    raise ValueError(f"{where}: declaration of an unknown shape: {flat[:60]!r}")


def header_rst(path: Path) -> list:
    """The whole page body for the header at ``path``, as rST lines."""
    tokens = list(_tokens(path.read_text(), str(path)))
    out, pending, last_end = [], [], -2
    title = None  # collecting a banner's title comments
    defined, attribute_macros = set(), set()
    first = True
    for kind, text, start, end in tokens:
        where = f"{path}:{start}"
        if kind == "comment" and first:  # the file's introduction
            first = False
            lines = _comment_lines(text)
            if lines and " - " in lines[0]:
                lines = lines[1:]  # "name.h - what it is": the page title says that
            out += _prose(lines) + [""]
            continue
        first = False
        if kind == "comment" and _BANNER.match(text.strip()):
            if title is None:
                out += _flush(pending)
                pending, title = [], []
            else:
                out += _section(title)
                title = None
            continue
        if title is not None:
            if kind != "comment":
                raise ValueError(f"{where}: a banner without its closing line")
            title.append(text)
            continue
        if kind == "comment":
            if pending and start > last_end + 1:
                out += _flush(pending)
                pending = []
            pending.append(text)
            last_end = end
            continue
        attached = pending if pending and start == last_end + 1 else []
        if not attached:
            out += _flush(pending)
        pending = []
        if kind == "pre":
            m = re.match(r"#define (MCT_\w+)(?:\s+(.*))?$", text)
            if re.match(r"#\s*if", text) and start > 1 and attached:
                pending, last_end = attached, end  # the comment above an #if is its define's
            elif m and m.group(1) not in defined:
                name, value = m.group(1), (m.group(2) or "").strip()
                defined.add(name)
                if not value or value.startswith(("__attribute__", "__declspec")):
                    attribute_macros.add(name)
                out += [f".. c:macro:: {name}", ""] + _doc(attached, "   ")
                out += [f"   Value: ``{value}``", ""] if value else []
            continue  # include guards, #include, #endif, a macro's other branches
        for name in attribute_macros:  # MCT_API marks exports; not part of the C signature
            text = re.sub(rf"\b{name}\s+", "", text)
        out += _decl_rst(text, attached, where) + [""]
        last_end = end
    out += _flush(pending)
    return out


def _flush(comments: list) -> list:
    """Free-standing comments: paragraphs."""
    return _doc(comments, "")


def _section(comments: list) -> list:
    lines = []
    for c in comments:
        lines += [s.strip() for s in _comment_lines(c)]
    head = lines[0].rstrip(".") if lines else "Section"
    title = _escape(head)
    out = ["", title, "-" * (len(title) + 2), ""]
    rest = " ".join(lines[1:])
    if rest:
        out += [_escape(rest), ""]
    return out


class CHeader(Directive):
    required_arguments = 1
    has_content = False

    def run(self):
        env = self.state.document.settings.env
        page = Path(env.doc2path(env.docname)).parent
        path = (page / self.arguments[0]).resolve()
        env.note_dependency(str(path))
        rst = header_rst(path)
        container = nodes.section()
        container.document = self.state.document
        nested_parse_with_titles(self.state, StringList(rst, str(path)), container)
        return container.children


def setup(app):
    app.add_directive("mct-c-header", CHeader)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
