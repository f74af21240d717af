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

"""Colour bins per pixel and batched colour histograms with the Bhattacharyya measure.

The colour likelihood compares each part's histogram under the projected model with the
reference histogram taken at initialisation. Converting and quantising is done once per
frame (``ColourQuantiser.labels``: one integer bin index per pixel), so the likelihood only
samples labels at its points and counts them (``histograms``), for all particles and parts
at once.

Default space: HSV with 8 hue x 4 saturation x 4 value bins (128 bins). Hue and
saturation change little under the shading of a moving limb, value keeps dark and bright
clothing apart. ``rgb`` quantises the three channels evenly instead.
"""

from __future__ import annotations

import functools
from collections.abc import Callable, Sequence

import cv2
import numpy as np

from hppf_ros.observe.errors import ObserveError

#: Label given to points that must not be counted (outside the image, occluded).
NO_LABEL = -1

# Value ranges of the uint8 channels OpenCV produces: HSV hue is 0..179.
_RANGES = {"hsv": (180, 256, 256), "rgb": (256, 256, 256)}


class ColourQuantiser:
    """Maps a uint8 RGB image to an ``(H, W)`` int16 bin-index image.

    The bin index of channel bins ``(b0, b1, b2)`` is ``(b0 * n1 + b1) * n2 + b2`` with
    ``b_k = floor(value_k * n_k / range_k)``. Hue (OpenCV's 0..179) is first shifted by half
    a bin, modulo 180, so that pure red is the centre of bin 0: unshifted, red sits on the
    wrap-around and sensor noise splits a red shirt between the first and the last bin.
    """

    def __init__(self, space: str = "hsv", bins: Sequence[int] = (8, 4, 4)) -> None:
        """Build the per-channel look-up tables."""
        if space not in _RANGES:
            raise ObserveError(f"observe.colour_space must be 'hsv' or 'rgb', got {space!r}")
        bins = tuple(int(b) for b in bins)
        if len(bins) != 3 or min(bins) < 1:
            raise ObserveError(f"observe.colour_bins: expected 3 positive counts, got {bins}")
        n_bins = bins[0] * bins[1] * bins[2]
        if n_bins > np.iinfo(np.int16).max:
            raise ObserveError(f"observe.colour_bins: {bins} gives {n_bins} bins, max 32767")
        self.space = space
        self.bins = bins
        self.n_bins = n_bins
        strides = (bins[1] * bins[2], bins[2], 1)
        values = np.arange(256)
        lut = np.empty((1, 256, 3), np.int16)
        for k, (n, rng, stride) in enumerate(zip(bins, _RANGES[space], strides, strict=True)):
            shifted = values.astype(np.float64)
            if space == "hsv" and k == 0:
                shifted = (shifted + 0.5 * rng / n) % rng  # centre bin 0 on red (hue wraps)
            lut[0, :, k] = np.minimum(np.floor(shifted * n / rng), n - 1) * stride
        self._lut = lut

    def labels(self, image: np.ndarray, frame_hw: tuple[int, int] | None = None,
               origin_rc: tuple[int, int] = (0, 0), use_numba: bool | None = None
               ) -> np.ndarray:
        """Bin index per pixel, int16 in ``[0, n_bins)``: ``(H, W)`` for an ``(H, W, 3)`` image.

        With ``frame_hw``, ``image`` is a region of a ``frame_hw (H, W)`` frame whose top
        left pixel is at ``origin_rc (row, col)``: the labels are written there into an
        ``(H, W)`` map that is ``NO_LABEL`` elsewhere (an observation's region).
        """
        height, width = image.shape[:2]
        frame_hw = (height, width) if frame_hw is None else frame_hw
        r0, c0 = origin_rc
        out = np.full(frame_hw, NO_LABEL, np.int16)
        if not image.size:
            return out
        converted = cv2.cvtColor(image, cv2.COLOR_RGB2HSV) if self.space == "hsv" else image
        kernel = _label_kernel(use_numba)
        if kernel is not None:
            kernel(converted, self._lut[0], r0, c0, out)
            return out
        parts = cv2.LUT(converted, self._lut)
        # Two saturating int16 adds of the split channels (sums < 32768 by construction):
        # faster than cv2.transform's float channel sum (docs/likelihood.md).
        b0, b1, b2 = cv2.split(parts)
        cv2.add(b0, b1, dst=b0)
        out[r0:r0 + height, c0:c0 + width] = cv2.add(b0, b2, dst=b0)
        return out


