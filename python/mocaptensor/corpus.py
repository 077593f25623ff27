"""Person x action x motion tensors built from folders of motion files.

A :class:`Corpus` holds the data tensor ``D`` of shape (M, N, T) (first mode: subjects or another
"who" mode, second mode: actions or styles, third mode: the :func:`~mocaptensor.features.features`
vector of a take) and, for the "every take is a query" protocol, the feature vector of every take
with its labels.
"""

from __future__ import annotations

import csv
import dataclasses
import os
import re
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .features import FeatureSpec, feature_channels, feature_matrix, feature_names
from .limits import SizeLimitError, check_bytes, corpus_bytes
from .mocap.asfamc import read_amc, read_asf
from .mocap.bvh import read_bvh
from .mocap.c3d import _check_same_markers, read_c3d
from .mocap.motion import Motion

__all__ = [
    "BANDAI_CONTENTS",
    "BANDAI_STYLES",
    "Corpus",
    "data_root",
    "load_bandai",
    "load_corpus",
    "load_hdm05",
    "read_motion",
]

#: bandai_dataset1's file names (its MANIFEST.md): content, style and take in the name.
BANDAI_PATTERN = "data/dataset-1_{subject}_{action}_{take}.bvh"
#: Bandai-Namco dataset 1 contents that have all 15 styles (first mode of :func:`load_bandai`).
BANDAI_CONTENTS = (
    "walk",
    "walk-back",
    "walk-left",
    "walk-right",
    "run",
    "dash",
    "bow",
    "bye",
    "byebye",
    "guide",
)
#: The 15 styles, in the order of the dataset's ``cfg/style_label.txt``.
BANDAI_STYLES = (
    "normal",
    "happy",
    "sad",
    "angry",
    "proud",
    "not-confident",
    "masculinity",
    "feminine",
    "childish",
    "old",
    "tired",
    "active",
    "musical",
    "giant",
    "chimpira",
)


@dataclass
class Corpus:
    """A data tensor and the takes it was built from.

    Attributes
    ----------
    tensor : ndarray, shape (M, N, T), float64, C-contiguous
        ``tensor[m, n]`` is the feature vector of subject m doing action n (the mean over its
        takes, or its first take, see ``take``).
    subjects : list of str, length M
    actions : list of str, length N
    cell_takes : list of list of list of str
        ``cell_takes[m][n]``: source paths of the takes that make up ``tensor[m, n]``.
    feature_names : list of str, length T
    spec : FeatureSpec
    take : {"mean", "first"}
    take_vectors : ndarray, shape (K, T)
        Feature vector of every take of the listed subjects and actions, sorted by path.
    take_subjects, take_actions : ndarray of int, shape (K,)
        Indices into `subjects` and `actions`.
    take_paths : list of str, length K
    take_asf : list of str or None, length K
        The ASF skeleton of each AMC take (None for other files); empty when not known.
    skipped : list of (str, str)
        ``(path, reason)`` of every file left out by ``load_corpus(..., skip_bad=True)``, in
        path order; empty otherwise.
    """

    tensor: np.ndarray
    subjects: list[str]
    actions: list[str]
    cell_takes: list[list[list[str]]]
    feature_names: list[str]
    spec: FeatureSpec
    take: str
    take_vectors: np.ndarray
    take_subjects: np.ndarray
    take_actions: np.ndarray
    take_paths: list[str]
    take_asf: list[str | None] = dataclasses.field(default_factory=list)
    skipped: list[tuple[str, str]] = dataclasses.field(default_factory=list)

    @property
    def shape(self) -> tuple[int, int, int]:
        """(M, N, T)."""
        return self.tensor.shape

    @property
    def n_takes(self) -> int:
        """Number of takes K."""
        return self.take_vectors.shape[0]

    def takes(self) -> Iterator[tuple[np.ndarray, str, str]]:
        """Yield ``(vector, subject, action)`` for every take (vector of shape (T,))."""
        for k in range(self.n_takes):
            yield (
                self.take_vectors[k],
                self.subjects[self.take_subjects[k]],
                self.actions[self.take_actions[k]],
            )


def data_root() -> Path | None:
    """Folder holding the real corpora.

    Returns
    -------
    Path or None
        ``$MOCAPTENSOR_DATA`` if set (and non-empty), else ``../shared/data`` next to the
        repository root if that folder exists, else None.
    """
    env = os.environ.get("MOCAPTENSOR_DATA")
    if env:
        return Path(env)
    candidate = Path(__file__).resolve().parents[2].parent / "shared" / "data"
    return candidate if candidate.is_dir() else None


