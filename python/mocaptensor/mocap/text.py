"""What every motion-file reader shares: opening a file safely and one strict number grammar.

The API (also for binary readers such as C3D):

- :func:`open_checked` ``(path, max_bytes=None) -> BinaryIO``: opens a *regular* file only (a
  FIFO, a device such as ``/dev/zero`` or a folder is refused at once, without blocking), no larger
  than ``max_bytes`` (default :data:`DEFAULT_MAX_FILE_BYTES`, or the environment variable
  ``MOCAPTENSOR_MAX_FILE_BYTES``).
- :func:`read_lines` ``(path, encoding, ...)``: the file's lines, streamed, as ``(number, text)``
  with universal line ends, each at most ``max_line_chars`` characters.
- :func:`parse_number` / :func:`parse_int` ``(token, where, what)``: one token under the strict
  grammar :data:`NUMBER` / :data:`INTEGER` (ASCII digits, optional sign, fraction and exponent; no
  underscores, no Unicode digits, no ``inf``/``nan`` words; the value must be finite).
  :func:`parse_numbers` does the same for a row of tokens; :func:`fast_numbers` is its cheap
  first try for the hot loop over frame lines.

Every error is a ``ValueError("<where>: <what was wrong>")``; ``where`` is ``"<file>:<line>"``
(or ``"<file>"`` for a whole-file problem). A missing or unreadable file raises the ``OSError``
of ``open``.
"""

from __future__ import annotations

import io
import math
import os
import re
import stat
from collections.abc import Generator, Sequence
from typing import BinaryIO

import numpy as np

__all__ = [
    "DEFAULT_MAX_FILE_BYTES",
    "DEFAULT_MAX_LINE_CHARS",
    "INTEGER",
    "NUMBER",
    "RowBuffer",
    "fast_numbers",
    "max_file_bytes",
    "open_checked",
    "parse_int",
    "parse_number",
    "parse_numbers",
    "read_lines",
]

DEFAULT_MAX_FILE_BYTES = 256 * 1024 * 1024
"""Largest file a reader opens unless told otherwise (256 MiB)."""

DEFAULT_MAX_LINE_CHARS = 1024 * 1024
"""Longest line a text reader accepts (1 Mi characters; real frame lines are a few KiB)."""

NUMBER = re.compile(r"[+-]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)(?:[eE][+-]?[0-9]+)?")
"""A decimal float: optional sign, digits, optional fraction, optional exponent (ASCII only)."""

INTEGER = re.compile(r"[+-]?[0-9]+")
"""A decimal integer: optional sign and ASCII digits."""

_ENV = "MOCAPTENSOR_MAX_FILE_BYTES"
_CHUNK_CHARS = 1 << 16
_NUMBER_CHARS = b"0123456789eE.+-"


def max_file_bytes(max_bytes: int | None = None) -> int:
    """The size cap in bytes: `max_bytes` if given, else ``$MOCAPTENSOR_MAX_FILE_BYTES``, else
    :data:`DEFAULT_MAX_FILE_BYTES`.

    Raises
    ------
    ValueError
        If the cap (argument or environment variable) is not a positive integer.
    """
    if max_bytes is None:
        text = os.environ.get(_ENV)
        if text is None or not text.strip():
            return DEFAULT_MAX_FILE_BYTES
        if INTEGER.fullmatch(text.strip()) is None or int(text) < 1:
            raise ValueError(f"{_ENV}: expected a positive number of bytes, got {text!r}")
        return int(text)
    if isinstance(max_bytes, bool) or not isinstance(max_bytes, int) or max_bytes < 1:
        raise ValueError(f"max_bytes: expected a positive int, got {max_bytes!r}")
    return max_bytes


def _kind(mode: int) -> str:
    for test, name in (
        (stat.S_ISDIR, "a directory"),
        (stat.S_ISFIFO, "a FIFO"),
        (stat.S_ISCHR, "a character device"),
        (stat.S_ISBLK, "a block device"),
        (stat.S_ISSOCK, "a socket"),
    ):
        if test(mode):
            return name
    return "not a regular file"


