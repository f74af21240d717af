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

"""Foreground masks: HumanEva's per-pixel Gaussian background model and an adaptive one.

``GaussianBackground`` is the reference background subtraction of the HumanEva toolbox
(``BackgroundSubtraction.m``): every background recording ("set") gives each pixel and
channel a Gaussian (mean, variance over the set's frames, images as floats in [0, 1],
variance 0 replaced by 1e-3); the sets are the equally weighted components of a mixture,
and a pixel is foreground when

    sum_f (1/F) prod_c N(x_c | mean_fc, var_fc) < 1 / (256**3 * risk).

The products are far below the float range (risk 1e80 puts the threshold near 1e-88), so
the test is done in log space, and everything that does not depend on the frame is folded
into per-pixel constants when the model is built: with ``q_f = sum_c w_fc (x_c - m_fc)**2``
(``x`` in 0..255 units, ``w = 1 / (2 var 255**2)``) a single set is just ``q > T`` with a
per-pixel ``T``, and a mixture is a log-sum-exp over a handful of sets.

What it can see: the threshold sits ``log(256**3 risk)`` nats below the density peak, so a
pixel must differ from its background by many noise standard deviations. With sensor noise
of 3 grey levels and risk 1e80 (HumanEva-II C1, C4), a pixel is foreground when
``sum_c ((x_c - m_c) / sigma_c)**2 > ~420``: about 36 grey levels in every channel, or 62
in one. Risks are configurable per camera (``observe.bg_log10_risk``).

``AdaptiveBackground`` wraps OpenCV's MOG2 / KNN subtractors for sequences without
background recordings. Warm-up: its first frames only build the model (OpenCV marks
everything foreground on the first frame), so for the first ``warmup_frames`` frames the
mask is reported empty and ``ready`` is False; an empty mask scores every particle the same,
which makes the silhouette terms uninformative rather than misleading. On static
backgrounds both settle within a few frames (docs/likelihood.md), hence the default of 10
with a margin. As with any adaptive model, a person standing still for about
``history`` frames fades into the background.

Both are followed by ``remove_small_blobs`` (4-connected components smaller than
``min_blob_px`` pixels are removed, as in the toolbox).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import cv2
import numpy as np

from hppf_ros.config import ObserveConfig
from hppf_ros.observe.errors import ObserveError

#: Variance that replaces an exactly zero per-pixel variance (HumanEva toolbox), [0, 1]^2.
ZERO_VARIANCE = 1e-3

_LOG_256_CUBED = 3.0 * 8.0 * math.log(2.0)


def log10_risk_for(camera: str, cfg: ObserveConfig) -> float:
    """The configured log10 risk of ``camera``: its entry in ``bg_risk_cameras``, else default."""
    if len(cfg.bg_risk_cameras) != len(cfg.bg_log10_risk):
        raise ObserveError(
            f"observe.bg_risk_cameras has {len(cfg.bg_risk_cameras)} names but "
            f"observe.bg_log10_risk has {len(cfg.bg_log10_risk)} values"
        )
    for name, value in zip(cfg.bg_risk_cameras, cfg.bg_log10_risk, strict=True):
        if name == camera:
            return float(value)
    return float(cfg.bg_default_log10_risk)


def remove_small_blobs(mask: np.ndarray, min_px: int, keep_largest: bool = False) -> np.ndarray:
    """Drop 4-connected foreground components of fewer than ``min_px`` pixels.

    ``mask`` is ``(H, W)`` uint8 or bool, nonzero = foreground; returns uint8 0/1. With
    ``keep_largest`` only the largest surviving component is kept (the toolbox option).
    """
    mask = np.ascontiguousarray(mask, dtype=np.uint8) if mask.dtype != np.uint8 else mask
    if mask.size == 0:  # an empty region (OpenCV refuses empty arrays)
        return np.zeros(mask.shape, np.uint8)
    # Areas by histogram: cv2.connectedComponentsWithStats costs 3x more for stats we ignore.
    count, labels = cv2.connectedComponents(mask, connectivity=4, ltype=cv2.CV_32S)
    # Up to 256 labels (the usual case: a person and some noise specks) the labels fit in
    # uint8, where cv2.calcHist and cv2.LUT do the counting and the look-up in half the
    # time of np.bincount and np.take on the int32 labels.
    small = count <= 256
    if small:
        labels = labels.astype(np.uint8)
        areas = cv2.calcHist([labels], [0], None, [256], [0, 256]).ravel()[:count]
    else:
        areas = np.bincount(labels.ravel(), minlength=count)
    areas[0] = 0  # label 0 is the background
    keep = areas >= max(int(min_px), 1)
    if keep_largest and count > 1 and keep.any():
        keep = np.zeros_like(keep)
        keep[int(np.argmax(areas))] = True
    keep[0] = False
    if not small:
        return np.take(keep.astype(np.uint8), labels)
    table = np.zeros(256, np.uint8)
    table[:count] = keep
    return cv2.LUT(labels, table)


def _as_frame_sets(camera: str, background_sets: object) -> list[list[np.ndarray]]:
    """Normalise the accepted inputs to a list of sets, each a list of (H, W, 3) frames.

    Accepted: one set given as a list of frames or an ``(N, H, W, 3)`` array, or a list of
    such sets (mixture components).
    """
    if isinstance(background_sets, np.ndarray):
        background_sets = [background_sets]
    if not isinstance(background_sets, Sequence) or len(background_sets) == 0:
        raise ObserveError(f"camera {camera}: expected background frames, got none")
    first = background_sets[0]
    if isinstance(first, np.ndarray) and first.ndim == 3:
        background_sets = [background_sets]  # a single set given as a list of frames
    sets: list[list[np.ndarray]] = []
    for i, s in enumerate(background_sets):
        frames = list(s) if isinstance(s, np.ndarray) and s.ndim == 4 else s
        if not isinstance(frames, Sequence) or len(frames) == 0:
            raise ObserveError(f"camera {camera}: background set {i} has no frames")
        sets.append(list(frames))
    return sets


def check_background_size(camera: str, background_sets: object, size_hw: tuple[int, int],
                          source: str) -> None:
    """Refuse background frames whose size differs from the camera's, before tracking.

    ``size_hw`` is the camera's ``(height, width)`` in pixels, ``source`` where the frames
    came from (a bag and its ``/<cam>/background`` topic, a HumanEva tree), for the
    message: a wrong-sized background usually means frames of another camera or a resized
    copy, and the user needs to know which file to look at.
    """
    expected = (int(size_hw[0]), int(size_hw[1]))
    for i, frames in enumerate(_as_frame_sets(camera, background_sets)):
        for j, frame in enumerate(frames):
            got = tuple(int(n) for n in np.shape(frame)[:2])
            if got != expected:
                raise ObserveError(
                    f"camera {camera}: background frames from {source} are {got} (H, W) px "
                    f"(set {i} frame {j}) but the camera is {expected} (H, W) px"
                )


def _moments(frames: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel mean and sample variance (N - 1) of uint8 frames, as floats in [0, 1].

    Sum, sum of squares, mean and variance are accumulated in place in three full-frame
    float64 arrays (7.7 MB each at 656x490) instead of a new array per operation: the
    same operations in the same order, so the same numbers, at a third of the peak
    memory (a tracker node learns the model while tracking; docs/throughput.md).
    """
    total = total_sq = None
    for frame in frames:
        x = np.asarray(frame).astype(np.float64)
        x /= 255.0
        if total is None:
            total, total_sq = x, x * x
        else:
            total += x
            x *= x
            total_sq += x
        del x
    n = len(frames)
    mean = total
    mean /= n
    if n == 1:
        return mean, mean * 0.0
    square = np.multiply(n, mean)
    square *= mean
    var = total_sq
    var -= square
    del square
    np.maximum(var, 0.0, out=var)
    var /= n - 1
    return mean, var


