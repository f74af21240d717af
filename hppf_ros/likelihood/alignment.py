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

"""The global (alignment) likelihood's pixel counts, from samples over the part footprints.

hppf.md section 5 / paper equation 10: in the bounding box of the projected model, grown by
25 % of its size each way, ``count_miss`` = foreground pixels no projected part covers and
``count_on`` = pixels that are foreground or model, ``G = exp(-(count_miss / count_on) / a)``.

With ``F`` the foreground count in the box, ``A`` the model's area and ``I`` the area of
model on foreground, ``count_miss = F - I`` and ``count_on = F + A - I``. ``F`` is exact and
O(1) per particle from the foreground's integral image. ``A`` and ``I`` need the union of
the ten projected parts; rasterising it per particle is what makes a global likelihood
slow, so it is integrated instead over a fixed grid of samples inside each part's
footprint quad (:mod:`hppf_ros.likelihood.footprint`):

* sample ``(i, j)`` of an ``n_along x n_across`` grid sits at the bilinear image of the
  cell centre ``(s, t) = ((i + 1/2) / n_along, (j + 1/2) / n_across)`` and carries the area
  ``|J(s, t)| / (n_along n_across)`` (pixels^2); the Jacobian of a bilinear map is
  bilinear, which the midpoint rule integrates exactly, so the weights add up to the
  quad's exact area;
* a sample inside a nearer part's quad belongs to that part and is dropped
  (:func:`hppf_ros.likelihood.occlusion.covered`): the kept weights add up to the area of
  the union, each pixel counted once;
* ``I`` sums the kept weights of samples on foreground pixels (the binary mask), and both
  ``A`` and ``I`` count only samples inside the image, like ``F``.

The error against a full-resolution rasterisation is measured in
``test/test_likelihood_global.py``.

With numba installed (:mod:`hppf_ros.likelihood.jit`) ``A`` and ``I``
come from one compiled loop per camera (:func:`_area_loops`: sample, occlusion test,
pixel look-up and sums fused, no ``(S, C, P, 10)`` temporaries): the same samples and
tests, summed in float64 instead of NumPy's float32 pairwise sums, so ``A`` and ``I``
agree with the NumPy path to float32 rounding (1e-6 relative, checked in
``test_likelihood_jit``); the fused loop is the faster path (measured: docs/likelihood.md).
"""

from __future__ import annotations

import numpy as np

from hppf_ros.likelihood.footprint import Footprints
from hppf_ros.likelihood.jit import compile_loops, compile_parallel, n_chunks, prange, use_compiled
from hppf_ros.likelihood.occlusion import _in_quad, _occluders, covered
from hppf_ros.model.shape import N_PARTS
from hppf_ros.observe import box_sums, pixel_index, take


def grid(n_along: int, n_across: int) -> np.ndarray:
    """Bilinear corner coefficients ``(S, 4)`` of the cell centres of the sample grid.

    Corner order is that of ``Footprints.corners``: a-, a+, b+, b- (``s`` runs a -> b,
    ``t`` runs - -> +); sample ``i * n_across + j`` is cell ``(i, j)``.
    """
    if n_along < 1 or n_across < 1:
        raise ValueError(f"global sample grid must be at least 1 x 1, got {n_along} x {n_across}")
    s = (np.arange(n_along) + 0.5) / n_along
    t = (np.arange(n_across) + 0.5) / n_across
    s, t = (a.ravel() for a in np.meshgrid(s, t, indexing="ij"))
    return np.stack([(1 - s) * (1 - t), (1 - s) * t, s * t, s * (1 - t)], axis=-1)


