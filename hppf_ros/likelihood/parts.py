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

"""Per-part cue terms: silhouette, edge and colour matches with their relevances.

For one part seen by one camera (hppf.md section 5, the paper's section 4.1), each cue
``k`` gives a relevance ``r_k`` (the share of the cue's measurement points that no nearer
part hides) and a match ``m_k`` over the visible points:

* silhouette: interior points; ``m`` = mean foreground map value (1 inside the
  silhouette) over the visible ones;
* edge: the part's surface-ring points that lie on its outline in this camera, each
  weighted by ``clip(1 - |normal . ray| / tolerance, 0, 1)`` (1 on the contour generator,
  0 from ``tolerance`` on): ``r`` = visible share of the weight, ``m`` = weighted mean edge
  proximity over the visible ones;
* colour: ``r`` = the silhouette relevance (same points); ``m = 1 - d_B`` with ``d_B`` the
  Bhattacharyya distance between the histogram of colour bins at the visible interior
  points and the part's reference histogram for that camera (taken at initialisation).

Combination (project reading of the damaged equation 9): the cues count equally, the
relevance is their mean ``R = mean_k r_k`` and the match their relevance-weighted mean
``M = sum_k r_k m_k / sum_k r_k``, so a cue with no visible points (undefined match) drops
out instead of counting as a miss. Then ``(1 - M) R = mean_k r_k (1 - m_k)``, which is what
is computed (no division, no 0/0), and ``lambda = exp(-(1 - M) R / s)``. With equal
relevances this is exactly the paper's equal-weight ``M`` and ``R``.

Measurement points outside the image count as visible and unmatched: a pose that moves a
part out of view must not escape its penalty that way.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.likelihood.jit import compile_loops, compile_parallel, n_chunks, prange, use_compiled
from hppf_ros.model.shape import N_PARTS, PART_NAMES


def part_ids(parts: object) -> np.ndarray:
    """Part indices ``(K,)`` from names or indices, checked (clear error for unknown ones)."""
    single = isinstance(parts, str | int | np.integer)
    items = [parts] if single else list(parts)  # type: ignore[call-overload]
    out = []
    for item in items:
        if isinstance(item, str):
            if item not in PART_NAMES:
                raise KeyError(f"unknown body part {item!r}; known: {PART_NAMES}")
            out.append(PART_NAMES.index(item))
        else:
            k = int(item)
            if not 0 <= k < N_PARTS:
                raise KeyError(f"body part index {k} out of range 0..{N_PARTS - 1}")
            out.append(k)
    if not out:
        raise ValueError("no body parts given")
    return np.array(out, dtype=np.intp)


def contour_weights(normals: tuple[np.ndarray, ...], points: tuple[np.ndarray, ...],
                    camera_centres: list[np.ndarray], tolerance: float) -> np.ndarray:
    """Outline weight of surface points in each camera: ``(C, ...)`` in [0, 1].

    ``normals`` and ``points`` are world components ``(x, y, z)`` of ``(...)`` arrays
    (unit outward normals, metres); ``camera_centres`` ``C`` arrays ``(3,)``. A point is
    on the part's outline when its normal is perpendicular to the viewing ray.
    """
    dt = points[0].dtype
    centres = np.stack(camera_centres).astype(dt).reshape((-1, 3) + (1,) * points[0].ndim)
    ray = [points[i][None] - centres[:, i] for i in range(3)]
    dot = ray[0] * normals[0]
    dot += ray[1] * normals[1]
    dot += ray[2] * normals[2]
    norm2 = ray[0] * ray[0]
    norm2 += ray[1] * ray[1]
    norm2 += ray[2] * ray[2]
    w = np.abs(dot, out=dot)
    w /= np.sqrt(norm2, out=norm2)
    w *= dt.type(-1 / tolerance)
    w += 1
    return np.maximum(w, 0, out=w)


def silhouette_terms(foreground: np.ndarray, visible: np.ndarray) -> tuple[np.ndarray, ...]:
    """``(r, r (1 - m))`` over the last axis of interior-point foreground values."""
    n = foreground.shape[-1]
    r = visible.sum(-1, dtype=foreground.dtype) / n
    miss = (visible * (1 - foreground)).sum(-1) / n
    return r, miss


def edge_terms(edge: np.ndarray, visible: np.ndarray, weight: np.ndarray
               ) -> tuple[np.ndarray, ...]:
    """``(r, r (1 - m))`` over the last axis of ring-point edge proximities and weights."""
    total = weight.sum(-1)
    seen = weight * visible
    safe = np.where(total > 0, total, 1)
    r = seen.sum(-1) / safe
    miss = (seen * (1 - edge)).sum(-1) / safe
    return r, miss


#: Longest row the compiled colour match takes (NumPy's pairwise-sum block size).
PAIRWISE_BLOCK = 128


def _pairwise_sum(values: np.ndarray, n: int) -> float:
    """NumPy's sum of ``values[:n]`` (``n <= 128``), operation for operation, in their dtype.

    ``np.add.reduce`` over a contiguous axis sums blocks of up to 128 values 8-way
    unrolled, in the values' dtype (float32 or float64); replicating it keeps the compiled
    colour match and silhouette terms bit-identical.
    """
    if n < 8:
        if n == 0:
            return 0.0
        res = values[0]  # 0 + values[0], in the values' dtype like NumPy's accumulator
        for i in range(1, n):
            res += values[i]
        return res
    r0, r1, r2, r3 = values[0], values[1], values[2], values[3]
    r4, r5, r6, r7 = values[4], values[5], values[6], values[7]
    i = 8
    while i < n - (n % 8):
        r0 += values[i]
        r1 += values[i + 1]
        r2 += values[i + 2]
        r3 += values[i + 3]
        r4 += values[i + 4]
        r5 += values[i + 5]
        r6 += values[i + 6]
        r7 += values[i + 7]
        i += 8
    res = ((r0 + r1) + (r2 + r3)) + ((r4 + r5) + (r6 + r7))
    while i < n:
        res += values[i]
        i += 1
    return res


def _colour_of(labels: np.ndarray, counted: np.ndarray, ref_flat: np.ndarray, base: int,
               n_bins: int, terms: np.ndarray, bins: np.ndarray, per_bin: np.ndarray) -> float:
    """``1 - d_B`` of one row of labels ``(N,)`` against ``ref_flat[base:base + n_bins]``.

    ``terms``, ``bins`` are scratch of ``N`` entries, ``per_bin`` of ``n_bins`` zeros (left
    zero). Shared by :func:`_colour_loops` and the fused interior loop
    (:mod:`hppf_ros.likelihood.interior`).
    """
    n_pts = labels.shape[0]
    n = 0
    for i in range(n_pts):
        b = labels[i]
        ok = counted[i] and b >= 0 and b < n_bins
        bins[i] = b if ok else -1
        if ok:
            n += 1
            per_bin[b] += 1
    for i in range(n_pts):
        b = bins[i]
        if b < 0:
            terms[i] = 0.0
            continue
        terms[i] = np.sqrt(ref_flat[base + b] / (n * per_bin[b]))
    for i in range(n_pts):
        if bins[i] >= 0:
            per_bin[bins[i]] = 0
    bc = _pairwise_sum(terms, n_pts)
    return 1 - np.sqrt(min(max(1 - bc, 0.0), 1.0))


def _colour_loops(labels: np.ndarray, counted: np.ndarray, ref_flat: np.ndarray,
                  ref_rows: np.ndarray, n_bins: int, out: np.ndarray, chunks: int) -> None:
    """The compiled form of :func:`colour_match` on ``(rows, N)`` labels and counted flags.

    Rows in ``chunks`` parallel chunks (scratch per chunk); each row's sum is its own.
    """
    n_rows, n_pts = labels.shape
    for chunk in prange(chunks):
        terms = np.zeros(n_pts)
        bins = np.empty(n_pts, np.int64)
        per_bin = np.zeros(n_bins, np.int64)
        for r in range(chunk * n_rows // chunks, (chunk + 1) * n_rows // chunks):
            out[r] = _colour_of(labels[r], counted[r], ref_flat, ref_rows[r] * n_bins, n_bins,
                                terms, bins, per_bin)


_pairwise_sum = compile_loops(_pairwise_sum) or _pairwise_sum  # called by the loops below
_colour_of = compile_loops(_colour_of) or _colour_of
_colour_kernel = compile_parallel(_colour_loops)


def colour_match(labels: np.ndarray, counted: np.ndarray, reference: np.ndarray,
                 n_bins: int, use_numba: bool | None = None) -> np.ndarray:
    """``1 - d_B`` between the label histograms of rows of points and reference histograms.

    ``labels (R..., N)`` colour bin labels, ``counted (R..., N)`` which points count,
    ``reference (R..., n_bins)`` (broadcast over the leading axes) the normalised reference
    of each row. Returns ``(R...)`` float64; a row with no counted point has match 0.

    The same number as ``1 - bhattacharyya_distance(histograms(labels, n_bins, counted),
    reference)`` from :mod:`hppf_ros.observe.colour` (the tests check it to 1e-12), computed
    without the dense ``(rows, n_bins)`` histograms, which cost ten times more than the
    rest of a partition evaluation: with ``n`` counted points in a row and ``n_b`` of them
    in bin ``b``, ``BC = sum_b sqrt(n_b / n * r_b) = sum_points sqrt(r_b / (n n_b))``, and
    ``n_b`` per point is one ``bincount`` over row-offset labels read back at the points.

    ``use_numba`` (None: when installed) runs the same arithmetic as one compiled loop
    over rows (``n_b`` from a per-row bin count, NumPy's pairwise sum replicated, rows
    of up to ``PAIRWISE_BLOCK`` points): bit-identical, 4-5x faster; threaded over rows
    when the second leading axis (particles, in the likelihood's ``(C, P, K)``) is long
    enough (:func:`hppf_ros.likelihood.jit.n_chunks`).
    """
    lead = labels.shape[:-1]
    n_pts = labels.shape[-1]
    rows = int(np.prod(lead, dtype=np.int64))
    if use_compiled(use_numba, "colour match") and n_pts <= PAIRWISE_BLOCK:
        ref = np.ascontiguousarray(reference, dtype=np.float64)
        ref_rows = np.arange(int(np.prod(ref.shape[:-1], dtype=np.int64))).reshape(ref.shape[:-1])
        ref_rows = np.ascontiguousarray(np.broadcast_to(ref_rows, lead)).reshape(rows)
        out = np.empty(rows)
        _colour_kernel(np.ascontiguousarray(labels).reshape(rows, n_pts),
                       np.ascontiguousarray(counted, dtype=bool).reshape(rows, n_pts),
                       ref.reshape(-1), ref_rows, int(n_bins), out,
                       n_chunks(rows, lead[1] if len(lead) > 1 else rows))
        return out.reshape(lead)
    lab = labels.reshape(rows, n_pts).astype(np.intp)
    keep = counted.reshape(rows, n_pts) & (lab >= 0) & (lab < n_bins)
    lab[~keep] = 0
    key = lab + (np.arange(rows, dtype=np.intp) * n_bins)[:, None]
    n_b = np.bincount(key[keep], minlength=rows * n_bins)[key]
    n = keep.sum(-1, keepdims=True)
    # each row's reference histogram, read at the points without broadcasting the
    # reference to (rows, n_bins): row index into the (small) reference table
    ref = np.asarray(reference, dtype=np.float64)
    ref_rows = np.arange(int(np.prod(ref.shape[:-1], dtype=np.int64))).reshape(ref.shape[:-1])
    ref_rows = np.broadcast_to(ref_rows, lead).reshape(rows, 1)
    r_b = ref.reshape(-1).take(ref_rows * n_bins + lab)
    with np.errstate(divide="ignore", invalid="ignore"):
        term = np.sqrt(r_b / (n * n_b))
    bc = np.where(keep, term, 0.0).sum(-1)
    return (1 - np.sqrt(np.clip(1 - bc, 0.0, 1.0))).reshape(lead)
