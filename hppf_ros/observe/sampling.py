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

"""Cheap batched look-ups of per-pixel maps at projected points.

The likelihood samples the same few maps (foreground, edge proximity, colour labels) at
10^5-10^6 projected points per frame. Rounding and bounds checks are the costly part, so
they are done once per point set (``pixel_index``) and reused for every map (``take``);
``sample`` is the one-call form.

Pixel convention: 0-based pixel centres, so pixel ``(row, col)`` covers
``u in [col - 0.5, col + 0.5)`` and ``v in [row - 0.5, row + 0.5)`` (nearest pixel).
Points outside the image, non-finite points and points with ``valid == False`` read as the
fill value (0 for maps).
"""

from __future__ import annotations

import numpy as np

from hppf_ros.observe.errors import ObserveError


def pixel_index(
    uv: np.ndarray, shape: tuple[int, int], valid: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Flat nearest-pixel indices of points ``uv (..., 2)`` (u = column, v = row, pixels).

    Returns ``(flat, inside)``: ``flat (...)`` int32 indices into a C-contiguous ``(H, W)``
    map, 0 where ``inside`` is False, and ``inside (...)`` bool (in the image, finite and
    ``valid``), so ``map.ravel().take(flat)`` never goes out of bounds.
    """
    uv = np.asarray(uv)
    if uv.ndim < 1 or uv.shape[-1] != 2:
        raise ObserveError(f"points: expected an array of shape (..., 2), got {uv.shape}")
    height, width = int(shape[0]), int(shape[1])
    u = uv[..., 0] + 0.5
    v = uv[..., 1] + 0.5
    # Comparisons with NaN are False, so non-finite points fall outside here.
    inside = (u >= 0.0) & (u < width) & (v >= 0.0) & (v < height)
    if valid is not None:
        valid = np.asarray(valid, dtype=bool)
        if valid.shape != inside.shape:
            raise ObserveError(
                f"points: valid has shape {valid.shape}, expected {inside.shape} (uv[..., 0])"
            )
        inside &= valid
    # Where inside, u and v are >= 0, so the truncating cast is floor. Elsewhere (NaN,
    # huge values) the cast is undefined, hence the silenced warning, and the index is
    # zeroed by ``inside`` right after.
    with np.errstate(invalid="ignore"):
        col = u.astype(np.int32)  # int32 halves the memory traffic; H * W < 2**31
        row = v.astype(np.int32)
    flat = row * width + col
    flat *= inside
    return flat, inside


def take(
    map_: np.ndarray, flat: np.ndarray, inside: np.ndarray, fill: float | int = 0
) -> np.ndarray:
    """Values of ``map_ (H, W)`` at indices from ``pixel_index``; ``fill`` where not inside.

    The output has ``map_``'s dtype.
    """
    values = np.take(map_.reshape(-1), flat)
    if fill == 0 and map_.dtype.kind in "fiub":
        values *= inside  # zeroing by multiplication is cheaper than a masked copy
    else:
        values[~inside] = fill
    return values


def sample(map_: np.ndarray, uv: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """Nearest-pixel values of a float map ``(H, W)`` at ``uv (..., 2)`` -> ``(...)`` float32.

    Out-of-image, non-finite and invalid points read 0.
    """
    if map_.ndim != 2:
        raise ObserveError(f"sample: expected an (H, W) map, got shape {map_.shape}")
    flat, inside = pixel_index(uv, map_.shape, valid)
    return take(np.ascontiguousarray(map_, dtype=np.float32), flat, inside)


def box_sums(integral: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Sums of the map behind ``integral`` over pixel boxes ``(..., 4)`` = (c0, r0, c1, r1).

    ``integral`` is ``cv2.integral`` of an ``(H, W)`` map, shape ``(H + 1, W + 1)``; a box
    covers columns ``c0 <= c < c1`` and rows ``r0 <= r < r1`` (integers, clipped to the
    image; empty boxes give 0). This is what makes the global likelihood's foreground
    count inside each particle's bounding box O(1) per particle.
    """
    boxes = np.asarray(boxes)
    if boxes.ndim < 1 or boxes.shape[-1] != 4:
        raise ObserveError(f"boxes: expected an array of shape (..., 4), got {boxes.shape}")
    height, width = integral.shape[0] - 1, integral.shape[1] - 1
    c0 = np.clip(boxes[..., 0], 0, width).astype(np.intp)
    r0 = np.clip(boxes[..., 1], 0, height).astype(np.intp)
    c1 = np.clip(boxes[..., 2], 0, width).astype(np.intp)
    r1 = np.clip(boxes[..., 3], 0, height).astype(np.intp)
    c1 = np.maximum(c1, c0)
    r1 = np.maximum(r1, r0)
    return integral[r1, c1] - integral[r0, c1] - integral[r1, c0] + integral[r0, c0]