def read_motion(
    path: str | os.PathLike,
    asf: str | os.PathLike | None = None,
    frame_rate: float = 120.0,
) -> Motion:
    """Read a ``.bvh`` or ``.c3d`` file, or an ``.amc`` file (any case) with its ASF skeleton.

    Parameters
    ----------
    path : str or path-like
    asf : str or path-like, optional
        Required for AMC files.
    frame_rate : float
        Frames per second of AMC files (not stored in them).

    Returns
    -------
    Motion
    """
    return _read_motion(path, asf, frame_rate, {})


def _read_motion(
    path: str | os.PathLike, asf: str | os.PathLike | None, frame_rate: float, skeletons: dict
) -> Motion:
    """:func:`read_motion` with a cache of parsed ASF skeletons (keyed by resolved path)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".bvh":
        return read_bvh(path)
    if suffix == ".c3d":
        return read_c3d(path)
    if suffix == ".amc":
        if asf is None:
            raise ValueError(f"{path}: an AMC file needs its ASF skeleton")
        key = str(Path(asf).resolve())
        if key not in skeletons:
            skeletons[key] = read_asf(asf)
        return read_amc(path, skeletons[key], frame_rate)
    raise ValueError(f"{path}: unknown motion file type {suffix!r} (expected .bvh, .amc or .c3d)")


def _pattern_regex(pattern: str) -> re.Pattern:
    out, pos, seen = [], 0, set()
    for m in re.finditer(r"\{([^{}]*)\}", pattern):
        name = m.group(1)
        if not name.isidentifier():
            raise ValueError(f"pattern: field {{{name}}} is not an identifier")
        if name in seen:
            raise ValueError(f"pattern: field {{{name}}} appears twice")
        seen.add(name)
        out.append(re.escape(pattern[pos : m.start()]))
        out.append(f"(?P<{name}>[^/]+?)")
        pos = m.end()
    out.append(re.escape(pattern[pos:]))
    if not {"subject", "action"} <= seen:
        raise ValueError("pattern: needs the fields {subject} and {action}")
    return re.compile("".join(out), flags=re.IGNORECASE)


def _entries_from_pattern(folder: Path, pattern: str, asf: str | None) -> list[dict]:
    regex = _pattern_regex(pattern)
    entries = []
    for path in sorted(p for p in folder.rglob("*") if p.is_file()):
        rel = path.relative_to(folder).as_posix()
        m = regex.fullmatch(rel if "/" in pattern else path.name)
        if m is None:
            continue
        fields = m.groupdict()
        entry = {"path": path, "subject": fields["subject"], "action": fields["action"]}
        if asf is not None:
            entry["asf"] = path.parent / asf.format(**fields)
        entries.append(entry)
    if not entries:
        raise ValueError(f"{folder}: no file matches pattern {pattern!r}")
    return entries


def _entries_from_csv(folder: Path, index_csv: str | os.PathLike) -> list[dict]:
    csv_path = Path(index_csv)
    if not csv_path.is_absolute():
        csv_path = folder / csv_path
    with open(csv_path, newline="", encoding="utf-8") as fh:
        reader = csv.DictReader(fh)
        missing = {"path", "subject", "action"} - set(reader.fieldnames or [])
        if missing:
            raise ValueError(f"{csv_path}:1: missing column(s) {', '.join(sorted(missing))}")
        entries = []
        for line, row in enumerate(reader, start=2):
            if not row["path"] or not row["subject"] or not row["action"]:
                raise ValueError(f"{csv_path}:{line}: empty path, subject or action")
            entry = {
                "path": folder / row["path"],
                "subject": row["subject"],
                "action": row["action"],
            }
            if row.get("asf"):
                entry["asf"] = folder / row["asf"]
            entries.append(entry)
    if not entries:
        raise ValueError(f"{csv_path}: no rows")
    return entries


def _order(requested: Sequence[str] | None, found: list[str], what: str) -> list[str]:
    if requested is None:
        return sorted(set(found))
    requested = list(requested)
    if len(set(requested)) != len(requested):
        raise ValueError(f"{what}: repeated names in {requested}")
    return requested


@dataclass
class _Plan:
    """Which files make a corpus, and its labels: what :func:`load_corpus` (here and in
    :mod:`mocaptensor.distributed`) reads, made by :func:`_plan`, assembled by :func:`_assemble`.

    ``entries`` are ``{"path", "subject", "action"[, "asf"]}`` of the takes of the listed
    subjects and actions, sorted by path.
    """

    folder: Path
    spec: FeatureSpec
    take: str
    entries: list[dict]
    subjects: list[str]
    actions: list[str]

    @property
    def s_index(self) -> dict[str, int]:
        return {s: i for i, s in enumerate(self.subjects)}

    @property
    def a_index(self) -> dict[str, int]:
        return {a: i for i, a in enumerate(self.actions)}


def _selection(
    entries: list[dict], subjects: Sequence[str] | None, actions: Sequence[str] | None
) -> dict:
    """The ``entries``, ``subjects`` and ``actions`` of a :class:`_Plan`: the subjects and
    actions asked for (default: all of `entries`, sorted) and their entries, sorted by path."""
    subject_list = _order(subjects, [e["subject"] for e in entries], "subjects")
    action_list = _order(actions, [e["action"] for e in entries], "actions")
    s_set, a_set = set(subject_list), set(action_list)
    entries = sorted(
        (e for e in entries if e["subject"] in s_set and e["action"] in a_set),
        key=lambda e: str(e["path"]),
    )
    return {"entries": entries, "subjects": subject_list, "actions": action_list}


def _plan(
    folder: str | os.PathLike,
    pattern: str | None,
    index_csv: str | os.PathLike | None,
    spec: FeatureSpec | None,
    take: str,
    subjects: Sequence[str] | None,
    actions: Sequence[str] | None,
    asf: str | None,
) -> _Plan:
    """:func:`load_corpus`'s arguments checked and its files found (none read yet)."""
    folder = Path(folder)
    if (pattern is None) == (index_csv is None):
        raise ValueError("give exactly one of pattern and index_csv")
    if take not in ("mean", "first"):
        raise ValueError(f"take must be 'mean' or 'first', got {take!r}")
    spec = FeatureSpec() if spec is None else spec
    if pattern is not None:
        entries = _entries_from_pattern(folder, pattern, asf)
    else:
        assert index_csv is not None  # exactly one of the two (checked above)
        entries = _entries_from_csv(folder, index_csv)
    return _Plan(folder, spec, take, **_selection(entries, subjects, actions))


