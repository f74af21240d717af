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

"""One camera's observation of one frame, computed once and shared by every particle.

``Observer`` holds a camera's background model and settings; ``observe(image)`` returns
an ``Observation`` whose maps are C-contiguous ``(H, W)`` arrays ready for
``hppf_ros.observe.sampling`` look-ups:

- ``foreground`` uint8 0/1: background subtraction, small blobs removed;
- ``foreground_map`` float32: the mask blurred by a Gaussian of
  ``foreground_blur_sigma_px`` (0 = the mask itself), so the silhouette term degrades
  smoothly with projection error instead of flipping at the silhouette border;
- ``foreground_integral`` int32 ``(H + 1, W + 1)``: ``cv2.integral`` of the mask, for
  foreground counts in boxes (``sampling.box_sums``), used by the global likelihood;
- ``edges`` uint8 0/1 and ``edge_map`` float32 proximity ``exp(-d / scale)`` (``edges``),
  computed on first access (from the image kept for it): the edge cue is off by
  default, and the distance transform behind ``edge_map`` is the costliest map here;
- ``colour`` int16 bin labels (``colour``), ``colour_bins`` of them;
- ``foreground_ready`` False while an adaptive background model warms up (its mask is
  then empty; see ``background``).

The cost per camera and frame is in docs/likelihood.md (``test_observe_scene`` prints it).

Regions. While tracking, the body covers a few percent of each image, and the likelihood
reads the maps only around the particles. ``observe(image, region)`` computes the maps in
the pixel box ``region = (c0, r0, c1, r1)`` only (:func:`region_around` grows the tracker's
body extent into one) and gives background outside it: mask and maps 0, colour
``NO_LABEL``. Inside, every map is the full-frame one wherever the pixel's neighbourhood
is inside the region (all per-pixel operations; the blur reaches ``4 sigma`` and blob
removal sees components cut by the region's border), which is what the tracker's margin
is for. An adaptive background model still learns from the whole image.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence

import cv2
import numpy as np

from hppf_ros.config import ObserveConfig
from hppf_ros.frame import FrameSet
from hppf_ros.observe.background import (
    AdaptiveBackground,
    GaussianBackground,
    log10_risk_for,
    remove_small_blobs,
)
from hppf_ros.observe.colour import ColourQuantiser
from hppf_ros.observe.edges import grey, non_edges, proximity
from hppf_ros.observe.errors import ObserveError

#: A pixel box ``(c0, r0, c1, r1)``: columns ``c0 <= col < c1``, rows ``r0 <= row < r1``.
Region = tuple[int, int, int, int]


@dataclasses.dataclass(frozen=True)
class EdgeSource:
    """What the edge maps of one image are made from: the RGB image and the settings.

    The grey image is made with the maps, on first access: the edge cue is off by default.
    """

    image: np.ndarray
    threshold: float
    distance_scale_px: float

    def maps(self) -> tuple[np.ndarray, np.ndarray]:
        """``(edges uint8 0/1, edge_map float32 proximity)``, both ``(H, W)``."""
        non_edge = non_edges(grey(self.image), self.threshold)
        return (non_edge == 0).view(np.uint8), proximity(non_edge, self.distance_scale_px)


def region_around(extent: Sequence[float], growth: float, margin_px: float,
                  shape: tuple[int, int]) -> Region:
    """The pixel box around ``extent (u0, v0, u1, v1)`` (pixels), grown and clipped.

    Grown by ``growth`` times its width (height) on the left and right (top and bottom),
    then by ``margin_px`` pixels on every side, rounded outwards and clipped to the image
    ``shape (H, W)``.
    """
    u0, v0, u1, v1 = (float(x) for x in extent)
    du = growth * (u1 - u0) + margin_px
    dv = growth * (v1 - v0) + margin_px
    height, width = int(shape[0]), int(shape[1])
    c0 = min(max(int(np.floor(u0 - du)), 0), width)
    r0 = min(max(int(np.floor(v0 - dv)), 0), height)
    c1 = min(max(int(np.ceil(u1 + du)) + 1, c0), width)
    r1 = min(max(int(np.ceil(v1 + dv)) + 1, r0), height)
    return c0, r0, c1, r1


@dataclasses.dataclass
class Observation:
    """Per-frame, per-camera observation maps (see the module docstring)."""

    camera: str
    foreground: np.ndarray
    foreground_map: np.ndarray
    foreground_integral: np.ndarray
    edge_source: EdgeSource
    colour: np.ndarray
    colour_bins: int
    foreground_ready: bool = True
    _edge_maps: tuple[np.ndarray, np.ndarray] | None = dataclasses.field(
        default=None, init=False, repr=False, compare=False)

    @property
    def shape(self) -> tuple[int, int]:
        """Image size ``(H, W)`` in pixels."""
        return (int(self.foreground.shape[0]), int(self.foreground.shape[1]))

    def _edges_computed(self) -> tuple[np.ndarray, np.ndarray]:
        if self._edge_maps is None:
            self._edge_maps = self.edge_source.maps()
        return self._edge_maps

    @property
    def edges(self) -> np.ndarray:
        """Sobel edge mask ``(H, W)`` uint8 0/1 (computed on first access)."""
        return self._edges_computed()[0]

    @property
    def edge_map(self) -> np.ndarray:
        """Edge proximity ``exp(-d / scale)`` ``(H, W)`` float32 (computed on first access)."""
        return self._edges_computed()[1]


class Observer:
    """Turns one camera's images into ``Observation`` s.

    With ``background`` frames (one set, or a list of sets = mixture components) the
    HumanEva Gaussian model is learnt once here; without, an adaptive OpenCV model is used
    and warms up on the first ``observe.adaptive_warmup_frames`` frames (their
    observations have ``foreground_ready == False`` and an empty mask).
    """

    def __init__(
        self,
        camera: str,
        cfg: ObserveConfig | None = None,
        background: object | None = None,
        shape: tuple[int, int] | None = None,
    ) -> None:
        """Build the camera's models; ``shape`` ``(H, W)`` is checked against every image."""
        cfg = cfg if cfg is not None else ObserveConfig()
        self.camera = camera
        self.cfg = cfg
        if cfg.edge_distance_scale_px <= 0:
            raise ObserveError(f"camera {camera}: observe.edge_distance_scale_px must be > 0")
        if cfg.foreground_blur_sigma_px < 0:
            raise ObserveError(f"camera {camera}: observe.foreground_blur_sigma_px must be >= 0")
        self.model: GaussianBackground | AdaptiveBackground
        if background is not None:
            self.model = GaussianBackground.fit(background, log10_risk_for(camera, cfg), camera)
            if shape is not None and tuple(shape) != self.model.shape:
                raise ObserveError(
                    f"camera {camera}: background frames are {self.model.shape} (H, W), "
                    f"camera is {tuple(shape)}"
                )
            shape = self.model.shape
        else:
            self.model = AdaptiveBackground(
                cfg.adaptive_method,
                cfg.adaptive_history,
                cfg.adaptive_threshold,
                cfg.adaptive_learning_rate,
                cfg.adaptive_warmup_frames,
                camera,
            )
        self.shape = None if shape is None else (int(shape[0]), int(shape[1]))
        self.quantiser = ColourQuantiser(cfg.colour_space, cfg.colour_bins)

    def _check(self, image: np.ndarray) -> np.ndarray:
        if not isinstance(image, np.ndarray):
            raise ObserveError(f"camera {self.camera}: expected a numpy image, got {type(image)}")
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise ObserveError(
                f"camera {self.camera}: expected an (H, W, 3) uint8 RGB image, "
                f"got {image.shape} {image.dtype}"
            )
        if self.shape is None:
            self.shape = (image.shape[0], image.shape[1])  # adaptive model: first image
        elif image.shape[:2] != self.shape:
            raise ObserveError(
                f"camera {self.camera}: image is {image.shape[:2]} (H, W), expected {self.shape}"
            )
        return np.ascontiguousarray(image)

    def observe(self, image: np.ndarray, region: Region | None = None) -> Observation:
        """All maps of one uint8 RGB ``(H, W, 3)`` image, in ``region`` only if given.

        ``region (c0, r0, c1, r1)`` pixels (see the module docstring; clipped to the
        image): outside it the maps read as background. None: the whole image.
        """
        cfg = self.cfg
        image = self._check(image)
        height, width = image.shape[:2]
        if region is not None:
            c0, r0, c1, r1 = (int(x) for x in region)
            c0, c1 = min(max(c0, 0), width), min(max(c1, 0), width)
            r0, r1 = min(max(r0, 0), height), min(max(r1, 0), height)
            if (c0, r0, c1, r1) == (0, 0, width, height):
                region = None
            else:
                region = (c0, r0, max(c1, c0), max(r1, r0))
        ready = self.model.ready
        raw = self.model.foreground(image, region)
        mask = remove_small_blobs(raw, cfg.min_blob_px, cfg.keep_largest_blob)
        fg_map = np.zeros((height, width), np.float32)
        window = (slice(None), slice(None)) if region is None else (
            slice(region[1], region[3]), slice(region[0], region[2]))
        _blur_into(mask, cfg.foreground_blur_sigma_px, fg_map[window])
        colour = self.quantiser.labels(image[window], (height, width),
                                       (window[0].start or 0, window[1].start or 0))
        if region is not None:
            mask = _embed(mask, (height, width), region)
        integral = cv2.integral(mask, sdepth=cv2.CV_32S)
        return Observation(
            camera=self.camera,
            foreground=mask,
            foreground_map=fg_map,
            foreground_integral=integral,
            edge_source=EdgeSource(image, cfg.edge_threshold, cfg.edge_distance_scale_px),
            colour=colour,
            colour_bins=self.quantiser.n_bins,
            foreground_ready=ready,
        )


