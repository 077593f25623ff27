"""The one exception of the compiled library: :class:`Error`.

Bad arguments raise :class:`ValueError` (or :class:`TypeError`) naming the argument; a failure of
the OpenCL device or of the C library raises :class:`Error` with the C status and its detail. The
extension :mod:`mocaptensor._core` imports this class and raises it, so it is the same object
everywhere (``mocaptensor.Error is mocaptensor._core.Error``).
"""

from __future__ import annotations

__all__ = ["Error", "SizeOverflowError"]


class Error(RuntimeError):
    """A failure of the OpenCL device or of the C library (not of the arguments).

    Attributes
    ----------
    status : int
        The negative ``mct_status`` code.
    status_name : str
        Its fixed text (``mct_status_string``), e.g. ``"no matching OpenCL device"``.
    detail : str
        The library's detail of the failed call (OpenCL error codes, build logs).
    """

    def __init__(self, status: int, status_name: str, detail: str) -> None:
        super().__init__(status, status_name, detail)
        self.status = status
        self.status_name = status_name
        self.detail = detail

    def __str__(self) -> str:
        if self.detail:
            return f"{self.status_name} (status {self.status}): {self.detail}"
        return f"{self.status_name} (status {self.status})"

    def __reduce__(self) -> tuple[type, tuple[int, str, str]]:
        return (type(self), (self.status, self.status_name, self.detail))


class SizeOverflowError(ValueError, OverflowError):
    """A Python integer (a size, an index, an option) too large for the C library.

    A :class:`ValueError` (bad input, like every argument error) that is also an
    :class:`OverflowError`, the exception Python itself raises for such integers.
    """