def _assemble(
    plan: _Plan,
    vectors: np.ndarray | Sequence[np.ndarray],
    names: list[str],
    skipped: list[tuple[str, str]],
) -> Corpus:
    """The corpus of a plan from the feature vectors of its entries, (K, T) or K of (T,),
    after the `skipped` files (ValueError naming the cells left without a take)."""
    note = ""
    if skipped:
        note = f" after skipping {len(skipped)} bad file(s), the first: {skipped[0][1]}"
    cells = _cells(plan, note)
    take_vectors = np.ascontiguousarray(vectors if isinstance(vectors, np.ndarray)
                                        else np.stack(vectors))  # fmt: skip
    s_index, a_index, entries = plan.s_index, plan.a_index, plan.entries
    m, n, t = len(plan.subjects), len(plan.actions), take_vectors.shape[1]
    tensor = np.empty((m, n, t))
    cell_takes: list[list[list[str]]] = [[[] for _ in range(n)] for _ in range(m)]
    for (i, j), ks in cells.items():
        ks = ks if plan.take == "mean" else ks[:1]
        tensor[i, j] = take_vectors[ks].mean(axis=0)
        cell_takes[i][j] = [str(entries[k]["path"]) for k in ks]
    return Corpus(
        tensor=np.ascontiguousarray(tensor),
        subjects=plan.subjects,
        actions=plan.actions,
        cell_takes=cell_takes,
        feature_names=names,
        spec=plan.spec,
        take=plan.take,
        take_vectors=take_vectors,
        take_subjects=np.array([s_index[e["subject"]] for e in entries], dtype=np.intp),
        take_actions=np.array([a_index[e["action"]] for e in entries], dtype=np.intp),
        take_paths=[str(e["path"]) for e in entries],
        take_asf=[str(e["asf"]) if e.get("asf") else None for e in entries],
        skipped=skipped,
    )