class GaussianBackground:
    """HumanEva's per-pixel Gaussian mixture background model (see the module docstring).

    Construct from per-set means and variances (``from_moments``, e.g. a HumanEva
    ``Background_(<CAM>).mat``) or learn them from frames (``fit``).
    """

    def __init__(
        self,
        means: Sequence[np.ndarray],
        variances: Sequence[np.ndarray],
        log10_risk: float,
        camera: str = "camera",
    ) -> None:
        """Fold the per-set moments (floats in [0, 1], ``(H, W, 3)`` each) into constants."""
        if len(means) == 0 or len(means) != len(variances):
            raise ObserveError(
                f"camera {camera}: need as many background means as variances (>= 1), "
                f"got {len(means)} and {len(variances)}"
            )
        shape = np.shape(means[0])
        for i, (m, v) in enumerate(zip(means, variances, strict=True)):
            if np.shape(m) != shape or np.shape(v) != shape or len(shape) != 3 or shape[2] != 3:
                raise ObserveError(
                    f"camera {camera}: background set {i} has mean {np.shape(m)} and variance "
                    f"{np.shape(v)}, expected both (H, W, 3) like set 0 {shape}"
                )
        self.camera = camera
        self.shape = (int(shape[0]), int(shape[1]))
        self.log10_risk = float(log10_risk)
        n_sets = len(means)
        log_threshold = -_LOG_256_CUBED - self.log10_risk * math.log(10.0)
        self._mean255: list[np.ndarray] = []
        self._weight: list[np.ndarray] = []
        # Per-set per-pixel log-density offset relative to the threshold:
        # log((1/F) prod_c N(x_c)) - log_threshold = offset - q.
        self._offset: list[np.ndarray] = []
        for m, v in zip(means, variances, strict=True):
            var = np.asarray(v, dtype=np.float64)
            if not np.all(np.isfinite(var)) or np.any(var < 0):
                raise ObserveError(f"camera {camera}: background variances must be finite, >= 0")
            var = np.where(var == 0.0, ZERO_VARIANCE, var)
            self._mean255.append(np.ascontiguousarray(np.asarray(m) * 255.0, dtype=np.float32))
            # The same operations as 1 / (2 var 255^2) and -0.5 sum log(2 pi var), in
            # order (bit-identical), on one scratch array: each full-frame float64
            # temporary is 7.7 MB at 656x490, and a node learns this model while tracking.
            scratch = np.multiply(2.0, var)
            scratch *= 255.0**2
            np.divide(1.0, scratch, out=scratch)
            self._weight.append(np.ascontiguousarray(scratch, np.float32))
            np.multiply(2.0 * math.pi, var, out=scratch)
            del var
            np.log(scratch, out=scratch)
            offset = scratch.sum(axis=2)
            del scratch
            offset *= -0.5
            offset -= math.log(n_sets)
            offset -= log_threshold
            self._offset.append(np.ascontiguousarray(offset, dtype=np.float32))
        self._ones = np.ones((1, 3), np.float32)

    @classmethod
    def fit(
        cls, background_sets: object, log10_risk: float, camera: str = "camera"
    ) -> GaussianBackground:
        """Learn per-set means and variances from uint8 RGB frames.

        ``background_sets``: one set (a list of ``(H, W, 3)`` uint8 frames or an
        ``(N, H, W, 3)`` array) or a list of sets, one mixture component each. The
        variance is the sample variance (N - 1, as MATLAB's ``var``), 0 for a single frame.
        """
        sets = _as_frame_sets(camera, background_sets)
        means, variances = [], []
        shape = None
        for i, frames in enumerate(sets):
            for j, frame in enumerate(frames):
                frame = np.asarray(frame)
                if frame.dtype != np.uint8 or frame.ndim != 3 or frame.shape[2] != 3:
                    raise ObserveError(
                        f"camera {camera}: background set {i} frame {j}: expected (H, W, 3) "
                        f"uint8 RGB, got {frame.shape} {frame.dtype}"
                    )
                if shape is None:
                    shape = frame.shape
                elif frame.shape != shape:
                    raise ObserveError(
                        f"camera {camera}: background set {i} frame {j} is {frame.shape}, "
                        f"expected {shape} like the first frame"
                    )
            mean, var = _moments(frames)
            means.append(mean)
            variances.append(var)
        return cls(means, variances, log10_risk, camera)

    @property
    def ready(self) -> bool:
        """Always True: a model learnt from background frames needs no warm-up."""
        return True

    @property
    def n_sets(self) -> int:
        """Number of mixture components (background recordings)."""
        return len(self._mean255)

    def log_margin(self, image: np.ndarray) -> np.ndarray:
        """``log(mixture likelihood) - log(threshold)`` per pixel, ``(H, W)`` float32.

        Negative = foreground. Exposed for diagnostics and for choosing a risk.
        """
        terms = [self._set_margin(image, f) for f in range(self.n_sets)]
        if len(terms) == 1:
            return terms[0]
        return _logsumexp(np.stack(terms))

    def _set_margin(self, image: np.ndarray, f: int,
                    window: tuple[slice, slice] = (slice(None), slice(None))) -> np.ndarray:
        """Set ``f``'s margin of ``image``, which is the model's pixels ``window``."""
        d = cv2.subtract(image, self._mean255[f][window], dtype=cv2.CV_32F)
        cv2.multiply(d, d, dst=d)
        cv2.multiply(d, self._weight[f][window], dst=d)
        q = cv2.transform(d, self._ones)
        return cv2.subtract(self._offset[f][window], q)

    def foreground(self, image: np.ndarray, region: tuple[int, int, int, int] | None = None
                   ) -> np.ndarray:
        """Raw foreground mask ``(H, W)`` uint8 0/1 of a uint8 RGB image (before blob removal).

        ``region (c0, r0, c1, r1)``: only those pixels, ``(r1 - r0, c1 - c0)`` (the same
        per-pixel numbers as the whole image's mask there).
        """
        window = (slice(None), slice(None))
        if region is not None:
            c0, r0, c1, r1 = region
            window = (slice(r0, r1), slice(c0, c1))
            image = image[window]
        if image.size == 0:  # a region off the image's side (OpenCV refuses empty arrays)
            return np.zeros(image.shape[:2], np.uint8)
        if self.n_sets == 1:
            d = cv2.subtract(image, self._mean255[0][window], dtype=cv2.CV_32F)
            cv2.multiply(d, d, dst=d)
            cv2.multiply(d, self._weight[0][window], dst=d)
            q = cv2.transform(d, self._ones)
            return (q > self._offset[0][window]).view(np.uint8)
        # The mixture's log-sum-exp lies in [top, top + log F] with top the best set's
        # margin, so only pixels with top in [-log F, 0) need it evaluated exactly.
        terms = [self._set_margin(image, f, window) for f in range(self.n_sets)]
        top = terms[0]
        for t in terms[1:]:
            top = cv2.max(top, t)
        fg = top < 0.0
        unsure = fg & (top >= -math.log(self.n_sets))
        if unsure.any():
            fg[unsure] = _logsumexp(np.stack([t[unsure] for t in terms])) < 0.0
        return fg.view(np.uint8)


