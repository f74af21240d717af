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

"""Track a HumanEva-layout sequence with the real ``Tracker`` and score it: the benches' one loop.

Speed and accuracy benchmarks both need "initialise at the first frame's ground truth,
step through every third 60 Hz frame (20 fps, the paper's rate), keep what the tracker
says": this module is that loop, once. It reads the sequence with the HumanEva reader
(``HumanEvaSequence``), so the benchmarks see exactly what a user's HumanEva-II data gives,
empty-room background frames included (the tracker's HumanEva background model uses them).

Only the frame-set reading (PNG decoding) is outside the timed ``Tracker.step``; a node
receives decoded images too, so that is the like-for-like time.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros.config import TrackerConfig
from hppf_ros.estimate import TIMING_STAGES, Estimate
from hppf_ros.evaluate import error_2d, error_3d
from hppf_ros.joints import JOINT_GROUPS

#: The tracking rate of the paper: every third frame of HumanEva's 60 Hz video.
FRAME_STEP = 3
#: A frame whose mean 3D error exceeds this is counted as lost (the goal: none).
LOST_FRAME_MM = 100.0


def open_sequence(root: str | Path, subject: str = "S2", action: str = "Combo",
                  trial: int = 1, cameras: Sequence[str] | None = None) -> Any:
    """The HumanEva reader on ``root`` (a synthetic sequence is in the HumanEva-II layout)."""
    from hppf_ros.data.humaneva.sequence import HumanEvaSequence

    return HumanEvaSequence(root, subject, action, trial,
                            cameras=list(cameras) if cameras else None)


def tracking_frames(sequence: Any, n_frames: int | None = None, step: int = FRAME_STEP
                    ) -> list[int]:
    """The synchronised frame ids tracked: every ``step``-th, the first ``n_frames + 1``.

    The first id is the initialisation frame (scored by nobody: it is the ground truth);
    ``n_frames`` counts the tracked frames after it (None: all).
    """
    from hppf_ros.data.bag.humaneva2bag import select_frames

    frames = select_frames(sequence.frame_ids, step)
    if n_frames is not None:
        if n_frames < 1:
            raise ValueError(f"frames: need at least 1 tracked frame, got {n_frames}")
        frames = frames[:n_frames + 1]
    if len(frames) < 2:
        raise ValueError(f"sequence {sequence.subject}/{sequence.action}_{sequence.trial}: "
                         f"{len(frames)} frame(s) at step {step}, need 2 (init + 1 tracked)")
    return frames


@dataclasses.dataclass
class TrackRun:
    """What one tracking run produced; arrays are per tracked frame (init frame excluded)."""

    frames: list[int]
    cameras: list[Any]
    gt_m: np.ndarray                  # (T, 15, 3)
    est_m: np.ndarray                 # (T, 15, 3)
    timings_ms: list[dict[str, float]]
    evaluations: list[dict[str, int]]
    confidence: np.ndarray            # (T,)
    lost: np.ndarray                  # (T,) the tracker's own loss flag
    seconds: float

    def stage_array(self, stage: str) -> np.ndarray:
        """``(T,)`` milliseconds of one stage (0 where the tracker did not report it)."""
        return np.array([t.get(stage, 0.0) for t in self.timings_ms], dtype=float)


def build_tracker(config: TrackerConfig, sequence: Any, apm: Any = None) -> Any:
    """A ``Tracker`` with the sequence's empty-room background frames for every camera."""
    from hppf_ros.tracker import Tracker

    tracker = Tracker(config, apm=apm)
    for cam in sequence.camera_names:
        tracker.set_background(cam, np.stack(list(sequence.background(cam))))
    return tracker


def track(sequence: Any, config: TrackerConfig, frames: Sequence[int], apm: Any = None,
          prepare: Callable[[Any], None] | None = None,
          progress: Callable[[int, Estimate], None] | None = None) -> TrackRun:
    """Initialise at ``frames[0]``'s ground truth, step through the rest, collect estimates.

    ``prepare(tracker)`` runs after initialisation (the speed baseline swaps in its
    unbatched likelihood there); ``progress(i, estimate)`` after every step.
    """
    tracker = build_tracker(config, sequence, apm)
    first = sequence.frame_set(frames[0])
    if first.ground_truth is None:
        raise ValueError(f"frame {frames[0]}: no valid ground truth to initialise from")
    start = time.perf_counter()
    tracker.initialise(first, first.ground_truth)
    if prepare is not None:
        prepare(tracker)
    gts, ests, timings, evals, conf, lost = [], [], [], [], [], []
    for i, frame in enumerate(frames[1:]):
        fs = sequence.frame_set(frame)
        est = tracker.step(fs)
        gt = fs.ground_truth if fs.ground_truth is not None else np.full((15, 3), np.nan)
        gts.append(gt)
        ests.append(est.joints15)
        timings.append(dict(est.timings_ms))
        evals.append(dict(est.evaluations))
        conf.append(est.confidence)
        lost.append(est.lost)
        if progress is not None:
            progress(i, est)
    return TrackRun(frames=list(frames[1:]), cameras=[first.view(c).camera
                                                       for c in first.camera_names],
                    gt_m=np.array(gts), est_m=np.array(ests), timings_ms=timings,
                    evaluations=evals, confidence=np.array(conf), lost=np.array(lost),
                    seconds=time.perf_counter() - start)


def _finite(x: float) -> float | None:
    return None if not math.isfinite(x) else round(float(x), 3)


def score(run: TrackRun) -> dict[str, Any]:
    """Errors of a run, JSON-ready.

    3D absolute and relative error (mm), 2D error (px, mean over the tracked cameras),
    per-frame series (all joints and per joint group), frames above :data:`LOST_FRAME_MM`.
    """
    valid = np.all(np.isfinite(run.gt_m), axis=(1, 2))
    abs3 = error_3d(run.gt_m, run.est_m, valid=valid)
    rel3 = error_3d(run.gt_m, run.est_m, relative=True, valid=valid)
    px = [error_2d(run.gt_m, run.est_m, cam, valid=valid) for cam in run.cameras]
    per_joint = np.linalg.norm(run.gt_m - run.est_m, axis=-1) * 1000.0     # (T, 15) mm
    groups = {g: np.nanmean(per_joint[:, list(idx)], axis=1) for g, idx in JOINT_GROUPS.items()}
    per_frame = abs3.per_frame
    return {
        "frames": len(run.frames),
        "error_3d_abs_mm": _finite(abs3.mean),
        "error_3d_rel_mm": _finite(rel3.mean),
        "error_2d_px": _finite(float(np.mean([p.mean for p in px]))),
        "max_frame_3d_mm": _finite(float(np.nanmax(per_frame))),
        "frames_over_100mm": int(np.count_nonzero(per_frame > LOST_FRAME_MM)),
        "tracker_lost_frames": int(np.count_nonzero(run.lost)),
        "per_frame_3d_mm": [_finite(v) for v in per_frame],
        "per_group_3d_mm": {g: _finite(float(np.nanmean(v))) for g, v in groups.items()},
        "per_frame_group_3d_mm": {g: [_finite(x) for x in v] for g, v in groups.items()},
        "evaluations_per_frame": {k: float(np.mean([e.get(k, 0) for e in run.evaluations]))
                                  for k in ("part", "body")},
        "median_ms": _finite(float(np.median(run.stage_array("total")))),
        "seconds": round(run.seconds, 2),
    }


__all__ = ["FRAME_STEP", "LOST_FRAME_MM", "TIMING_STAGES", "TrackRun", "build_tracker",
           "open_sequence", "score", "track", "tracking_frames"]