def load_corpus(
    folder: str | os.PathLike,
    pattern: str | None = None,
    index_csv: str | os.PathLike | None = None,
    spec: FeatureSpec | None = None,
    take: str = "mean",
    subjects: Sequence[str] | None = None,
    actions: Sequence[str] | None = None,
    asf: str | None = None,
    frame_rate: float = 120.0,
    skip_bad: bool = False,
) -> Corpus:
    """Build a corpus from a folder of BVH, ASF/AMC or C3D files.

    Parameters
    ----------
    folder : str or path-like
        Searched recursively (with `pattern`) or the base of the CSV's relative paths.
    pattern : str, optional
        File name pattern with named fields, e.g. ``"HDM_{subject}_{action}_{take}_120.amc"`` or
        ``"{subject}_{action}.bvh"``; ``{subject}`` and ``{action}`` are required, other fields are
        ignored. Matched case-insensitively against the file name, or against the path relative to
        `folder` if the pattern contains ``/``. A field matches one or more characters other than
        ``/`` (as few as possible).
    index_csv : str or path-like, optional
        CSV (relative to `folder` unless absolute) with columns ``path,subject,action`` and
        optionally ``asf``; paths relative to `folder`. Exactly one of `pattern` and `index_csv`.
    spec : FeatureSpec, optional
        Feature parameters; default ``FeatureSpec()``. With ``phase="xcorr"`` every take is aligned
        to the first take in path order.
    take : {"mean", "first"}
        How several takes of one (subject, action) cell make its tensor fibre: the mean of their
        feature vectors (which are time-normalized), or the first take in path order.
    subjects, actions : sequence of str, optional
        Which subjects and actions, in this order; default all found, sorted. Takes of others are
        ignored.
    asf : str, optional
        For AMC files found by `pattern`: the ASF file name relative to the AMC's folder, with the
        pattern's fields, e.g. ``"HDM_{subject}.asf"``.
    frame_rate : float
        Frames per second of AMC files.
    skip_bad : bool
        False (default): the first bad file (unreadable, malformed, or with other channels or
        markers than the first good one) raises its ValueError. True: such files are left out
        and listed in ``Corpus.skipped`` with the reason; the subjects and actions (unless
        given) are those of the good files; a cell left with no take, or no good file at all,
        is still an error.

    Returns
    -------
    Corpus
        ``tensor`` of shape (len(subjects), len(actions), n_frames * D).

    Raises
    ------
    ValueError
        No matching file, a (subject, action) cell with no take (named), takes with different
        channels, C3D takes with different markers (the two files and the first differing
        marker), or a malformed file (file and line). ``mocaptensor.limits.SizeLimitError`` (a
        ValueError stating the estimate) when the features and a recognizer on them would need
        more memory than is available (checked after the first file is read, before any feature
        is computed).
    """
    plan = _plan(folder, pattern, index_csv, spec, take, subjects, actions, asf)
    if not skip_bad:  # an empty cell before any file is read (with skip_bad: after)
        _cells(plan)
    spec = plan.spec
    skeletons: dict = {}
    vectors: list[np.ndarray] = []
    kept: list[dict] = []
    skipped: list[tuple[str, str]] = []
    names: list[str] | None = None
    first: object = None  # the path of the first good take
    reference = None
    markers: tuple[str, list[str]] | None = None  # the first C3D take's path and marker labels
    for e in plan.entries:
        try:
            motion = _read_motion(e["path"], e.get("asf"), frame_rate, skeletons)
            if Path(e["path"]).suffix.lower() == ".c3d":
                markers = markers or (str(e["path"]), motion.skeleton.joint_names)
                _check_same_markers(str(e["path"]), motion.skeleton.joint_names, *markers)
            if names is None:  # before the first feature vector: would the corpus fit?
                _check_size(plan, motion)
            these = feature_names(motion, spec)
            if names is None:
                names, first = these, e["path"]
            elif these != names:
                raise ValueError(
                    f"{e['path']}: its features ({len(these)}) differ from those of "
                    f"{first} ({len(names)}): channels do not match"
                )
            if spec.phase == "xcorr" and reference is None:
                reference = feature_matrix(motion, dataclasses.replace(spec, phase=None))
            vector = feature_matrix(motion, spec, reference).ravel()
        except (ValueError, OSError) as err:
            if not skip_bad or isinstance(err, SizeLimitError):
                raise
            skipped.append((str(e["path"]), _reason(err)))
            continue
        vectors.append(vector)
        kept.append(e)
    if skipped:
        if not kept:
            raise ValueError(f"{plan.folder}: all {len(plan.entries)} files are bad; the first: "
                             f"{skipped[0][1]}")  # fmt: skip
        # subjects and actions not asked for: those of the good files
        plan = dataclasses.replace(plan, **_selection(kept, subjects, actions))
    # names is None only when no take was read: then _assemble refuses the empty vectors
    return _assemble(plan, vectors, names or [], skipped)


