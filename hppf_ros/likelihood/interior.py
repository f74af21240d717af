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

"""The silhouette and colour terms of parts in one compiled pass over their interior points.

:meth:`BodyLikelihood._terms <hppf_ros.likelihood.body.BodyLikelihood>` computes, per
camera, particle and part, from the projected interior points: which a nearer part hides
(:mod:`hppf_ros.likelihood.occlusion`), their pixels (``observe.pixel_index``), the
foreground map and colour label there (``observe.take``), then ``(r, r (1 - m))`` of the
silhouette (:func:`hppf_ros.likelihood.parts.silhouette_terms`) and the colour match
(:func:`hppf_ros.likelihood.parts.colour_match`). As NumPy passes that is a dozen
``(C, P, K, N)`` temporaries per call; :func:`interior_terms` does it in one loop per
camera, threaded over particles, with the same operations in the same dtype (the point
tests are comparisons, the sums NumPy's pairwise sum replicated), so the terms are the
NumPy path's bit for bit (``test_likelihood_interior``). The edge cue's ring points are
not covered here: with ``likelihood.edges`` on the likelihood takes the NumPy path.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.likelihood.footprint import Footprints
from hppf_ros.likelihood.jit import compile_parallel, n_chunks, prange
from hppf_ros.likelihood.occlusion import _in_quad, _occluders
from hppf_ros.likelihood.parts import PAIRWISE_BLOCK, _colour_of, _pairwise_sum
from hppf_ros.observe import NO_LABEL


def _interior_loops(c: int, uv: np.ndarray, valid: np.ndarray, depth: np.ndarray,
                    box: np.ndarray, lines: np.ndarray, parts: np.ndarray, n_int: int,
                    fg_map: np.ndarray, colour: np.ndarray, ref_flat: np.ndarray, n_bins: int,
                    with_colour: bool, r_out: np.ndarray, miss_out: np.ndarray,
                    match_out: np.ndarray, chunks: int) -> None:
    """Camera ``c``'s ``r``, ``r (1 - m)`` of the silhouette and the colour match, ``(P, K)``.

    ``uv (C, P, K, N, 2)``, ``valid (C, P, K, N)``: the parts' measurement points, the
    first ``n_int`` interior; ``fg_map``, ``colour`` the camera's maps; ``ref_flat`` the
    reference histograms of ``parts`` in this camera, ``(K * n_bins,)``.
    """
    height, width = fg_map.shape
    n_part, n_k = uv.shape[1], parts.shape[0]
    rows = n_part * n_k
    half = uv.dtype.type(0.5)
    one = fg_map.dtype.type(1)
    zero = fg_map.dtype.type(0)
    count = fg_map.dtype.type(n_int)
    for chunk in prange(chunks):
        occluders = np.empty(depth.shape[2], np.intp)
        miss = np.empty(n_int, fg_map.dtype)
        labels = np.empty(n_int, np.int64)
        counted = np.empty(n_int, np.bool_)
        terms = np.zeros(n_int)
        bins = np.empty(n_int, np.int64)
        per_bin = np.zeros(n_bins, np.int64)
        for row in range(chunk * rows // chunks, (chunk + 1) * rows // chunks):
            p = row // n_k
            k = row % n_k
            n_occ = _occluders(depth, box, c, p, parts[k], occluders)
            n_vis = 0
            for n in range(n_int):
                x = uv[c, p, k, n, 0]
                y = uv[c, p, k, n, 1]
                visible = True
                for q in range(n_occ):
                    if _in_quad(lines, c, p, occluders[q], x, y):
                        visible = False
                        break
                col = x + half
                lin = y + half
                inside = (valid[c, p, k, n] and col >= 0 and col < width
                          and lin >= 0 and lin < height)
                f = fg_map[int(lin), int(col)] if inside else zero
                labels[n] = colour[int(lin), int(col)] if inside else NO_LABEL
                counted[n] = visible
                if visible:
                    n_vis += 1
                    miss[n] = one - f
                else:
                    miss[n] = zero
            r_out[p, k] = fg_map.dtype.type(n_vis) / count
            miss_out[p, k] = fg_map.dtype.type(_pairwise_sum(miss, n_int)) / count
            if with_colour:
                match_out[p, k] = _colour_of(labels, counted, ref_flat, k * n_bins, n_bins,
                                             terms, bins, per_bin)


_interior_kernel = compile_parallel(_interior_loops)


def fits(n_interior: int) -> bool:
    """Whether :func:`interior_terms` takes parts of ``n_interior`` interior points."""
    return _interior_kernel is not None and n_interior <= PAIRWISE_BLOCK


def interior_terms(fp: Footprints, parts: np.ndarray, uv: np.ndarray, valid: np.ndarray,
                   n_interior: int, fg_maps: list[np.ndarray], colours: list[np.ndarray],
                   references: np.ndarray | None, n_bins: int
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """``(r, r (1 - m))`` of the silhouette ``(C, P, K)`` and the colour match (or None).

    ``uv (C, P, K, N, 2)`` and ``valid (C, P, K, N)`` pixels of the parts ``parts (K,)``,
    interior points first; ``fg_maps``, ``colours`` per camera; ``references (C, K, n_bins)``
    the parts' reference histograms per camera, None for no colour cue. The match is
    float64 like :func:`~hppf_ros.likelihood.parts.colour_match`'s; the silhouette terms
    in the maps' dtype. Needs numba (:func:`fits`).
    """
    n_cam, n_part, n_k = uv.shape[:3]
    dt = fg_maps[0].dtype
    r = np.empty((n_cam, n_part, n_k), dt)
    miss = np.empty((n_cam, n_part, n_k), dt)
    # without colour the kernel writes no match: one unused float64 block stands in
    match = np.empty((n_cam if references is not None else 1, n_part, n_k))
    chunks = n_chunks(n_part * n_k, n_part)
    parts = np.asarray(parts, dtype=np.intp)
    for c in range(n_cam):
        ref = (np.ascontiguousarray(references[c], dtype=np.float64).reshape(-1)
               if references is not None else np.zeros(1))
        _interior_kernel(c, uv, valid, fp.depth, fp.box, fp.lines, parts, int(n_interior),
                         fg_maps[c], colours[c], ref, int(n_bins), references is not None,
                         r[c], miss[c], match[c if references is not None else 0], chunks)
    return r, miss, (match if references is not None else None)
