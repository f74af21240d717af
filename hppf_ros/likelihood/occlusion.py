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

"""Self-occlusion: which image points of a part fall inside the footprint of a nearer part.

The paper orders the parts by the depth of their centres, z-buffer style, and calls a
part's measurement point occluded when a nearer part covers it; a part's relevance is the
fraction of its points that no nearer part covers (hppf.md section 5). The same test,
applied to points sampled over every part's footprint, gives the area of the projected
model's union for the global likelihood (a pixel covered by several parts is counted for
the nearest one only).

Cost. A dense test of every point against every other part is ``points x 9`` quad tests,
most of them pointless: a forearm's points can only be hidden by the few parts whose image
overlaps the forearm's in that camera. So the test runs in two stages, both batched over
cameras and particles:

1. candidate pairs ``(camera, particle, part i, occluder j)``: ``j`` nearer than ``i`` and
   their footprint boxes overlap (a few per part, typically);
2. every point of ``i`` against ``j``'s four half-planes for the candidate pairs only,
   or-reduced per ``(camera, particle, part)``.

With numba installed both stages run fused in one compiled loop (:func:`_covered_kernel`:
no candidate arrays, no gathers, a point stops at its first failed half-plane): the same
booleans (the same float32 multiply-adds in the same order; ``test_likelihood_jit``
checks both paths agree), several times faster (docs/likelihood.md). Without numba the
NumPy path below runs. ``HPPF_NO_NUMBA=1`` forces the NumPy path.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.likelihood.footprint import Footprints
from hppf_ros.likelihood.jit import (
    HAVE_NUMBA,
    compile_loops,
    compile_parallel,
    n_chunks,
    prange,
    use_compiled,
)

__all__ = ["HAVE_NUMBA", "candidate_pairs", "covered", "covered_points_last"]


def candidate_pairs(fp: Footprints, parts: np.ndarray) -> tuple[np.ndarray, ...]:
    """Indices ``(c, p, k, j)`` of occluder candidates for the parts ``parts`` (K,).

    ``k`` indexes ``parts``; ``j`` is the occluding part (0..9): nearer than ``parts[k]``
    (strictly) with overlapping footprint boxes, in front of the camera. Lexicographic
    order, so equal ``(c, p, k)`` are contiguous.
    """
    depth_i = fp.depth[:, :, parts, None]                   # (C, P, K, 1)
    mask = fp.depth[:, :, None, :] < depth_i                # (C, P, K, 10), inf never nearer
    u0, v0, u1, v1 = fp.box
    mask &= u0[:, :, None, :] < u1[:, :, parts, None]
    mask &= u0[:, :, parts, None] < u1[:, :, None, :]
    mask &= v0[:, :, None, :] < v1[:, :, parts, None]
    mask &= v0[:, :, parts, None] < v1[:, :, None, :]
    return np.nonzero(mask)


def _occluders(depth: np.ndarray, box: np.ndarray, c: int, p: int, i: int,
               out: np.ndarray) -> int:
    """Parts that may hide part ``i`` of particle ``p`` in camera ``c``, into ``out``; count.

    Nearer (part centre depth) and with overlapping bounds: the test of
    :func:`candidate_pairs`, shared by the compiled loops.
    """
    n_occ = 0
    di = depth[c, p, i]
    for j in range(depth.shape[2]):
        if (depth[c, p, j] < di
                and box[0, c, p, j] < box[2, c, p, i]
                and box[0, c, p, i] < box[2, c, p, j]
                and box[1, c, p, j] < box[3, c, p, i]
                and box[1, c, p, i] < box[3, c, p, j]):
            out[n_occ] = j
            n_occ += 1
    return n_occ


def _in_quad(lines: np.ndarray, c: int, p: int, j: int, x: float, y: float) -> bool:
    """Whether point ``(x, y)`` is inside part ``j``'s footprint (all four half-planes)."""
    return (lines[0, 0, c, p, j] * x + lines[0, 1, c, p, j] * y + lines[0, 2, c, p, j] > 0
            and lines[1, 0, c, p, j] * x + lines[1, 1, c, p, j] * y + lines[1, 2, c, p, j] > 0
            and lines[2, 0, c, p, j] * x + lines[2, 1, c, p, j] * y + lines[2, 2, c, p, j] > 0
            and lines[3, 0, c, p, j] * x + lines[3, 1, c, p, j] * y + lines[3, 2, c, p, j] > 0)


_occluders = compile_loops(_occluders) or _occluders  # called by the compiled loops
_in_quad = compile_loops(_in_quad) or _in_quad


