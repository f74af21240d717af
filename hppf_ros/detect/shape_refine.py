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


"""The detected body's size, refined from the silhouettes over the first tracked frame sets.

A detected start has the adult proportion shape (:mod:`hppf_ros.detect.proportions`)
scaled by one frame set's hull top, which moves the body length by +-3 % over a gait.
The tracked frame sets that follow show the body in other poses; this module scores a few
uniformly scaled copies of the detected shape on them and picks the size the silhouettes
agree with best.

Why the silhouette overlap and not the body likelihood: the likelihood cannot choose the
size (docs/detection.md): its part terms (the share of a part's points on the
foreground) fall as the body grows and its global term (foreground nobody explains) rises,
and their sum prefers the smallest body tried, at the true poses too. The overlap
``2 |model & foreground| / (|model| + |foreground|)`` (Dice, summed over the cameras and
frame sets) weighs a pixel of uncovered foreground and a pixel of covered background the
same, so neither a small nor a large body is favoured for its own sake.

Only the overall size is refined: at the true poses the overlap does not single out one
bone's length (a shin 10 % too long or a head 10 % too short scored above the true shape;
docs/detection-bench.md), while it peaks near the true size of the whole body.

Per frame set and scale ``s``: the estimate with its pelvis height scaled by ``s`` (the
body grown about the floor), its root position then refined (``filters.refine``, with
that scale's likelihood: a body of another size stands elsewhere), its outline drawn in
every camera (the exact frustum outlines, ``likelihood.footprint.outline_polygons``) and
counted against the foreground mask. After ``frame_sets`` frame sets the scale of the
best summed overlap, moved to the vertex of the parabola through it and its neighbours,
is the result. Deterministic: no random draws.

Off by default (``ShapeRefineSettings.frame_sets = 0``): at the tracked (not the true)
poses the overlap chose bodies 1-3 % larger than the detected one on all three test
sequences, and the tracks after the swap were worse on two of them (docs/detection-bench.md).
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence

import cv2
import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.config import FilterConfig, TrackerConfig
from hppf_ros.filters.refine import refine
from hppf_ros.likelihood import BodyLikelihood
from hppf_ros.likelihood.footprint import outline_polygons
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.model.params import PARAM_INDEX
from hppf_ros.model.shape import BodyShape
from hppf_ros.observe import Observation

#: Points per end rim of a drawn frustum outline (its convex hull is filled).
OUTLINE_POINTS = 12


@dataclasses.dataclass(frozen=True)
class ShapeRefineSettings:
    """How the size is refined (defaults measured in ``docs/detection-bench.md``).

    ``frame_sets``: tracked frame sets scored before the shape is replaced (0, the
    default: off; it made tracking worse where measured, docs/detection-bench.md);
    ``scale_step`` / ``scale_steps``: the scales tried, ``1 +- k scale_step`` for
    ``k <= scale_steps``; ``root_rounds`` / ``root_span_m``: the root refinement of each
    scaled pose (rounds, +- m).
    """

    frame_sets: int = 0
    scale_step: float = 0.02
    scale_steps: int = 3
    root_rounds: int = 2
    root_span_m: float = 0.05

    def __post_init__(self) -> None:
        if self.frame_sets < 0 or self.scale_steps < 1 or self.root_rounds < 0:
            raise ValueError(f"shape refinement: frame_sets >= 0, scale_steps >= 1 and "
                             f"root_rounds >= 0 needed, got {self.frame_sets}, "
                             f"{self.scale_steps}, {self.root_rounds}")
        if not 0 < self.scale_step * self.scale_steps < 0.5 or self.root_span_m <= 0:
            raise ValueError(f"shape refinement: 0 < scale_step x scale_steps < 0.5 and "
                             f"root_span_m > 0 needed, got {self.scale_step} x "
                             f"{self.scale_steps}, {self.root_span_m}")


@dataclasses.dataclass(frozen=True)
class RefinedShape:
    """The outcome: ``scale`` of the detected shape, the ``shape`` itself, the scores.

    ``scales (V,)`` tried and their summed ``overlap (V,)`` (Dice, 0-1); ``frame_sets``
    scored; ``seconds`` of scoring in all (wall time).
    """

    scale: float
    shape: BodyShape
    scales: np.ndarray
    overlap: np.ndarray
    frame_sets: int
    seconds: float


def silhouette_counts(params: np.ndarray, shape: BodyShape, cameras: Sequence[Camera],
                      observations: Sequence[Observation]) -> tuple[int, int, int]:
    """``(model & foreground, model, foreground)`` pixels of one pose over the cameras.

    The model's pixels are the union of its ten frustum outlines (convex hulls of the
    projected end rims), drawn in the box they span; the foreground is the observation's
    binary mask. Observations are matched to ``cameras`` by name (a missing camera is
    left out).
    """
    by_name = {cam.name: cam for cam in cameras}
    pose = forward_kinematics(np.asarray(params, float)[None], shape)
    inter = model = fg = 0
    for obs in observations:
        cam = by_name[obs.camera]
        mask = np.asarray(obs.foreground) > 0
        fg += int(np.count_nonzero(mask))
        polys = outline_polygons(pose, shape, cam, OUTLINE_POINTS)[0]
        polys = [p for p in polys if np.all(np.isfinite(p))]
        if not polys:
            continue
        every = np.concatenate(polys)
        u0, v0 = np.maximum(np.floor(every.min(axis=0)).astype(int), 0)
        u1 = min(int(np.ceil(every[:, 0].max())) + 1, cam.width)
        v1 = min(int(np.ceil(every[:, 1].max())) + 1, cam.height)
        if u1 <= u0 or v1 <= v0:
            continue
        canvas = np.zeros((v1 - v0, u1 - u0), np.uint8)
        for p in polys:
            hull = cv2.convexHull((p - (u0, v0)).astype(np.float32))
            cv2.fillConvexPoly(canvas, np.round(hull).astype(np.int32), 1)
        drawn = canvas.astype(bool)
        model += int(np.count_nonzero(drawn))
        inter += int(np.count_nonzero(drawn & mask[v0:v1, u0:u1]))
    return inter, model, fg


def parabola_vertex(x: np.ndarray, y: np.ndarray) -> float:
    """Where the parabola through the best point of ``y`` and its neighbours peaks.

    ``x`` evenly spaced; at either end (or on a flat top) the best ``x`` itself.
    """
    i = int(np.argmax(y))
    if i == 0 or i == len(y) - 1:
        return float(x[i])
    curve = y[i - 1] - 2 * y[i] + y[i + 1]
    if curve >= 0:
        return float(x[i])
    step = float(x[1] - x[0])
    return float(x[i] + 0.5 * step * (y[i - 1] - y[i + 1]) / curve)


class ShapeRefiner:
    """Scores scaled copies of ``shape`` on tracked frame sets; :meth:`result` when done.

    Feed every tracked frame set's estimate and observations to :meth:`add` until
    :attr:`done`. ``config`` supplies the likelihood's and model's settings for the root
    refinement (colour off: the references belong to the tracker's shape).
    """

    def __init__(self, shape: BodyShape, cameras: Sequence[Camera],
                 config: TrackerConfig | None = None,
                 settings: ShapeRefineSettings | None = None) -> None:
        self.settings = ShapeRefineSettings() if settings is None else settings
        s = self.settings
        config = TrackerConfig() if config is None else config
        self.shape = shape
        self.cameras = tuple(cameras)
        self.scales = 1.0 + s.scale_step * np.arange(-s.scale_steps, s.scale_steps + 1)
        self.shapes = [shape.scaled(f) for f in self.scales]
        likelihood_config = dataclasses.replace(config.likelihood, colour=False)
        self._likelihoods = [BodyLikelihood(sh, self.cameras, likelihood_config, config.model)
                             for sh in self.shapes]
        self._root = dataclasses.replace(
            FilterConfig(), refine_columns=["root_x", "root_y", "root_z"],
            refine_rounds=s.root_rounds, refine_steps=5, refine_position_m=s.root_span_m)
        self._counts = np.zeros((len(self.scales), 3))
        self.frame_sets = 0
        self.seconds = 0.0

    @property
    def done(self) -> bool:
        """Whether enough frame sets were scored for :meth:`result`."""
        return self.frame_sets >= self.settings.frame_sets

    def add(self, params: np.ndarray, observations: Sequence[Observation]) -> None:
        """Score every scale on one tracked frame set (its estimate ``params (24,)``)."""
        start = time.perf_counter()
        z = PARAM_INDEX["root_z"]
        for v, (factor, shape, likelihood) in enumerate(
                zip(self.scales, self.shapes, self._likelihoods, strict=True)):
            pose = np.asarray(params, float).copy()
            pose[z] *= factor
            if self.settings.root_rounds:
                likelihood.set_observations(observations)
                pose = refine(pose, likelihood, self._root).params
            self._counts[v] += silhouette_counts(pose, shape, self.cameras, observations)
        self.frame_sets += 1
        self.seconds += time.perf_counter() - start

    def overlap(self) -> np.ndarray:
        """``(V,)`` Dice of each scale over the frame sets scored so far."""
        inter, model, fg = self._counts.T
        total = model + fg
        return np.divide(2 * inter, total, out=np.zeros_like(total), where=total > 0)

    def result(self) -> RefinedShape:
        """The best scale (parabola vertex, within the scales tried) and its shape."""
        overlap = self.overlap()
        scale = float(np.clip(parabola_vertex(self.scales, overlap),
                              self.scales[0], self.scales[-1]))
        return RefinedShape(scale, self.shape.scaled(scale), self.scales.copy(), overlap,
                            self.frame_sets, self.seconds)