def _cells(plan: _Plan, note: str = "") -> dict[tuple[int, int], list[int]]:
    """(subject, action) -> the indices of its entries; ValueError naming the empty cells."""
    s_index, a_index = plan.s_index, plan.a_index
    cells: dict[tuple[int, int], list[int]] = {}
    for k, e in enumerate(plan.entries):
        cells.setdefault((s_index[e["subject"]], a_index[e["action"]]), []).append(k)
    missing = [f"({s!r}, {a!r})" for s, i in s_index.items() for a, j in a_index.items()
               if (i, j) not in cells]  # fmt: skip
    if missing:
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        raise ValueError(
            f"{plan.folder}: no take for (subject, action) {', '.join(missing[:5])}{more}{note}"
        )
    return cells


def _reason(err: Exception) -> str:
    """One line saying why a file is bad (its ValueError, or an OSError's file and reason)."""
    if isinstance(err, OSError) and err.filename:
        return f"{err.filename}: {err.strerror}"
    return str(err)


def _check_size(plan: _Plan, motion: Motion) -> None:
    """SizeLimitError when the plan's features (`motion`'s channels) and a recognizer on them
    would not fit."""
    spec, n_takes, cells = plan.spec, len(plan.entries), (len(plan.subjects), len(plan.actions))
    channels = len(feature_channels(motion, spec))
    rows = spec.n_frames if spec.summary is None else (2 if spec.summary == "stats" else 3)
    need = corpus_bytes(n_takes, cells, rows, channels, spec.n_frames)
    what = f"{plan.folder}: {n_takes} takes of {spec.n_frames} frames x {channels} channels"
    check_bytes(what, need, f" for T = {rows * channels} features a take")


def _default_root(root: str | os.PathLike | None, name: str) -> Path:
    if root is not None:
        return Path(root)
    base = data_root()
    if base is None:
        raise FileNotFoundError(f"{name}: no data folder (set MOCAPTENSOR_DATA or pass root=)")
    return base / name


def load_hdm05(
    root: str | os.PathLike | None = None, spec: FeatureSpec | None = None, take: str = "mean"
) -> Corpus:
    """The HDM05 subset: 5 subjects x 11 actions, each clip with its subject's own ASF.

    Parameters
    ----------
    root : str or path-like, optional
        The ``hdm05_subset`` folder; default ``data_root() / "hdm05_subset"``.
    spec : FeatureSpec, optional
    take : {"mean", "first"}

    Returns
    -------
    Corpus
        Subjects ``bd bk dg mm tr``; actions in ``class_id`` order (``depositFloorR`` ...
        ``throwBasketball``); shape (5, 11, T).
    """
    root = _default_root(root, "hdm05_subset")
    index = root / "index.csv"
    with open(index, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    if not rows or "class_id" not in rows[0]:
        raise ValueError(f"{index}:1: expected a class_id column")
    by_class = sorted({(int(r["class_id"]), r["action"]) for r in rows})
    actions = [a for _, a in by_class]
    return load_corpus(root, index_csv=index, spec=spec, take=take, actions=actions)


def load_bandai(
    root: str | os.PathLike | None = None,
    spec: FeatureSpec | None = None,
    take: str = "mean",
    contents: Sequence[str] = BANDAI_CONTENTS,
    styles: Sequence[str] = BANDAI_STYLES,
) -> Corpus:
    """Bandai-Namco motion dataset 1 as a content x style corpus.

    The files carry no actor label, so the first mode is the content (``walk`` ... ``guide``,
    :data:`BANDAI_CONTENTS`) and the second the style (:data:`BANDAI_STYLES`); ``walk`` has two
    takes per style.

    Parameters
    ----------
    root : str or path-like, optional
        The ``bandai_dataset1`` folder; default ``data_root() / "bandai_dataset1"``.
    spec : FeatureSpec, optional
    take : {"mean", "first"}
    contents, styles : sequence of str

    Returns
    -------
    Corpus
        ``subjects`` = contents, ``actions`` = styles; shape (10, 15, T) by default.
    """
    root = _default_root(root, "bandai_dataset1")
    return load_corpus(
        root,
        pattern=BANDAI_PATTERN,
        spec=spec,
        take=take,
        subjects=contents,
        actions=styles,
    )
