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


"""The numbers of docs/detection.md: ``.venv/bin/python docs/detection_measure.py``.

Synthetic walk (the default sequence), 4 cameras, 200 particles: for each start frame and
seed, a session started by detection (init source ``detect``) and one started from the
ground truth, 12 frame sets at 20 fps; lock = joint error below 100 mm within 5 frame
sets; then 200 empty-room frame sets through the detector. Prints one JSON document.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time

import numpy as np

from hppf_ros import pipeline
from hppf_ros.config import TrackerConfig
from hppf_ros.data.humaneva import HumanEvaSequence
from hppf_ros.data.synth.cache import default_sequence
from hppf_ros.evaluate import error_3d
from hppf_ros.frame import CameraView
from hppf_ros.model.fit import fit_shape
from hppf_ros.model.shape import BodyShape
from hppf_ros.session import TrackSession

STARTS = (1, 31, 61, 91, 121)
SEEDS = tuple(int(a) for a in sys.argv[1:]) or (0, 1, 2, 3, 4)
N_SETS, LOCK_WITHIN, LOCK_MM = 12, 5, 100.0


def session(seq: HumanEvaSequence, seed: int, source: str) -> TrackSession:
    s = TrackSession(TrackerConfig(particles=200, seed=seed), init_source=source)
    for cam in seq.camera_names:
        s.set_background(cam, list(seq.background(cam)))
    return s


def shape_error_mm(seq: HumanEvaSequence, shape: BodyShape) -> np.ndarray:
    """Absolute bone-length error (mm, per part) of ``shape`` against the walk's true one."""
    true = fit_shape(np.array([seq.frame_set(f).ground_truth for f in seq.frame_ids[::3]]))
    return 1e3 * np.abs(shape.lengths - true.lengths)


def errors(seq: HumanEvaSequence, s: TrackSession, frames: list[int]) -> list[float]:
    steps = pipeline.run(s, (seq.frame_set(f) for f in frames)).steps
    return [error_3d(st.frame_set.ground_truth, st.estimate.joints15).mean
            if st.estimate is not None else float("nan") for st in steps]


def main() -> int:
    seq = HumanEvaSequence(default_sequence(), "S2", "Combo", 1)
    runs = []
    for start in STARTS:
        frames = [f for f in seq.frame_ids if f >= start][::3][:N_SETS]
        for seed in SEEDS:
            s = session(seq, seed, "detect")
            cpu = time.process_time()
            det = errors(seq, s, frames)
            gt = errors(seq, session(seq, seed, "ground_truth"), frames)
            # the ground-truth start with the detected body's shape: the shape's share
            gt_shaped = session(seq, seed, "ground_truth")
            gt_shaped.tracker.shape = s.tracker.shape
            gt_det_shape = errors(seq, gt_shaped, frames)
            shape_mm = shape_error_mm(seq, s.tracker.shape)
            below = [i for i, e in enumerate(det[:LOCK_WITHIN]) if e < LOCK_MM]
            lock = below[0] if below else None
            after = slice(1 if lock is None else lock + 1, None)
            runs.append({"start": start, "seed": seed, "lock_set": lock,
                         "detection_wall_s": s.counters.detection_seconds,
                         "run_cpu_s": time.process_time() - cpu,
                         "mean_after_lock_mm": float(np.nanmean(det[after])),
                         "gt_mean_same_frames_mm": float(np.nanmean(gt[after])),
                         "gt_start_detected_shape_mm": float(np.nanmean(gt_det_shape[after])),
                         "shape_error_mm": {"mean": float(shape_mm.mean()),
                                            "max": float(shape_mm.max())},
                         "first_mm": det[0]})
            print(json.dumps(runs[-1]), file=sys.stderr)
    s = session(seq, 0, "detect")
    false, walls, cpus = 0, [], []
    for i in range(200):
        fs = seq.frame_set(seq.frame_ids[i % len(seq.frame_ids)])
        views = [CameraView(v.name, v.camera, seq.background(v.name)[(i + k) % 10])
                 for k, v in enumerate(fs.views)]
        obs = s.tracker.observe(dataclasses.replace(fs, views=views))
        cpu = time.process_time()
        found = s._detector_for(fs).detect(obs)
        cpus.append(time.process_time() - cpu)
        walls.append(found.seconds)
        false += len(found.candidates)
    # detection time on frames with the subject, CPU seconds (load-independent)
    det_cpu = []
    for f in seq.frame_ids[::15]:
        fs = seq.frame_set(f)
        obs = s.tracker.observe(fs)
        cpu = time.process_time()
        s._detector_for(fs).detect(obs)
        det_cpu.append(time.process_time() - cpu)
    locked = [r for r in runs if r["lock_set"] is not None]
    ratio = [r["mean_after_lock_mm"] / r["gt_mean_same_frames_mm"] for r in locked]
    print(json.dumps({
        "runs": len(runs), "lock_rate": len(locked) / len(runs),
        "lock_sets": [r["lock_set"] for r in runs],
        "mean_after_lock_mm": float(np.mean([r["mean_after_lock_mm"] for r in locked]))
        if locked else None,
        "gt_mean_mm": float(np.mean([r["gt_mean_same_frames_mm"] for r in locked]))
        if locked else None,
        "gt_start_detected_shape_mm": float(np.mean(
            [r["gt_start_detected_shape_mm"] for r in runs])),
        "shape_error_mm_mean": float(np.mean([r["shape_error_mm"]["mean"] for r in runs])),
        "ratio_mean": float(np.mean(ratio)) if ratio else None,
        "empty_sets": 200, "false_detections": false,
        "empty_cpu_ms_mean": 1e3 * float(np.mean(cpus)),
        "detection_cpu_s": {"mean": float(np.mean(det_cpu)), "max": float(np.max(det_cpu))},
        "detection_wall_s_in_runs": [r["detection_wall_s"] for r in runs],
    }, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
