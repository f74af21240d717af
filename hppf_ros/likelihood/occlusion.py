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
    """Whether each point is inside a nearer part's footprint: ``(C, P, K, N)`` bool.

    ``u, v (C, P, K, N)`` are image points (pixels) of the parts ``parts (K,)`` in each
    camera (NaN points are never covered).
    """
    n_cam, n_part, k_parts, n_pts = u.shape
    out = np.zeros((n_cam, n_part, k_parts, n_pts), dtype=bool)
    c, p, k, j = candidate_pairs(fp, np.asarray(parts))
    if c.size == 0:
        return out
    pu = u[c, p, k]                                         # (A, N)
    pv = v[c, p, k]
    lines = fp.lines[:, :, c, p, j]                         # (4, 3, A)
    inside = None
    for edge in lines:                                      # 4 x (3, A)
        form = edge[0, :, None] * pu
        form += edge[1, :, None] * pv
        form += edge[2, :, None]
        inside = form if inside is None else np.minimum(inside, form, out=inside)
    hit = inside > 0
    key = (c * n_part + p) * k_parts + k
    starts = np.flatnonzero(np.r_[True, key[1:] != key[:-1]])
    out.reshape(-1, n_pts)[key[starts]] = np.logical_or.reduceat(hit, starts, axis=0)
    return out
