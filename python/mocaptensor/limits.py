"""Memory limits: what a requested size would allocate, checked before it is allocated.

A size that a user can ask for (the frames of a feature vector, the people of a synthesized
corpus, the takes and cells of a corpus) is turned into an estimate of the bytes it needs, and
refused with a :class:`SizeLimitError` (a ``ValueError``) stating the estimate when that exceeds
:func:`available_bytes`: ``MOCAPTENSOR_MAX_BYTES`` when set, else the machine's physical memory,
or less when the process has an address-space limit (``ulimit -v``, ``prlimit --as``). The
estimates are upper bounds of the peak within a small factor (they count the float64 arrays of
the corpus, the per-take work of the features and the recognizer's database, coordinates and
K x K matrices, K = M N); they are there to refuse what cannot fit, long before it is tried,
not to predict the peak exactly.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from .features import FeatureSpec

__all__ = [
    "MAX_BYTES_ENV",
    "SizeLimitError",
    "available_bytes",
    "check_bytes",
    "check_demo_corpus",
    "corpus_bytes",
    "format_bytes",
    "recognition_bytes",
]

#: Environment variable: the most bytes one request may need (an int, e.g. ``8000000000``).
MAX_BYTES_ENV = "MOCAPTENSOR_MAX_BYTES"

_DOUBLE = 8
_NAME_BYTES = 80  # a feature name "<joint>.<channel>@<row>" and its list slot


class SizeLimitError(ValueError):
    """A requested size that would need more memory than is available.

    Attributes
    ----------
    what : str
        What was asked for (e.g. ``"--frames 1000000000"`` or a corpus folder).
    needed, available : int
        The estimate and the limit, bytes.
    """

    def __init__(
        self, what: str, needed: int, available: int, detail: str = "", disk: bool = False
    ) -> None:
        self.what, self.needed, self.available = what, needed, available
        if disk:
            text = f"{what} needs about {format_bytes(needed)}{detail} (free {format_bytes(available)})"
        else:
            source = MAX_BYTES_ENV if os.environ.get(MAX_BYTES_ENV) else "physical memory"
            text = (f"{what} needs about {format_bytes(needed)} of memory{detail} (available "
                    f"{format_bytes(available)}: {source}; {MAX_BYTES_ENV} sets the limit)")  # fmt: skip
        super().__init__(text)


def format_bytes(n: int | float) -> str:
    """``n`` bytes as ``"1.2 GB"`` (decimal units, 2 significant digits at least)."""
    for unit, scale in (("PB", 1e15), ("TB", 1e12), ("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.1f} {unit}"
    return f"{int(n)} B"


def _address_space_room() -> int | None:
    """Bytes the address-space limit leaves beside what the process maps now, or None."""
    try:
        import resource

        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    except (ImportError, OSError, ValueError):
        return None
    if soft == resource.RLIM_INFINITY:
        return None
    mapped = 0
    try:
        with open("/proc/self/statm", encoding="ascii") as fh:
            mapped = int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        pass
    return max(soft - mapped, 0)


def available_bytes() -> int:
    """The most bytes one request may need.

    Returns
    -------
    int
        ``$MOCAPTENSOR_MAX_BYTES`` if set (a non-negative int, else ValueError naming it);
        otherwise the physical memory (``os.sysconf``), lowered to the room an address-space
        limit leaves. Without either (an unusual platform): no limit (a very large int).
    """
    env = os.environ.get(MAX_BYTES_ENV)
    if env:
        try:
            value = int(env)
        except ValueError:
            raise ValueError(f"{MAX_BYTES_ENV}: expected an int of bytes, got {env!r}") from None
        if value < 0:
            raise ValueError(f"{MAX_BYTES_ENV}: expected an int of bytes >= 0, got {value}")
        return value
    try:
        limit = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        limit = 1 << 62
    room = _address_space_room()
    return limit if room is None else min(limit, room)


def check_bytes(what: str, needed: int, detail: str = "") -> None:
    """Raise :class:`SizeLimitError` when ``needed`` bytes exceed :func:`available_bytes`.

    Parameters
    ----------
    what : str
        What was asked for, the start of the message (``"--frames 1000000000"``).
    needed : int
        The estimate, bytes.
    detail : str
        Inserted after the estimate (e.g. ``" for 30 takes x 62 channels"``).
    """
    available = available_bytes()
    if needed > available:
        raise SizeLimitError(what, int(needed), available, detail)


def recognition_bytes(m: int, n: int, t: int) -> int:
    """Upper estimate of a recognizer over a database of shape (m, n, t), bytes.

    The database and its copies (the caller's, the library's, the device's, the unfoldings of
    the HOSVD: 6 M N T doubles), the T-mode basis and coordinates (2 M N T at most) and the
    fast path's K x K matrices (4 K^2, K = M N).
    """
    k = m * n
    return _DOUBLE * (8 * k * t + 4 * k * k)


def corpus_bytes(
    n_takes: int, n_cells: tuple[int, int], n_rows: int, n_channels: int, n_frames: int = 0
) -> int:
    """Upper estimate of loading a corpus and fitting a recognizer on it, bytes.

    Parameters
    ----------
    n_takes : int
        K, the takes read.
    n_cells : (int, int)
        (M, N): subjects and actions of the tensor.
    n_rows, n_channels : int
        Rows of a feature matrix (the frames, or 2 / 3 with a summary) and its channels D:
        T = n_rows D.
    n_frames : int
        Frames a take is resampled to (even with a summary); default `n_rows`.

    Returns
    -------
    int
        The take vectors (K T doubles) and their copies in the evaluation (two more), one take's
        work while its features are computed (about 8 arrays of n_frames x D), the feature names
        (one string each) and :func:`recognition_bytes` of (M, N, T).
    """
    t = n_rows * n_channels
    work = 8 * max(n_frames, n_rows) * n_channels
    m, n = n_cells
    return _DOUBLE * (3 * n_takes * t + work) + _NAME_BYTES * t + recognition_bytes(m, n, t)


_DEMO_FILE_BYTES = 60_000  # one synthesized walk as BVH (64 frames: 58 kB)


def check_demo_corpus(
    n_people: int, spec: FeatureSpec, folder: str | os.PathLike, what: str = ""
) -> None:
    """Refuse a synthesized gait corpus (``demo``, 3 walks a person) that would not fit.

    Parameters
    ----------
    n_people : int
        People asked for (``--people``); below 1 is a ValueError.
    spec : FeatureSpec
        The features it will be loaded with.
    folder : str or path-like
        Where its BVH files go: their disk space (about 60 kB a file) is checked too.
    what : str
        The start of the message; default ``"--people <n_people>"``.

    Raises
    ------
    SizeLimitError
        Memory (:func:`corpus_bytes` of its 3 n_people takes) or disk space short, stating the
        estimate.
    """
    from .features import feature_channels
    from .mocap.gait_corpus import synthesize_gait_corpus

    if n_people < 1:
        raise ValueError(f"--people: expected an int >= 1, got {n_people}")
    takes = 3 * n_people
    what = what or f"--people {n_people}"
    motion = synthesize_gait_corpus(1, n_frames=2)[0][2]  # its channels, cheaply
    channels = len(feature_channels(motion, spec))
    rows = spec.n_frames if spec.summary is None else (2 if spec.summary == "stats" else 3)
    need = corpus_bytes(takes, (n_people, 3), rows, channels, spec.n_frames)
    check_bytes(what, need, f" for {takes} takes of {rows * channels} features")
    place = Path(folder)
    while not place.exists() and place != place.parent:
        place = place.parent
    free = shutil.disk_usage(place).free
    if takes * _DEMO_FILE_BYTES > free:
        raise SizeLimitError(what, takes * _DEMO_FILE_BYTES, free,
                             f" of disk in {place} for {takes} BVH files", disk=True)  # fmt: skip
