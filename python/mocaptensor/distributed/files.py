"""Motion files featurized on a Dask cluster: a feature matrix, and a corpus."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .scheduling import _map_chunks

if TYPE_CHECKING:
    from distributed import Client, Future

    from ..corpus import Corpus
    from ..features import FeatureSpec
    from ..mocap.motion import Motion


@dataclass
class Featurized:
    """Result of :func:`featurize`.

    Attributes
    ----------
    matrix : ndarray, shape (K, T)
        One feature vector per file read, in the order given.
    paths : list of str, length K
        The files of the rows.
    skipped : list of (str, str)
        ``(file, message)`` of each bad file left out (``skip_bad=True``).
    """

    matrix: np.ndarray
    paths: list[str]
    skipped: list[tuple[str, str]] = field(default_factory=list)


def _featurize_files(
    files: list[tuple[str, str | None]],
    spec: FeatureSpec,
    frame_rate: float,
    reference: np.ndarray | None,
) -> tuple[list[tuple[Any, ...]], float]:
    """Task: ``(vector, channels, markers or None, None)`` per readable file, ``(None, None,
    None, message)`` per bad one, and the seconds taken."""
    from ..corpus import _read_motion, _reason
    from ..features import feature_channels, feature_matrix

    t0 = time.perf_counter()
    skeletons: dict = {}
    out: list[tuple[Any, ...]] = []
    for path, asf in files:
        try:
            motion = _read_motion(path, asf, frame_rate, skeletons)
            vector = feature_matrix(motion, spec, reference).ravel()
            channels = feature_channels(motion, spec)
        except (ValueError, OSError) as e:
            message = _reason(e)
            message = message if path in message else f"{path}: {message}"
            out.append((None, None, None, message))
            continue
        c3d = Path(path).suffix.lower() == ".c3d"
        out.append((vector, channels, motion.skeleton.joint_names if c3d else None, None))
    return out, time.perf_counter() - t0


def featurize(
    client: Client,
    files: Sequence[str | os.PathLike],
    spec: FeatureSpec | None = None,
    *,
    asf: str | os.PathLike | Sequence[str | os.PathLike | None] | None = None,
    frame_rate: float = 120.0,
    skip_bad: bool = False,
    progress: bool = False,
    chunk_size: int | None = None,
) -> Featurized:
    """Feature vectors of many motion files, read and computed on a Dask cluster.

    Only the feature matrix comes back to the client (filled as the tasks finish); the motions
    stay on the workers for the length of a task.

    Parameters
    ----------
    client : distributed.Client
    files : sequence of path-like
        BVH, C3D or AMC files (AMC with ``asf``).
    spec : FeatureSpec, optional
        Default ``FeatureSpec()``. With ``phase="xcorr"`` every take is aligned to the first
        readable file's features.
    asf : path-like or sequence of (path-like or None), optional
        The ASF skeleton of the AMC files: one for all, or one per file.
    frame_rate : float
        Frames per second of AMC files.
    skip_bad : bool
        False (default): the first bad file stops the run with a ValueError naming it (file and
        line, the reader's message). True: bad files are left out and listed in ``skipped``.
    progress : bool
        A :mod:`tqdm` bar over the files.
    chunk_size : int, optional
        Files per task (default: from a probe file, see the Chunks note of mocaptensor.distributed).

    Returns
    -------
    Featurized
        ``matrix`` (K, T), ``paths``, ``skipped``.

    Raises
    ------
    ValueError
        A bad file (unless ``skip_bad``), files whose channels or C3D markers differ from the
        first file's, or no readable file.
    """
    import dataclasses

    from ..features import FeatureSpec, feature_matrix

    from ..corpus import _read_motion
    from ..mocap.c3d import _check_same_markers

    spec = FeatureSpec() if spec is None else spec
    paths = [str(f) for f in files]
    if not paths:
        raise ValueError("files: no motion file given")
    asfs = [None if a is None else str(a) for a in (
        asf if isinstance(asf, (list, tuple)) else [asf] * len(paths))]  # fmt: skip
    if len(asfs) != len(paths):
        raise ValueError(f"asf: expected one per file ({len(paths)}), got {len(asfs)}")
    reference = None
    if spec.phase == "xcorr":  # the first readable file's features, as load_corpus aligns them
        for path, a in zip(paths, asfs):
            try:
                motion = _read_motion(path, a, frame_rate, {})
            except (ValueError, OSError):
                if skip_bad:
                    continue
                raise
            reference = feature_matrix(motion, dataclasses.replace(spec, phase=None))
            break
    pairs = list(zip(paths, asfs))
    state: dict[str, Any] = {"matrix": None}  # the matrix, the first take's path and channels
    bad: dict[int, str] = {}

    def submit(_: int, a: int, b: int, probe: bool) -> Future:
        return client.submit(_featurize_files, pairs[a:b], spec, frame_rate, reference)

    def keep(_: int, a: int, records: list[tuple[Any, ...]]) -> None:
        for k, (vector, channels, markers, message) in enumerate(records, start=a):
            if message is not None:
                if not skip_bad:
                    raise ValueError(f"{message} (stopped at this file; skip_bad=True, or "
                                     "--skip-bad, leaves bad files out)")  # fmt: skip
                bad[k] = message
                continue
            if state["matrix"] is None:
                state.update(matrix=np.empty((len(paths), len(vector))), path=paths[k],
                             channels=channels, n=len(vector))  # fmt: skip
            try:  # as load_corpus: the first good take's channels and markers for all
                if channels != state["channels"] or len(vector) != state["n"]:
                    raise ValueError(
                        f"{paths[k]}: its features ({len(vector)}) differ from those of "
                        f"{state['path']} ({state['n']}): channels do not match"
                    )
                if markers is not None:
                    state.setdefault("markers", (paths[k], markers))
                    _check_same_markers(paths[k], markers, *state["markers"])
            except ValueError as e:
                if not skip_bad:
                    raise
                bad[k] = str(e)
                continue
            state["matrix"][k] = vector

    _map_chunks(client, submit, [len(pairs)], chunk_size, progress, "featurize", "file", keep)
    if state["matrix"] is None:
        raise ValueError(f"files: no readable motion file among {len(paths)} ({bad[0]})")
    good = [k for k in range(len(paths)) if k not in bad]
    matrix = state["matrix"] if not bad else state["matrix"][good]
    return Featurized(matrix, [paths[k] for k in good], [(paths[k], bad[k]) for k in sorted(bad)])


def load_corpus(
    client: Client,
    folder: str | os.PathLike,
    pattern: str | None = None,
    index_csv: str | os.PathLike | None = None,
    spec: FeatureSpec | None = None,
    take: str = "mean",
    subjects: Sequence[str] | None = None,
    actions: Sequence[str] | None = None,
    asf: str | None = None,
    frame_rate: float = 120.0,
    *,
    skip_bad: bool = False,
    progress: bool = False,
) -> Corpus:
    """:func:`mocaptensor.load_corpus` with the files featurized on a Dask cluster.

    The same corpus as in one process (same tensor, takes and order). ``skip_bad=True`` leaves
    bad files out (``Corpus.skipped`` lists them with the reason); a cell left with no take is
    then the usual ValueError naming it.

    Parameters
    ----------
    client : distributed.Client
    folder, pattern, index_csv, spec, take, subjects, actions, asf, frame_rate
        As in :func:`mocaptensor.load_corpus`.
    skip_bad, progress
        As in :func:`featurize`.

    Returns
    -------
    Corpus
    """
    from ..corpus import _assemble, _cells, _check_size, _plan
    from ..features import feature_names

    plan = _plan(folder, pattern, index_csv, spec, take, subjects, actions, asf)
    _cells(plan)  # every cell has a file, before any work
    first = _first_motion(plan.entries, frame_rate, skip_bad)  # the size check, the names
    _check_size(plan, first)
    feats = featurize(client, [e["path"] for e in plan.entries], plan.spec,
                      asf=[e.get("asf") for e in plan.entries], frame_rate=frame_rate,
                      skip_bad=skip_bad, progress=progress)  # fmt: skip
    if feats.skipped:  # the subjects and actions stay those of all the files
        kept = set(feats.paths)
        plan = replace(plan, entries=[e for e in plan.entries if str(e["path"]) in kept])
    return _assemble(plan, feats.matrix, feature_names(first, plan.spec), feats.skipped)


def _first_motion(entries: list[dict], frame_rate: float, skip_bad: bool) -> Motion:
    """The first entry's motion (with skip_bad, the first readable one's)."""
    from ..corpus import _read_motion

    for e in entries:
        try:
            return _read_motion(e["path"], e.get("asf"), frame_rate, {})
        except (ValueError, OSError):
            if not skip_bad or e is entries[-1]:
                raise
    raise ValueError("entries: none")