def samples(fp: Footprints, n_along: int, n_across: int
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sample points ``u, v (S, C, P, 10)`` and their areas ``(S, C, P, 10)``, pixels.

    Samples first (the layout :func:`hppf_ros.likelihood.occlusion.covered` takes). The
    Jacobian of the bilinear map is itself bilinear in ``(s, t)``, so it is interpolated
    from its values at the four corners with the same coefficients as the points, and the
    midpoint rule sums it exactly: the areas add up to the quad's area.
    """
    cu, cv = fp.corners                                     # (4, C, P, 10) each
    grid_shape = cu.shape[1:]
    coef = grid(n_along, n_across).astype(cu.dtype)         # (S, 4)
    col = coef.reshape(coef.shape + (1,) * len(grid_shape))  # (S, 4, 1, 1, 1)

    def interpolate(corner_values: np.ndarray) -> np.ndarray:
        # four multiply-adds on (S, C, P, 10), inner loops over C P 10 (no BLAS call:
        # its threads fight over shared cores for a product this small)
        out = col[:, 0] * corner_values[0]
        for k in (1, 2, 3):
            out += col[:, k] * corner_values[k]
        return out

    def cross(k0: int, k1: int, k2: int, k3: int) -> np.ndarray:
        """The 2D cross product of (corner k1 - corner k0) and (corner k3 - corner k2)."""
        return ((cu[k1] - cu[k0]) * (cv[k3] - cv[k2]) - (cv[k1] - cv[k0]) * (cu[k3] - cu[k2]))

    # cross(d/ds, d/dt) at the corners a- (0), a+ (1), b+ (2), b- (3)
    jac = np.stack([cross(0, 3, 0, 1), cross(1, 2, 0, 1), cross(1, 2, 3, 2), cross(0, 3, 3, 2)])
    area = np.abs(interpolate(jac))
    area /= n_along * n_across
    return interpolate(cu), interpolate(cv), area


def model_boxes(part_boxes: np.ndarray, growth: float, shape: tuple[int, int]) -> np.ndarray:
    """Integer pixel boxes ``(..., 4)`` = (c0, r0, c1, r1) of the grown model bounds.

    ``part_boxes (4, ..., 10)`` are ``Footprints.box`` (of one camera or all).

    The box is the union of the part quads' bounds, grown by ``growth`` times its width (height) on
    the left and right (top and bottom), clipped to the image; the box holds the pixels
    whose centres are inside (``box_sums`` convention: ``c0 <= col < c1``).
    """
    with np.errstate(invalid="ignore"):
        lo = np.fmin.reduce(part_boxes[:2], axis=-1)        # (2, ...) u0, v0; NaN skipped
        hi = np.fmax.reduce(part_boxes[2:], axis=-1)
    size = hi - lo
    lo = lo - growth * size
    hi = hi + growth * size
    height, width = shape
    limit = np.array([width, height], dtype=np.float64).reshape((2,) + (1,) * (lo.ndim - 1))
    c_lo = np.clip(np.floor(lo.astype(np.float64) + 0.5), 0, limit)
    c_hi = np.clip(np.floor(hi.astype(np.float64) + 0.5) + 1, 0, limit)
    boxes = np.moveaxis(np.concatenate([c_lo, c_hi]), 0, -1)
    return np.nan_to_num(boxes, nan=0.0).astype(np.int64)


def _particle_area(c: int, p: int, corners: np.ndarray, depth: np.ndarray, box: np.ndarray,
                   lines: np.ndarray, coef: np.ndarray, cells: float, mask: np.ndarray,
                   occluders: np.ndarray) -> tuple[float, float]:
    """``(A, I)`` of particle ``p`` in camera ``c``, float64 (one iteration of :func:`_area_loops`).

    Per part and sample: the point and area of :func:`samples` (same float32 operations in
    the same order), dropped when a nearer part's quad holds it (the tests of
    :func:`hppf_ros.likelihood.occlusion.covered`) or when it is outside the image
    (``pixel_index``'s rule), else summed into ``A`` and, on foreground, into ``I``.
    ``occluders`` is scratch of at least 10 entries.
    """
    height, width = mask.shape
    n_k, n_s = depth.shape[2], coef.shape[0]
    half = corners.dtype.type(0.5)
    total = 0.0
    on_fg = 0.0
    for k in range(n_k):
        cu0, cu1, cu2, cu3 = (corners[0, 0, c, p, k], corners[0, 1, c, p, k],
                              corners[0, 2, c, p, k], corners[0, 3, c, p, k])
        cv0, cv1, cv2, cv3 = (corners[1, 0, c, p, k], corners[1, 1, c, p, k],
                              corners[1, 2, c, p, k], corners[1, 3, c, p, k])
        j0 = (cu3 - cu0) * (cv1 - cv0) - (cv3 - cv0) * (cu1 - cu0)
        j1 = (cu2 - cu1) * (cv1 - cv0) - (cv2 - cv1) * (cu1 - cu0)
        j2 = (cu2 - cu1) * (cv2 - cv3) - (cv2 - cv1) * (cu2 - cu3)
        j3 = (cu3 - cu0) * (cv2 - cv3) - (cv3 - cv0) * (cu2 - cu3)
        n_occ = _occluders(depth, box, c, p, k, occluders)
        for s in range(n_s):
            w0, w1, w2, w3 = coef[s, 0], coef[s, 1], coef[s, 2], coef[s, 3]
            x = w0 * cu0
            x += w1 * cu1
            x += w2 * cu2
            x += w3 * cu3
            y = w0 * cv0
            y += w1 * cv1
            y += w2 * cv2
            y += w3 * cv3
            jac = w0 * j0
            jac += w1 * j1
            jac += w2 * j2
            jac += w3 * j3
            a = abs(jac) / cells
            if a != a:  # NaN area (part not in front): NumPy's w = NaN * 0 spreads it
                total += a
                on_fg += a
                continue
            col = x + half
            row = y + half
            if not (col >= 0 and col < width and row >= 0 and row < height):
                continue
            hidden = False
            for q in range(n_occ):
                if _in_quad(lines, c, p, occluders[q], x, y):
                    hidden = True
                    break
            if hidden:
                continue
            total += a
            if mask[int(row), int(col)]:
                on_fg += a
    return total, on_fg


_particle_area = compile_loops(_particle_area) or _particle_area  # called by the loop below


def _clip_index(x: float, limit: float) -> int:
    """``np.clip(x, 0, limit)``, then ``nan_to_num`` (NaN -> 0) and ``int64``."""
    if x != x:
        return 0
    return int(min(max(x, 0.0), limit))


def _particle_box_sum(c: int, p: int, box: np.ndarray, consts: np.ndarray,
                      integral: np.ndarray) -> float:
    """``F`` of particle ``p`` in camera ``c``: :func:`model_boxes` then ``box_sums``.

    The same operations in the same dtypes: the parts' bounds (NaN skipped, like
    ``np.fmin``), grown in the boxes' dtype, rounded in float64 and clipped; the
    integral's (integer) box sum, exact. ``consts``: the growth and NaN in that dtype.
    """
    height, width = integral.shape[0] - 1, integral.shape[1] - 1
    n_k = box.shape[3]
    growth = consts[0]
    lo_u = lo_v = hi_u = hi_v = consts[1]
    for k in range(n_k):
        a, b, d, e = box[0, c, p, k], box[1, c, p, k], box[2, c, p, k], box[3, c, p, k]
        if a == a and not (lo_u < a):   # np.fmin: a NaN never wins, NaN only if all are
            lo_u = a
        if b == b and not (lo_v < b):
            lo_v = b
        if d == d and not (hi_u > d):
            hi_u = d
        if e == e and not (hi_v > e):
            hi_v = e
    size_u = hi_u - lo_u
    size_v = hi_v - lo_v
    lo_u = lo_u - growth * size_u
    lo_v = lo_v - growth * size_v
    hi_u = hi_u + growth * size_u
    hi_v = hi_v + growth * size_v
    c0 = _clip_index(np.floor(np.float64(lo_u) + 0.5), width)
    r0 = _clip_index(np.floor(np.float64(lo_v) + 0.5), height)
    c1 = max(_clip_index(np.floor(np.float64(hi_u) + 0.5) + 1, width), c0)
    r1 = max(_clip_index(np.floor(np.float64(hi_v) + 0.5) + 1, height), r0)
    return float(integral[r1, c1] - integral[r0, c1] - integral[r1, c0] + integral[r0, c0])


_clip_index = compile_loops(_clip_index) or _clip_index                  # called below
_particle_box_sum = compile_loops(_particle_box_sum) or _particle_box_sum


def _area_loops(c: int, corners: np.ndarray, depth: np.ndarray, box: np.ndarray,
                lines: np.ndarray, coef: np.ndarray, cells: float, mask: np.ndarray,
                consts: np.ndarray, integral: np.ndarray, fg_out: np.ndarray,
                area_out: np.ndarray, on_fg_out: np.ndarray, chunks: int) -> None:
    """``F``, ``A`` and ``I`` of camera ``c`` for every particle (the compiled :func:`counts`).

    :func:`_particle_area` and :func:`_particle_box_sum` per particle, the particles cut
    into ``chunks`` that run in parallel (one scratch array per chunk); every particle's
    sums are its own. ``consts``: the boxes' growth and NaN in their dtype.
    """
    n_part, n_k = depth.shape[1], depth.shape[2]
    for chunk in prange(chunks):
        occluders = np.empty(n_k, np.intp)
        for p in range(chunk * n_part // chunks, (chunk + 1) * n_part // chunks):
            total, on_fg = _particle_area(c, p, corners, depth, box, lines, coef, cells, mask,
                                          occluders)
            area_out[p] = total
            on_fg_out[p] = on_fg
            fg_out[p] = _particle_box_sum(c, p, box, consts, integral)


_area_kernel = compile_parallel(_area_loops)


def counts(fp: Footprints, foregrounds: list[np.ndarray], integrals: list[np.ndarray],
           n_along: int, n_across: int, growth: float, use_numba: bool | None = None
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(F, A, I)`` per camera and particle, ``(C, P)`` float64 (see the module docstring).

    ``foregrounds`` are the cameras' binary ``(H, W)`` uint8 masks, ``integrals`` their
    ``cv2.integral`` images. ``use_numba``: None = the compiled loop when numba is there.
    """
    if use_compiled(use_numba, "global counts"):
        n_cam, n_part = fp.depth.shape[:2]
        F = np.empty((n_cam, n_part))
        A = np.empty((n_cam, n_part))
        I = np.empty((n_cam, n_part))  # noqa: E741 - as below
        dt = fp.corners.dtype
        coef = grid(n_along, n_across).astype(dt)
        cells = dt.type(n_along * n_across)
        chunks = n_chunks(n_part, n_part)
        for c, (mask, integral) in enumerate(zip(foregrounds, integrals, strict=True)):
            if integral.shape != (mask.shape[0] + 1, mask.shape[1] + 1):
                raise ValueError(f"global counts: camera {c}'s integral is {integral.shape}, "
                                 f"its mask {mask.shape}")
            _area_kernel(c, fp.corners, fp.depth, fp.box, fp.lines, coef, cells,
                         np.ascontiguousarray(mask), np.array([growth, np.nan], dt),
                         np.ascontiguousarray(integral), F[c], A[c], I[c], chunks)
        return F, A, I
    u, v, area = samples(fp, n_along, n_across)              # (S, C, P, 10)
    owned = ~covered(fp, np.arange(N_PARTS), u, v)
    n_cam, n_part = u.shape[1:3]
    F = np.empty((n_cam, n_part))
    A = np.empty((n_cam, n_part))
    I = np.empty((n_cam, n_part))  # noqa: E741 - the name of the intersection in the docstring
    for c, (mask, integral) in enumerate(zip(foregrounds, integrals, strict=True)):
        flat, inside = pixel_index(np.stack([u[:, c], v[:, c]], axis=-1), mask.shape)
        w = area[:, c] * (owned[:, c] & inside)             # (S, P, 10)
        fg = take(mask, flat, inside)
        A[c] = w.sum(axis=(0, 2))
        I[c] = (w * fg).sum(axis=(0, 2))
        F[c] = box_sums(integral, model_boxes(fp.box[:, c], growth, mask.shape))
    return F, A, I


def miss_ratio(F: np.ndarray, A: np.ndarray, I: np.ndarray) -> np.ndarray:  # noqa: E741
    """``count_miss / count_on``; 1 where the box holds neither foreground nor model."""
    miss = np.maximum(F - I, 0)
    on = F + A - I
    return np.where(on > 0, miss / np.where(on > 0, on, 1), 1.0)
