"""Stick-figure and confusion-matrix pictures (matplotlib, Agg backend, PNG files)."""

from __future__ import annotations

import os
import textwrap
from collections.abc import Sequence
from typing import Any

import numpy as np

from .features import FeatureSpec, heading_joint
from .features.spec import _UP
from .mocap.motion import Motion

__all__ = ["plot_confusion", "render_side_by_side"]

TITLE_POINTS = 11.0  # font size of a confusion plot's title


def _pyplot() -> Any:
    try:
        import matplotlib
    except ImportError:
        raise ImportError(
            "drawing needs matplotlib, an optional dependency: pip install 'mocaptensor[plot]'"
        ) from None

    matplotlib.use("Agg", force=False)  # no display needed; keeps an already chosen backend
    import matplotlib.pyplot as plt

    return plt


def _side_view(points: np.ndarray, root: np.ndarray, up: int) -> tuple[np.ndarray, np.ndarray]:
    """Project (F, P, 3) points on a vertical plane seen from the side.

    The horizontal axis is the main direction of the root's travel (shape (F, 3)), or, for a motion
    on the spot, the main direction in which the points move. Returns horizontal and vertical
    coordinates, each of shape (F, P).
    """
    ground = [a for a in range(3) if a != up]
    travel = root[:, ground] - root[:, ground].mean(axis=0)
    height = np.ptp(points[..., up]) + 1e-12
    if np.ptp(travel, axis=0).max() > 0.1 * height:
        flat = travel
    else:
        flat = (points[..., ground] - points[..., ground].mean(axis=0)).reshape(-1, 2)
    _, _, vt = np.linalg.svd(flat, full_matrices=False)
    axis = vt[0] if (travel[-1] - travel[0]) @ vt[0] >= 0 else -vt[0]  # travel to the right
    return points[..., ground] @ axis, points[..., up]


def render_side_by_side(
    motion_a: Motion,
    motion_b: Motion,
    path: str | os.PathLike,
    titles: Sequence[str] = ("A", "B"),
    n_frames: int = 6,
    up_axis: str = "y",
    in_place: bool = True,
) -> None:
    """Draw two motions as rows of stick figures, like figures 2 and 3 of the paper.

    Parameters
    ----------
    motion_a, motion_b : Motion
    path : str or path-like
        PNG file to write.
    titles : (str, str)
        Row titles.
    n_frames : int
        Figures per row, at evenly spaced times from the first to the last frame.
    up_axis : {"x", "y", "z"}
        Vertical axis of the motions' world frame.
    in_place : bool
        Subtract the root's horizontal position, so the figures walk on the spot.
    """
    if n_frames < 1:
        raise ValueError(f"n_frames must be >= 1, got {n_frames}")
    if len(titles) != 2:
        raise ValueError(f"titles: expected two strings, got {len(titles)}")
    if up_axis not in _UP:
        raise ValueError(f"up_axis must be 'x', 'y' or 'z', got {up_axis!r}")
    up = _UP[up_axis]
    plt = _pyplot()
    fig, axes = plt.subplots(2, n_frames, figsize=(1.8 * n_frames, 4.4), squeeze=False)
    for row, (motion, title) in enumerate(zip((motion_a, motion_b), titles)):
        pts = motion.positions(end_sites=True)  # (F, P, 3)
        # Joints above the heading joint (a constant joint_Root above Hips) are not drawn.
        top = heading_joint(motion, FeatureSpec(up_axis=up_axis))
        above = set()
        p = motion.skeleton.joints[top].parent
        while p >= 0:
            above.add(p)
            p = motion.skeleton.joints[p].parent
        segs = [(i, j) for i, j in motion.skeleton.segments(end_sites=True) if i not in above]
        keep = sorted({k for s in segs for k in s} | {top})
        h, v = _side_view(pts[:, keep], pts[:, top], up)
        if in_place:
            h = h - h[:, keep.index(top)][:, None]
        pos = {k: n for n, k in enumerate(keep)}
        segs = [(pos[i], pos[j]) for i, j in segs]
        pick = np.linspace(0, motion.n_frames - 1, n_frames).round().astype(int)
        pad = 0.05 * (np.ptp(v) + 1e-9)
        for col, f in enumerate(pick):
            ax = axes[row, col]
            for i, j in segs:
                ax.plot([h[f, i], h[f, j]], [v[f, i], v[f, j]], color="tab:blue", lw=1.5)
            ax.plot(h[f], v[f], "o", color="tab:red", ms=2)
            ax.set_xlim(h.min() - pad, h.max() + pad)
            ax.set_ylim(v.min() - pad, v.max() + pad)
            ax.set_aspect("equal")
            ax.set_xticks([])
            ax.set_yticks([])
            ax.set_title(f"{f / motion.frame_rate:.2f} s", fontsize=8)
        axes[row, 0].set_ylabel(title)
    fig.tight_layout()
    fig.savefig(os.fspath(path), dpi=100)
    plt.close(fig)


def plot_confusion(
    matrix: np.ndarray,
    labels: Sequence[str],
    path: str | os.PathLike,
    title: str = "",
) -> None:
    """Draw a confusion matrix with counts in the cells.

    Parameters
    ----------
    matrix : ndarray, shape (K, K)
        ``matrix[i, j]``: how often true class i was recognized as j.
    labels : sequence of str, length K
    path : str or path-like
        PNG file to write.
    title : str
    """
    m = np.asarray(matrix, dtype=np.float64)
    if m.ndim != 2 or m.shape[0] != m.shape[1]:
        raise ValueError(f"matrix: expected shape (K, K), got {m.shape}")
    if len(labels) != m.shape[0]:
        raise ValueError(f"labels: expected {m.shape[0]}, got {len(labels)}")
    plt = _pyplot()
    k = m.shape[0]
    size = 1.2 + 0.45 * k
    width = max(size + 1.0, 4.0)
    fig, ax = plt.subplots(figsize=(width, size + 0.4))
    im = ax.imshow(m, cmap="Blues", vmin=0.0)
    fig.colorbar(im, ax=ax, fraction=0.046, pad=0.04)
    ax.set_xticks(range(k), labels, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(k), labels, fontsize=8)
    ax.set_xlabel("recognized")
    ax.set_ylabel("true")
    if title:
        # a title longer than the figure is wide is wrapped (about 0.55 em a character)
        chars = max(12, int(0.8 * width * 72 / (0.55 * TITLE_POINTS)))
        ax.set_title("\n".join(textwrap.wrap(title, chars)), fontsize=TITLE_POINTS)
    top = m.max() if m.size else 0.0
    for i in range(k):
        for j in range(k):
            text = f"{m[i, j]:g}"
            ax.text(j, i, text, ha="center", va="center", fontsize=7,
                    color="white" if m[i, j] > 0.5 * top else "black")  # fmt: skip
    fig.tight_layout()
    # the saved area grows to hold every label and the title, so nothing is cut off
    fig.savefig(os.fspath(path), dpi=100, bbox_inches="tight", pad_inches=0.1)
    plt.close(fig)
