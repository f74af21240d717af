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
   or-reduced per ``(camera, particle, part)`` with ``np.logical_or.reduceat``.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.likelihood.footprint import Footprints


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


def covered(fp: Footprints, parts: np.ndarray, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Whether each point is inside a nearer part's footprint: ``(N, C, P, K)`` bool.

    ``u, v (N, C, P, K)`` are image points (pixels) of the parts ``parts (K,)`` in each
    camera, points first (NaN points are never covered). Points-first keeps NumPy's inner
    loops running over the thousands of candidate pairs rather than a part's few dozen
    points.
    """
    n_pts = u.shape[0]
    grid = u.shape[1:]
    out = np.zeros((n_pts, int(np.prod(grid))), dtype=bool)
    c, p, k, j = candidate_pairs(fp, np.asarray(parts))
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
