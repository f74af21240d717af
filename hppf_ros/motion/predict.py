# Copyright 2026 hppf_ros developers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""Batched AP matching and next-BFV draws for one BFV kind (hppf.md section 3, prediction).

Pure functions of a :class:`~hppf_ros.motion.stats.KindModel` and arrays, batched over
particles; the only loops are over nothing (clusters are a broadcast axis). Inputs are
validated once by :class:`~hppf_ros.motion.apm.ActionPrimitiveModel`, not here.

Similarity follows the paper's equation (2) literally: ``sim_c = exp(-d^T S_c^-1 d)`` with
``d = M_c - PCA(ap)``, no factor 1/2 and no normalising determinant, so ``sim_c = 1``
exactly when the AP's projection equals the cluster mean and the best cluster is the one at
the smallest Mahalanobis distance.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.motion.stats import KindModel


def ap_heads(kind: KindModel, history: np.ndarray, current: np.ndarray) -> np.ndarray:
    """The flattened first-D part of each particle's current AP, ``(P, D*k)``.

    ``history`` ``(H, 24)`` (shared tracker estimates) or ``(P, H, 24)``, ``H >= D - 1``,
    oldest first; its last ``D - 1`` rows are used. ``current (P, 24)`` the particles.
    """
    d = kind.length
    cols = kind.columns
    p = current.shape[0]
    now = current[:, None, cols].astype(float)                     # (P, 1, k)
    if d == 1:
        return now.reshape(p, -1)
    past = history[..., history.shape[-2] - (d - 1):, :][..., cols].astype(float)
    past = np.broadcast_to(past, (p, d - 1, len(cols)))
    return np.concatenate([past, now], axis=1).reshape(p, -1)


def mahalanobis(kind: KindModel, heads: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distances ``d^T S_c^-1 d`` of AP heads to every cluster, ``(P, C)``."""
    z = (heads - kind.pca_mean) @ kind.pca_components.T           # (P, q)
    chol = kind.precision_chol                                      # (C, q, q)
    n_clusters, q, _ = chol.shape
    # L_c (M_c - z) = L_c M_c - L_c z, and L_c z for every cluster is ONE (P, q) x
    # (q, C q) product: 5-10x faster than a per-cluster einsum (rounding differs by ~1e-15
    # relative; the distances are sums of squares, so no cancellation to speak of).
    white = (z @ chol.reshape(n_clusters * q, q).T).reshape(-1, n_clusters, q)
    np.subtract(np.matmul(chol, kind.mean[:, :, None])[..., 0], white, out=white)
    white *= white
    return last_axis_sum(white)


def last_axis_sum(x: np.ndarray) -> np.ndarray:
    """``x.sum(axis=-1)`` bit for bit (NumPy's pairwise sum, ``n <= 128``), column-wise.

    A reduction over a short last axis (the ``q`` whitened components) runs NumPy's
    inner loop once per row, ``P * C`` times; the same additions as whole-column
    operations (eight accumulators, combined as NumPy combines them) cost a few array
    passes. Longer axes fall back to ``x.sum``.
    """
    n = x.shape[-1]
    if n > 128 or n == 0:
        return x.sum(axis=-1)
    if n < 8:
        out = x[..., 0].copy()
        for i in range(1, n):
            out += x[..., i]
        return out
    acc = [x[..., j].copy() for j in range(8)]
    i = 8
    while i < n - n % 8:
        for j in range(8):
            acc[j] += x[..., i + j]
        i += 8
    out = (acc[0] + acc[1]) + (acc[2] + acc[3])
    out += (acc[4] + acc[5]) + (acc[6] + acc[7])
    for j in range(i, n):
        out += x[..., j]
    return out


def match(kind: KindModel, history: np.ndarray,
          current: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Best cluster ids ``(P,)`` and their similarities ``exp(-d^T S^-1 d)`` ``(P,)``."""
    dist = mahalanobis(kind, ap_heads(kind, history, current))
    ids = np.argmin(dist, axis=1)
    return ids, np.exp(-dist[np.arange(len(ids)), ids])


def draw(kind: KindModel, ids: np.ndarray, current_bfv: np.ndarray, noise: np.ndarray,
         use_difference: np.ndarray, heating: float) -> np.ndarray:
    """Next BFVs ``(P, k)`` for matched clusters, given standard normal ``noise (P, k)``.

    Per particle, the paper's equation (6) (``use_difference`` False):
    ``mean_NBFV + H L_NBFV e``, or equation (7) (True): ``p + mean_diff + H L_diff e``,
    with ``p = current_bfv`` the particle's own BFV and ``H = heating``.
    """
    use = np.asarray(use_difference, dtype=bool)[:, None]
    chol = np.where(use[:, :, None], kind.diff_chol[ids], kind.nbfv_chol[ids])
    base = np.where(use, current_bfv + kind.diff_mean[ids], kind.nbfv_mean[ids])
    return base + heating * np.einsum("pij,pj->pi", chol, noise)