def _blur_into(mask: np.ndarray, sigma_px: float, out: np.ndarray) -> None:
    """``out`` (float32, the mask's shape) = ``mask`` blurred by a Gaussian of ``sigma_px``.

    Written in place: ``out`` is the region's window of the full-frame map, which saves
    the region-sized map and its copy into the frame (docs/throughput.md).
    """
    if sigma_px <= 0 or not mask.size:
        out[...] = mask
        return
    blurred = cv2.GaussianBlur(mask.astype(np.float32), (0, 0), sigma_px, dst=out,
                               borderType=cv2.BORDER_REPLICATE)
    if not np.shares_memory(blurred, out):  # OpenCV could not write the view itself
        out[...] = blurred


def _embed(values: np.ndarray, shape: tuple[int, int], region: Region) -> np.ndarray:
    """A full ``shape`` map of zeros with ``values`` (the region's map) at ``region``."""
    out = np.zeros(shape, values.dtype)
    c0, r0, c1, r1 = region
    out[r0:r1, c0:c1] = values
    return out


def observe_frame_set(
    frame_set: FrameSet, observers: Mapping[str, Observer] | Sequence[Observer],
    regions: Mapping[str, Region] | None = None,
) -> list[Observation]:
    """Observations of every view of ``frame_set``, in view order.

    ``observers`` is keyed by camera name (a sequence is keyed by ``Observer.camera``);
    a view without an observer is an error naming the camera. ``regions``: per camera
    name, the pixel box to observe (``Observer.observe``); a camera without one is
    observed whole.
    """
    by_name = observers if isinstance(observers, Mapping) else {o.camera: o for o in observers}
    regions = regions or {}
    out = []
    for view in frame_set.views:
        observer = by_name.get(view.name)
        if observer is None:
            raise ObserveError(
                f"frame set {frame_set.stamp_ns}: no observer for camera {view.name!r} "
                f"(have {sorted(by_name)})"
            )
        out.append(observer.observe(view.image, regions.get(view.name)))
    return out