def open_checked(path: str | os.PathLike[str], max_bytes: int | None = None) -> BinaryIO:
    """Open a regular file for binary reading, refusing anything else or anything too large.

    The file is opened with ``O_NONBLOCK`` and checked with ``fstat`` on the open descriptor, so a
    FIFO is refused at once instead of waiting for a writer, and the check cannot race a rename.

    Parameters
    ----------
    path : str or path-like
    max_bytes : int, optional
        Size cap; see :func:`max_file_bytes`.

    Returns
    -------
    BinaryIO
        A buffered reader positioned at the start; the caller closes it (``with``).

    Raises
    ------
    ValueError
        ``"<file>: not a regular file (a FIFO)"`` and the like, or
        ``"<file>: file is N bytes, larger than the cap of M bytes (MOCAPTENSOR_MAX_FILE_BYTES)"``.
    OSError
        If the file cannot be opened (missing, no permission).
    """
    cap = max_file_bytes(max_bytes)
    where = os.fspath(path)
    fd = os.open(where, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = _kind(st.st_mode)
            raise ValueError(f"{where}: not a regular file ({kind})")
        if st.st_size > cap:
            raise ValueError(
                f"{where}: file is {st.st_size} bytes, larger than the cap of {cap} bytes ({_ENV})"
            )
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


def read_lines(
    path: str | os.PathLike[str],
    encoding: str,
    max_bytes: int | None = None,
    max_line_chars: int = DEFAULT_MAX_LINE_CHARS,
) -> Generator[tuple[int, str], None, None]:
    """Stream a text file's lines as ``(line_number, text)``, numbered from 1, without line ends.

    ``\\n``, ``\\r\\n`` and ``\\r`` all end a line. The file is opened by :func:`open_checked`
    when the iteration starts and closed when it ends (or the generator is closed).

    Parameters
    ----------
    path : str or path-like
    encoding : str
        Python codec name (``"utf-8-sig"``, ``"latin-1"``); undecodable bytes raise
        ``UnicodeDecodeError`` from the iteration.
    max_bytes : int, optional
        Size cap; see :func:`max_file_bytes`. Also enforced while reading (a growing file).
    max_line_chars : int
        Longest accepted line.

    Yields
    ------
    (int, str)

    Raises
    ------
    ValueError
        ``"<file>:<line>: line is longer than N characters"``, the errors of :func:`open_checked`.
    """
    where = os.fspath(path)
    cap = max_file_bytes(max_bytes)
    raw = open_checked(path, cap)
    try:
        text = io.TextIOWrapper(raw, encoding=encoding, newline=None)
    except BaseException:
        raw.close()
        raise
    with text:
        total = 0  # characters read; never more than the bytes
        n = 0
        tail = ""  # the unfinished last line of the chunks read so far
        while True:
            chunk = text.read(_CHUNK_CHARS)
            if not chunk:
                break
            total += len(chunk)
            if total > cap:
                raise ValueError(f"{where}:{n + 1}: file grew past the cap of {cap} bytes ({_ENV})")
            lines = (tail + chunk).split("\n")
            tail = lines.pop()
            if max(map(len, lines), default=0) > max_line_chars:
                k = next(k for k, line in enumerate(lines) if len(line) > max_line_chars)
                raise ValueError(
                    f"{where}:{n + k + 1}: line is longer than {max_line_chars} characters"
                )
            if len(tail) > max_line_chars:
                raise ValueError(
                    f"{where}:{n + len(lines) + 1}: line is longer than {max_line_chars} characters"
                )
            for line in lines:
                n += 1
                yield n, line
        if tail:
            yield n + 1, tail


def parse_number(token: str, where: str, what: str) -> float:
    """One finite float under the grammar :data:`NUMBER`.

    Raises
    ------
    ValueError
        ``"<where>: invalid number '<token>' in <what>"`` or
        ``"<where>: non-finite number '<token>' in <what>"`` (``1e999``).
    """
    if NUMBER.fullmatch(token) is None:
        raise ValueError(f"{where}: invalid number {token!r} in {what}")
    value = float(token)
    if not math.isfinite(value):
        raise ValueError(f"{where}: non-finite number {token!r} in {what}")
    return value


def parse_int(token: str, where: str, what: str) -> int:
    """One integer under the grammar :data:`INTEGER`.

    Raises
    ------
    ValueError
        ``"<where>: invalid <what> '<token>'"``.
    """
    if INTEGER.fullmatch(token) is None:
        raise ValueError(f"{where}: invalid {what} {token!r}")
    return int(token)


def fast_numbers(tokens: Sequence[str]) -> list[float] | None:
    """The floats of `tokens` when all are finite under :data:`NUMBER`, else None (cheap).

    Use as ``fast_numbers(parts) or parse_numbers(parts, where, what)``: the strict
    :func:`parse_numbers` then gives the values (finite values whose sum overflows) or the error.
    ``float()`` runs only when the tokens hold nothing but ``0-9 e E . + -``: over that alphabet
    it accepts exactly :data:`NUMBER` (its extra forms need underscores, whitespace, other
    letters or non-ASCII digits), so the two paths agree (``tests/python/test_hostile_readers.py``
    checks this).
    """
    joined = "".join(tokens)
    if not joined.isascii() or joined.encode("ascii").translate(None, _NUMBER_CHARS):
        return None  # a character outside 0-9 e E . + - (bytes.translate is the fast test)
    try:
        values = list(map(float, tokens))
    except ValueError:
        return None
    return values if math.isfinite(sum(values)) else None


def parse_numbers(tokens: Sequence[str], where: str, what: str) -> list[float]:
    """Finite floats, one per token, as :func:`parse_number` gives them.

    Raises
    ------
    ValueError
        As :func:`parse_number`, for the first bad token.
    """
    return fast_numbers(tokens) or [parse_number(t, where, what) for t in tokens]


class RowBuffer:
    """Rows of floats collected into a growing float64 array (capacity doubles).

    Memory follows the rows actually read, never a count the file declares.

    Parameters
    ----------
    n_cols : int
    """

    def __init__(self, n_cols: int) -> None:
        self.n_cols = n_cols
        self.n_rows = 0
        self._buf = np.empty((16, n_cols))

    def new_row(self) -> np.ndarray:
        """Append a row (uninitialised) and return it as a writable view of shape (n_cols,)."""
        if self.n_rows == self._buf.shape[0]:
            grown = np.empty((2 * self._buf.shape[0], self.n_cols))
            grown[: self.n_rows] = self._buf
            self._buf = grown
        row = self._buf[self.n_rows]
        self.n_rows += 1
        return row

    def array(self) -> np.ndarray:
        """The rows so far, shape (n_rows, n_cols), C order (a fresh array)."""
        return self._buf[: self.n_rows].copy()