def _label_loops(converted: np.ndarray, lut: np.ndarray, r0: int, c0: int,
                 out: np.ndarray) -> None:
    """The look-up and channel sum of :meth:`ColourQuantiser.labels`, at ``(r0, c0)`` of ``out``.

    Compiled, one pass instead of OpenCV's look-up, split, two adds and the copy into the
    frame, each with its own int16 temporaries (docs/throughput.md).
    """
    height, width = converted.shape[:2]
    for i in range(height):
        for j in range(width):
            out[r0 + i, c0 + j] = (lut[converted[i, j, 0], 0] + lut[converted[i, j, 1], 1]
                                   + lut[converted[i, j, 2], 2])


@functools.cache
def _label_kernel(use_numba: bool | None) -> Callable[..., None] | None:
    """The compiled :func:`_label_loops`, or None for the OpenCV path (``likelihood.jit``).

    Imported on first use: ``hppf_ros.likelihood`` imports this package.
    """
    from hppf_ros.likelihood.jit import compile_loops, use_compiled

    return compile_loops(_label_loops) if use_compiled(use_numba, "colour labels") else None


def histograms(labels: np.ndarray, n_bins: int, valid: np.ndarray | None = None) -> np.ndarray:
    """Normalised histograms of bin labels: ``(..., N)`` -> ``(..., n_bins)`` float64.

    Labels outside ``[0, n_bins)`` (e.g. ``NO_LABEL`` from ``take(..., fill=-1)``) and
    points with ``valid == False`` are not counted. A histogram with no counted point is
    all zeros, so its Bhattacharyya coefficient with anything is 0 (distance 1). float64
    because ``sqrt(1 - coefficient)`` turns rounding error e into sqrt(e): float32 sums
    would put identical histograms 1e-4 apart.
    """
    labels = np.asarray(labels)
    if labels.ndim < 1:
        raise ObserveError("colour histograms: labels must have a last axis of samples")
    lead = labels.shape[:-1]
    rows = int(np.prod(lead, dtype=np.int64))
    flat = labels.reshape(rows, labels.shape[-1]).astype(np.int64)
    keep = (flat >= 0) & (flat < n_bins)
    if valid is not None:
        valid = np.asarray(valid, dtype=bool)
        if valid.shape != labels.shape:
            raise ObserveError(
                f"colour histograms: valid has shape {valid.shape}, expected {labels.shape}"
            )
        keep &= valid.reshape(keep.shape)
    flat += (np.arange(rows, dtype=np.int64) * n_bins)[:, None]
    counts = np.bincount(flat[keep], minlength=rows * n_bins).reshape(rows, n_bins)
    totals = counts.sum(axis=1, keepdims=True)
    hist = counts.astype(np.float64)
    np.divide(hist, totals, out=hist, where=totals > 0)
    return hist.reshape(*lead, n_bins)


def bhattacharyya_coefficient(hist: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``sum_b sqrt(h_b r_b)`` over the last axis, broadcasting ``reference`` (e.g. (parts, bins)).

    1 for identical normalised histograms, 0 for disjoint ones; float64 (see ``histograms``).
    """
    return np.sqrt(np.multiply(hist, reference, dtype=np.float64)).sum(axis=-1)


def bhattacharyya_distance(hist: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """``sqrt(1 - coefficient)`` in [0, 1]: 0 identical, 1 disjoint (Comaniciu et al.)."""
    bc = bhattacharyya_coefficient(hist, reference)
    return np.sqrt(np.clip(1.0 - bc, 0.0, 1.0))