def _covered_loops(depth: np.ndarray, box: np.ndarray, lines: np.ndarray, parts: np.ndarray,
                   u: np.ndarray, v: np.ndarray, out: np.ndarray, chunks: int) -> None:
    """The compiled form of :func:`covered`: ``u, v, out (C, P, K, N)`` (any strides).

    Same tests as :func:`candidate_pairs` (comparisons with NaN fail alike) and the same
    half-plane forms ``(l0 u + l1 v) + l2`` in the dtype of ``lines``; ``all > 0``
    equals NumPy's ``minimum(...) > 0`` (a NaN form fails both). The (camera, particle)
    pairs run in ``chunks`` parallel chunks, each writing only its own ``out`` rows.
    """
    n_cam, n_part = depth.shape[0], depth.shape[1]
    n_k, n_pts = parts.shape[0], u.shape[3]
    rows = n_cam * n_part
    for chunk in prange(chunks):
        occluders = np.empty(depth.shape[2], np.intp)
        for cp in range(chunk * rows // chunks, (chunk + 1) * rows // chunks):
            c = cp // n_part
            p = cp % n_part
            for k in range(n_k):
                for q in range(_occluders(depth, box, c, p, parts[k], occluders)):
                    j = occluders[q]
                    a0, a1, a2 = lines[0, 0, c, p, j], lines[0, 1, c, p, j], lines[0, 2, c, p, j]
                    b0, b1, b2 = lines[1, 0, c, p, j], lines[1, 1, c, p, j], lines[1, 2, c, p, j]
                    e0, e1, e2 = lines[2, 0, c, p, j], lines[2, 1, c, p, j], lines[2, 2, c, p, j]
                    f0, f1, f2 = lines[3, 0, c, p, j], lines[3, 1, c, p, j], lines[3, 2, c, p, j]
                    for n in range(n_pts):
                        if out[c, p, k, n]:
                            continue
                        x = u[c, p, k, n]
                        y = v[c, p, k, n]
                        if (a0 * x + a1 * y + a2 > 0 and b0 * x + b1 * y + b2 > 0
                                and e0 * x + e1 * y + e2 > 0 and f0 * x + f1 * y + f2 > 0):
                            out[c, p, k, n] = True


_covered_kernel = compile_parallel(_covered_loops)


def covered_points_last(fp: Footprints, parts: np.ndarray, u: np.ndarray, v: np.ndarray,
                        use_numba: bool | None = None) -> np.ndarray:
    """:func:`covered` for points-last ``u, v (C, P, K, N)``: ``(C, P, K, N)`` bool.

    The layout the likelihood's measurement points come in; the compiled kernel reads it
    as is, the NumPy path transposes to points-first.
    """
    parts = np.asarray(parts, dtype=np.intp)
    if use_compiled(use_numba, "covered"):
        out = np.zeros(u.shape, dtype=bool)
        _covered_kernel(fp.depth, fp.box, fp.lines, parts, u, v, out,
                        n_chunks(u.shape[0] * u.shape[1], u.shape[1]))
        return out
    first = _covered_numpy(fp, parts, np.moveaxis(u, -1, 0), np.moveaxis(v, -1, 0))
    return np.moveaxis(first, 0, -1)


def covered(fp: Footprints, parts: np.ndarray, u: np.ndarray, v: np.ndarray,
            use_numba: bool | None = None) -> np.ndarray:
    """Whether each point is inside a nearer part's footprint: ``(N, C, P, K)`` bool.

    ``u, v (N, C, P, K)`` are image points (pixels) of the parts ``parts (K,)`` in each
    camera, points first (NaN points are never covered). Points-first keeps NumPy's inner
    loops running over the thousands of candidate pairs rather than a part's few dozen
    points. ``use_numba``: None = the compiled kernel when numba is installed.
    """
    parts = np.asarray(parts, dtype=np.intp)
    if use_compiled(use_numba, "covered"):
        out = np.zeros(u.shape, dtype=bool)
        _covered_kernel(fp.depth, fp.box, fp.lines, parts, np.moveaxis(u, 0, -1),
                        np.moveaxis(v, 0, -1), np.moveaxis(out, 0, -1),
                        n_chunks(u.shape[1] * u.shape[2], u.shape[2]))
        return out
    return _covered_numpy(fp, parts, u, v)


def _covered_numpy(fp: Footprints, parts: np.ndarray, u: np.ndarray, v: np.ndarray
                   ) -> np.ndarray:
    """The NumPy path of :func:`covered` (candidate pairs, then their points)."""
    n_pts = u.shape[0]
    grid = u.shape[1:]
    out = np.zeros((n_pts, int(np.prod(grid))), dtype=bool)
    c, p, k, j = candidate_pairs(fp, parts)
    if c.size:
        key = np.ravel_multi_index((c, p, k), grid)
        pu = u.reshape(n_pts, -1)[:, key]                   # (N, A)
        pv = v.reshape(n_pts, -1)[:, key]
        lines = fp.lines[:, :, c, p, j]                     # (4, 3, A)
        inside = None
        for edge in lines:                                  # 4 x (3, A)
            form = edge[0] * pu
            form += edge[1] * pv
            form += edge[2]
            inside = form if inside is None else np.minimum(inside, form, out=inside)
        hit = inside > 0
        # or-reduce the pairs of each (c, p, k) into ``out``. Groups are short (1.2 pairs
        # on average), where ``logical_or.reduceat`` is slow; instead scatter by rank
        # within the group: rank 0 assigns (keys unique), later ranks or in.
        first = np.r_[True, key[1:] != key[:-1]]
        rank = np.arange(key.size) - np.flatnonzero(first)[np.cumsum(first) - 1]
        out[:, key[first]] = hit[:, first]
        for r in range(1, int(rank.max()) + 1):
            sel = rank == r
            out[:, key[sel]] |= hit[:, sel]
    return out.reshape(u.shape)
