"""Peer implementations of the recognizer that benchmarks compare against.

* :func:`tensorly_recognition_scores`: the paper's algorithm as a user would
  first write it with TensorLy (``tensorly.unfold``, one NumPy SVD per
  unfolding, ``tensorly.tenalg.multi_mode_dot``), with the same ranks, sign
  alignment and criteria as :func:`mocaptensor.testing.reference.recognition_scores`.
* :func:`numpy_recognition_scores`: the plain NumPy reference itself.
* :func:`make_database`: a synthetic but realistic motion database.

The reference module is loaded from its file, so this module works without the
compiled extension of the package.
"""

from __future__ import annotations

import importlib.util
import pathlib
import sys

import numpy as np
import tensorly as tl
from tensorly.tenalg import multi_mode_dot

__all__ = ["make_database", "numpy_recognition_scores", "tensorly_recognition_scores"]

_REFERENCE_PATH = (
    pathlib.Path(__file__).resolve().parent.parent
    / "python"
    / "mocaptensor"
    / "testing"
    / "reference.py"
)


def _load_reference():
    name = "_mocaptensor_reference_file"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, _REFERENCE_PATH)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


reference = _load_reference()


def _largest_entry_positive(u):
    idx = np.argmax(np.abs(u), axis=0)
    signs = np.sign(u[idx, np.arange(u.shape[1])])
    signs[signs == 0] = 1.0
    return u * signs


def tensorly_recognition_scores(D, query, criterion="relative", floor=1e-12, rank_tol=1e-10):
    """Scores ``E`` (M, N) of one query, written with TensorLy.

    Parameters
    ----------
    D : array_like, shape (M, N, T)
        Motion database.
    query : array_like, shape (T,)
        Motion to recognize.
    criterion : {"relative", "frobenius"}, optional
    floor : float, optional
    rank_tol : float, optional
        As in :func:`mocaptensor.testing.reference.recognition_scores`.

    Returns
    -------
    E : ndarray, shape (M, N)
    """
    D = tl.tensor(np.asarray(D, dtype=np.float64))
    query = np.asarray(query, dtype=np.float64)
    M, N, T = D.shape
    if query.shape != (T,):
        raise ValueError(f"query must have shape ({T},), got {query.shape}")
    if criterion not in ("relative", "frobenius"):
        raise ValueError(f"unknown criterion {criterion!r}")

    # 1-2. HOSVD of the database.
    factors, ranks = [], []
    for mode in range(3):
        U, S, _ = np.linalg.svd(tl.unfold(D, mode), full_matrices=False)
        r = int(np.sum(S > rank_tol * S[0]))
        ranks.append(r)
        factors.append(_largest_entry_positive(U[:, :r]))
    Z = multi_mode_dot(D, factors, modes=[0, 1, 2], transpose=True)
    mask = np.abs(Z) > floor * np.max(np.abs(Z))

    # 3-4. Substitute the query into every cell and recompute the core.
    E = np.zeros((M, N))
    for i in range(M):
        for j in range(N):
            D_new = D.copy()
            D_new[i, j, :] = query
            new_factors = []
            for mode in range(3):
                U = np.linalg.svd(tl.unfold(D_new, mode), full_matrices=False)[0][:, : ranks[mode]]
                for c in range(ranks[mode]):
                    if np.dot(factors[mode][:, c], U[:, c]) < 0:
                        U[:, c] = -U[:, c]
                new_factors.append(U)
            Z_new = multi_mode_dot(D_new, new_factors, modes=[0, 1, 2], transpose=True)
            if criterion == "relative":
                E[i, j] = np.sum(np.abs(Z - Z_new)[mask] / np.abs(Z[mask]))
            else:
                E[i, j] = tl.norm(Z - Z_new) / tl.norm(Z)
    return E


def numpy_recognition_scores(D, query, criterion="relative", floor=1e-12, rank_tol=1e-10):
    """Scores ``E`` (M, N) of one query with the plain NumPy reference.

    Same parameters and result as :func:`tensorly_recognition_scores`.
    """
    return reference.recognition_scores(
        D, query, criterion=criterion, floor=floor, rank_tol=rank_tol
    )


def _smooth_signals(rng, count, T, harmonics=4):
    """``count`` smooth periodic signals of length ``T``, shape (count, T)."""
    s = np.arange(T) / T
    k = np.arange(1, harmonics + 1)
    amp = rng.normal(size=(count, harmonics)) / k  # energy decays with frequency
    phase = rng.uniform(0.0, 2.0 * np.pi, size=(count, harmonics))
    cycles = rng.integers(2, 6, size=(count, 1))  # gait cycles in the clip
    arg = 2.0 * np.pi * cycles[:, :, None] * k[None, :, None] * s + phase[:, :, None]
    return np.einsum("ch,cht->ct", amp, np.sin(arg))


def make_database(M=10, N=3, T=18000, seed=0, noise=0.05, query_action=0):
    """Synthetic motion database and a query by an unseen person.

    Each motion is ``(1 + style_i) * action_j + person_i + interaction + noise``
    with smooth periodic action and person components (like joint-angle
    curves of a walk), a per-person amplitude style, a small person-action
    interaction and white noise.

    Parameters
    ----------
    M, N, T : int
        People, actions, samples per motion.
    seed : int
        Seed of :func:`numpy.random.default_rng`.
    noise : float
        Standard deviation of the additive noise (signals are of order 1).
    query_action : int
        Action ``0 <= query_action < N`` performed by the query's person.

    Returns
    -------
    D : ndarray of float64, shape (M, N, T), C-contiguous
    query : ndarray of float64, shape (T,)
        A new person (not among the ``M``) performing ``query_action``.
    """
    if not 0 <= query_action < N:
        raise ValueError(f"query_action must be in [0, {N}), got {query_action}")
    rng = np.random.default_rng(seed)
    actions = 2.0 * _smooth_signals(rng, N, T)
    people = 0.5 * _smooth_signals(rng, M + 1, T)
    style = 0.2 * rng.normal(size=M + 1)
    inter = 0.1 * _smooth_signals(rng, (M + 1) * N, T).reshape(M + 1, N, T)
    full = (1.0 + style)[:, None, None] * actions[None] + people[:, None, :] + inter
    full += noise * rng.normal(size=full.shape)
    D = np.ascontiguousarray(full[:M])
    query = np.ascontiguousarray(full[M, query_action])
    return D, query
