"""Large synthetic gait corpora on disk: M people x N manners x takes BVH files, by seed.

The demo's synthesizer (:mod:`.gait_corpus`) grown to any size, the workload of the scaling
benchmarks (``mocaptensor benchmark``, ``benchmarks/bench_distributed.py``,
``benchmarks/bench_reading.py``): person ``p`` has the style of ``synthesize_gait_corpus``'s
person ``p``; the manners are the four emotions of :data:`~.gait_corpus.EMOTIONS` (``normal``,
``sad``, ``happy``, ``angry``) followed by random modulations of the same fields
(``manner05``, ``manner06``, ...); a take differs from the other takes of its cell by its start
phase and noise. Take 1 of an emotion is the demo corpus's walk (same seed, same person), so the
demo corpus is a corner of every large one.

Every file depends only on ``(seed, person, manner, take)``: a corpus with more people, manners
or takes holds the smaller one's files unchanged.
"""

from __future__ import annotations

import csv
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .bvh import write_bvh
from .gait_corpus import _EMOTION_FIELDS, EMOTIONS, _person_style, _synthesize_gait
from .motion import Motion

__all__ = ["LargeCorpus", "manner", "manner_names", "synthesize_take", "write_large_corpus"]

# spread of the random manners around a normal walk: log-normal factors for amplitudes, tempo
# and bounce, degrees for the posture offsets (of the order of the emotions' own differences)
_MANNER_SPREAD = {"legs": 0.2, "arms": 0.35, "pelvis": 0.25, "tempo": 0.12, "spine": 6.0,
                  "neck": 9.0, "abduction": 5.0, "elbow": 12.0, "bounce": 0.35}  # fmt: skip
_FACTORS = {"legs", "arms", "pelvis", "tempo", "bounce"}


def manner_names(n_manners: int) -> list[str]:
    """The first ``n_manners`` manners: the emotions, then ``manner05``, ``manner06``, ..."""
    if n_manners < 1:
        raise ValueError(f"n_manners: expected an int >= 1, got {n_manners}")
    named = list(EMOTIONS)
    return [named[n] if n < len(named) else f"manner{n + 1:02d}" for n in range(n_manners)]


def manner(n: int, seed: int = 0) -> dict[str, float]:
    """Manner ``n`` (0-based) as an emotion-style modulation (the fields of ``EMOTIONS``)."""
    named = list(EMOTIONS)
    if n < len(named):
        return dict(EMOTIONS[named[n]])
    rng = np.random.default_rng([seed, 7919, n])  # 7919: apart from the people's streams
    draw = rng.normal(size=len(_EMOTION_FIELDS))
    return {
        f: float(np.exp(_MANNER_SPREAD[f] * z)) if f in _FACTORS else float(_MANNER_SPREAD[f] * z)
        for f, z in zip(_EMOTION_FIELDS, draw)
    }


def synthesize_take(
    person: int,
    manner_index: int,
    take: int,
    n_frames: int = 64,
    n_cycles: float = 2.0,
    seed: int = 0,
    noise_deg: float = 0.5,
) -> Motion:
    """One walk: 0-based ``person`` and ``manner_index``, 1-based ``take``.

    Take 1 of an emotion is ``synthesize_gait_corpus``'s walk of that person and emotion.
    """
    style = _person_style(np.random.default_rng([seed, person]))
    stream = [seed, person, 1 + manner_index] + ([] if take == 1 else [take])
    rng = np.random.default_rng(stream)
    return _synthesize_gait(style, manner(manner_index, seed), n_frames, n_cycles, rng, noise_deg)


@dataclass
class LargeCorpus:
    """What :func:`write_large_corpus` wrote.

    Attributes
    ----------
    folder : Path
    paths : list of Path
        The BVH files, person-major, then manner, then take.
    index : Path
        ``index.csv`` (``path,subject,action,take``), for ``load_corpus(folder,
        index_csv="index.csv")`` or ``--index index.csv``.
    pattern : str
        The same files as a ``load_corpus`` pattern.
    n_bytes : int
        Total size of the BVH files.
    """

    folder: Path
    paths: list[Path]
    index: Path
    pattern: str
    n_bytes: int


def write_large_corpus(
    folder: str | os.PathLike,
    n_people: int,
    n_manners: int,
    n_takes: int = 1,
    n_frames: int = 64,
    n_cycles: float = 2.0,
    seed: int = 0,
    noise_deg: float = 0.5,
    progress: bool = False,
) -> LargeCorpus:
    """Write ``n_people x n_manners x n_takes`` BVH walks as ``<person>/<manner>_<take>.bvh``.

    Parameters
    ----------
    folder : str or path-like
        Created if needed; one sub-folder per person.
    n_people, n_manners, n_takes : int
        People ``person01`` ... (zero-padded to the widest number), manners
        (:func:`manner_names`), takes ``01`` ...
    n_frames, n_cycles, seed, noise_deg
        As in :func:`~mocaptensor.mocap.gait_corpus.synthesize_gait_corpus`.
    progress : bool
        A :mod:`tqdm` bar over the files.

    Returns
    -------
    LargeCorpus
        The files, the index CSV, the pattern and the bytes written.
    """
    if n_people < 1 or n_takes < 1:
        raise ValueError(f"n_people and n_takes: expected ints >= 1, got {n_people}, {n_takes}")
    manners = manner_names(n_manners)
    folder = Path(folder)
    width = max(2, len(str(n_people)))
    cells = [(p, m, t) for p in range(n_people) for m in range(n_manners)
             for t in range(1, n_takes + 1)]  # fmt: skip
    if progress:
        from tqdm.auto import tqdm

        cells = tqdm(cells, desc="write corpus", unit="file")
    paths, rows, n_bytes = [], [], 0
    for p, m, t in cells:
        person = f"person{p + 1:0{width}d}"
        path = folder / person / f"{manners[m]}_{t:02d}.bvh"
        path.parent.mkdir(parents=True, exist_ok=True)
        write_bvh(path, synthesize_take(p, m, t, n_frames, n_cycles, seed, noise_deg))
        n_bytes += path.stat().st_size
        paths.append(path)
        rows.append((path.relative_to(folder).as_posix(), person, manners[m], f"{t:02d}"))
    index = folder / "index.csv"
    with open(index, "w", newline="", encoding="utf-8") as fh:
        writer = csv.writer(fh)
        writer.writerow(("path", "subject", "action", "take"))
        writer.writerows(rows)
    return LargeCorpus(folder, paths, index, "{subject}/{action}_{take}.bvh", n_bytes)
