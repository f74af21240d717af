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


"""The one scorer: a tracked sequence against its ground truth -> :class:`Scores`.

``hppf track``, the benchmarks, the demo (which scores what the node published) and the
tests all report the same numbers under the same names, so a table in the README, a
benchmark JSON and a demo report can be compared line by line. Only tracked frames are
scored: a frame whose estimate is an initialisation at the ground truth scores 0 mm by
construction and is left out (``scored`` false). Frames without valid ground truth are
kept in the per-frame series as ``None`` and skipped by the means (HumanEva metric rules,
``hppf_ros.evaluate.metrics``).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hppf_ros.evaluate.metrics import Projector, error_2d, error_3d
from hppf_ros.joints import JOINT_GROUPS, N_JOINTS

#: A frame whose mean 3D error exceeds this (mm) counts as a failure (the goal: none).
FAILED_FRAME_MM = 100.0


@dataclasses.dataclass
class Scores:
    """HumanEva errors of the scored frames (mm, px), per frame and summarised.

    Per-frame arrays are ``(T,)`` over the scored frames, NaN where the ground truth is
    invalid; ``per_camera_px`` maps a camera name to its ``(T,)`` 2D errors.
    """

    stamps_ns: list[int]
    abs_mm: np.ndarray
    rel_mm: np.ndarray
    per_camera_px: dict[str, np.ndarray]
    per_group_mm: dict[str, np.ndarray]
    tracker_lost: np.ndarray
    timings_ms: list[dict[str, float]]
    evaluations: list[dict[str, int]]

    @property
    def n_frames(self) -> int:
        """Scored frames (valid ground truth or not)."""
        return len(self.stamps_ns)

    @property
    def mean_abs_mm(self) -> float:
        """Mean 3D absolute error over frames with valid ground truth (NaN if none)."""
        return _nanmean(self.abs_mm)

    @property
    def mean_rel_mm(self) -> float:
        """Mean pelvis-aligned 3D error (NaN if no frame has valid ground truth)."""
        return _nanmean(self.rel_mm)

    @property
    def mean_px(self) -> float:
        """2D error averaged over the cameras (each camera's mean first)."""
        means = [_nanmean(v) for v in self.per_camera_px.values()]
        means = [m for m in means if math.isfinite(m)]
        return float(np.mean(means)) if means else math.nan

    @property
    def max_frame_mm(self) -> float:
        """The worst frame's mean 3D error."""
        finite = self.abs_mm[np.isfinite(self.abs_mm)]
        return float(finite.max()) if finite.size else math.nan

    @property
    def frames_failed(self) -> int:
        """Frames whose mean 3D error exceeds :data:`FAILED_FRAME_MM`."""
        return int(np.count_nonzero(np.nan_to_num(self.abs_mm, nan=0.0) > FAILED_FRAME_MM))

    def stage_ms(self, stage: str) -> np.ndarray:
        """``(T,)`` milliseconds of one timing stage (0 where not reported)."""
        return np.array([t.get(stage, 0.0) for t in self.timings_ms], dtype=float)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary and per-frame series; the names every report uses."""
        totals = self.stage_ms("total")
        stages = sorted({k for t in self.timings_ms for k in t})
        return {
            "frames": self.n_frames,
            "stamps_ns": [int(s) for s in self.stamps_ns],
            "error_3d_abs_mm": _json(self.mean_abs_mm),
            "error_3d_rel_mm": _json(self.mean_rel_mm),
            "error_2d_px": _json(self.mean_px),
            "error_2d_px_per_camera": {c: _json(_nanmean(v))
                                       for c, v in self.per_camera_px.items()},
            "max_frame_3d_mm": _json(self.max_frame_mm),
            "frames_over_100mm": self.frames_failed,
            "tracker_lost_frames": int(np.count_nonzero(self.tracker_lost)),
            "per_frame_3d_mm": [_json(v) for v in self.abs_mm],
            "per_frame_3d_rel_mm": [_json(v) for v in self.rel_mm],
            "per_group_3d_mm": {g: _json(_nanmean(v)) for g, v in self.per_group_mm.items()},
            "per_frame_group_3d_mm": {g: [_json(x) for x in v]
                                      for g, v in self.per_group_mm.items()},
            "mean_timings_ms": {s: _json(float(np.mean(self.stage_ms(s)))) for s in stages}
            if self.timings_ms else {},
            "median_ms": _json(float(np.median(totals))) if totals.size and stages else None,
            "evaluations_per_frame": {k: float(np.mean([e.get(k, 0) for e in self.evaluations]))
                                      for k in ("part", "body")} if self.evaluations else {},
        }


def score(gt_m: np.ndarray, est_m: np.ndarray, cameras: Mapping[str, Projector] | Sequence[Any],
          *, stamps_ns: Sequence[int] | None = None, lost: Sequence[bool] | None = None,
          timings_ms: Sequence[Mapping[str, float]] | None = None,
          evaluations: Sequence[Mapping[str, int]] | None = None) -> Scores:
    """Score ``(T, 15, 3)`` estimates against ``(T, 15, 3)`` ground truth (metres).

    ``cameras``: name -> camera (or a sequence of cameras with a ``name``) for the 2D error.
    A ground-truth frame with any non-finite coordinate is invalid (NaN in the series).
    """
    gt = np.asarray(gt_m, dtype=float).reshape(-1, N_JOINTS, 3)
    est = np.asarray(est_m, dtype=float).reshape(-1, N_JOINTS, 3)
    if gt.shape != est.shape:
        raise ValueError(f"score: {gt.shape[0]} ground-truth frames, {est.shape[0]} estimates")
    cams = dict(cameras) if isinstance(cameras, Mapping) else {c.name: c for c in cameras}
    n = gt.shape[0]
    valid = np.all(np.isfinite(gt), axis=(1, 2))
    if n:
        abs3 = error_3d(gt, est, valid=valid).per_frame
        rel3 = error_3d(gt, est, relative=True, valid=valid).per_frame
        px = {name: error_2d(gt, est, cam, valid=valid).per_frame for name, cam in cams.items()}
    else:
        abs3 = rel3 = np.zeros(0)
        px = {name: np.zeros(0) for name in cams}
    per_joint = np.linalg.norm(gt - est, axis=-1) * 1000.0
    with np.errstate(invalid="ignore"):
        groups = {g: (np.nanmean(per_joint[:, list(idx)], axis=1) if n else np.zeros(0))
                  for g, idx in JOINT_GROUPS.items()}
    return Scores(
        stamps_ns=[int(s) for s in (stamps_ns if stamps_ns is not None else range(n))],
        abs_mm=np.asarray(abs3, float), rel_mm=np.asarray(rel3, float),
        per_camera_px={k: np.asarray(v, float) for k, v in px.items()},
        per_group_mm=groups,
        tracker_lost=np.asarray(lost if lost is not None else np.zeros(n, bool), dtype=bool),
        timings_ms=[dict(t) for t in timings_ms] if timings_ms is not None else [],
        evaluations=[dict(e) for e in evaluations] if evaluations is not None else [])


def _nanmean(values: np.ndarray) -> float:
    finite = np.asarray(values, float)
    finite = finite[np.isfinite(finite)]
    return float(finite.mean()) if finite.size else math.nan


def _json(value: float) -> float | None:
    value = float(value)
    return round(value, 3) if math.isfinite(value) else None
