"""Rotation matrices as unit quaternions and rotation vectors, continuous in time."""

from __future__ import annotations

import numpy as np


def _quaternions(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of rotation matrices, shape (..., 4) (Shepperd's method)."""
    m = np.asarray(m, dtype=np.float64)
    tr = np.trace(m, axis1=-2, axis2=-1)
    diag = np.diagonal(m, axis1=-2, axis2=-1)
    q = np.empty(m.shape[:-2] + (4,))
    pick = np.argmax(np.concatenate([tr[..., None], diag], axis=-1), axis=-1)
    for case in range(4):
        sel = pick == case
        if not np.any(sel):
            continue
        r = m[sel]
        if case == 0:
            s = 2.0 * np.sqrt(1.0 + tr[sel])
            v = [(r[:, 2, 1] - r[:, 1, 2]) / s, (r[:, 0, 2] - r[:, 2, 0]) / s,
                 (r[:, 1, 0] - r[:, 0, 1]) / s]  # fmt: skip
            w = 0.25 * s
        else:
            i = case - 1
            j, k = (i + 1) % 3, (i + 2) % 3
            s = 2.0 * np.sqrt(np.maximum(1.0 + r[:, i, i] - r[:, j, j] - r[:, k, k], 0.0))
            v = [None, None, None]
            v[i] = 0.25 * s
            v[j] = (r[:, j, i] + r[:, i, j]) / s
            v[k] = (r[:, k, i] + r[:, i, k]) / s
            w = (r[:, k, j] - r[:, j, k]) / s
        q[sel] = np.stack(np.broadcast_arrays(w, *v), axis=-1)
    return q


def _quaternion_wv(m: np.ndarray, up: int) -> tuple[np.ndarray, np.ndarray]:
    """Scalar part and `up` component of the unit quaternions of rotation matrices."""
    q = _quaternions(m)
    return q[..., 0], q[..., 1 + up]


def _rotvec_sequence(m: np.ndarray) -> np.ndarray:
    """Rotation vectors (axis * angle) of a time series of rotations, continuous in time.

    The quaternion sign is chosen to agree with the previous frame, so the angle may exceed pi
    rather than jump; shape (F, 3, 3) -> (F, 3).
    """
    q = _quaternions(m)
    if q[0, 0] < 0:
        q[0] = -q[0]
    flips = np.cumsum(np.sum(q[1:] * q[:-1], axis=1) < 0) % 2
    q[1:][flips == 1] *= -1.0
    v = q[:, 1:]
    norm = np.linalg.norm(v, axis=1)
    angle = 2.0 * np.arctan2(norm, q[:, 0])
    # angle / norm -> 2 / w as norm -> 0 (small rotations).
    factor = np.where(norm > 1e-12, angle / np.maximum(norm, 1e-300), 2.0 / q[:, 0])
    return v * factor[:, None]



def _quaternion_sequence(m: np.ndarray) -> np.ndarray:
    """Unit quaternions (w, x, y, z) of a time series of rotations, sign-continuous in time.

    Each frame takes the sign that makes its dot product with the previous frame's quaternion
    non-negative; then the whole clip is negated if the mean of w is negative (q and -q are the
    same rotation); shape (F, 3, 3) -> (F, 4).
    """
    q = _quaternions(m)
    flips = np.cumsum(np.sum(q[1:] * q[:-1], axis=1) < 0) % 2
    q[1:][flips == 1] *= -1.0
    if np.mean(q[:, 0]) < 0:
        q = -q
    return q