def _logsumexp(stacked: np.ndarray) -> np.ndarray:
    """``log(sum(exp(stacked), axis=0))`` without overflow; ``stacked`` is overwritten."""
    top = stacked.max(axis=0)
    np.subtract(stacked, top, out=stacked)
    np.exp(stacked, out=stacked)
    return top + np.log(stacked.sum(axis=0))


class AdaptiveBackground:
    """OpenCV MOG2 / KNN background subtraction for sequences without background frames.

    See the module docstring for the warm-up behaviour. ``threshold`` is MOG2's
    ``varThreshold`` (squared Mahalanobis distance) or KNN's ``dist2Threshold`` (squared
    distance in grey levels); ``learning_rate`` -1 lets OpenCV use 1 / min(frames, history).
    """

    def __init__(
        self,
        method: str = "mog2",
        history: int = 100,
        threshold: float = 16.0,
        learning_rate: float = -1.0,
        warmup_frames: int = 10,
        camera: str = "camera",
    ) -> None:
        """Create the OpenCV subtractor (shadow detection off: shadows are not people)."""
        if method == "mog2":
            self._sub = cv2.createBackgroundSubtractorMOG2(
                history=int(history), varThreshold=float(threshold), detectShadows=False
            )
        elif method == "knn":
            self._sub = cv2.createBackgroundSubtractorKNN(
                history=int(history), dist2Threshold=float(threshold), detectShadows=False
            )
        else:
            raise ObserveError(
                f"camera {camera}: observe.adaptive_method must be 'mog2' or 'knn', got {method!r}"
            )
        if warmup_frames < 1:
            raise ObserveError(f"camera {camera}: observe.adaptive_warmup_frames must be >= 1")
        self.camera = camera
        self.method = method
        self.learning_rate = float(learning_rate)
        self.warmup_frames = int(warmup_frames)
        self.frames_seen = 0

    @property
    def ready(self) -> bool:
        """Whether the warm-up is over (the next masks are real, not empty)."""
        return self.frames_seen >= self.warmup_frames

    def foreground(self, image: np.ndarray, region: tuple[int, int, int, int] | None = None
                   ) -> np.ndarray:
        """Update the model with ``image`` and return its mask ``(H, W)`` uint8 0/1.

        Empty during the warm-up (the first ``warmup_frames`` calls). ``region (c0, r0,
        c1, r1)``: the mask of those pixels only; the model still learns the whole image.
        """
        was_ready = self.ready
        raw = self._sub.apply(image, learningRate=self.learning_rate)
        self.frames_seen += 1
        if region is not None:
            c0, r0, c1, r1 = region
            raw = raw[r0:r1, c0:c1]
        if not was_ready:
            return np.zeros(raw.shape, np.uint8)
        return (raw > 127).view(np.uint8)
