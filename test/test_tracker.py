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

"""The Tracker on the real synthetic sequence: accuracy floor, determinism, track loss.

The sequence is the package's default synthetic HumanEva-II sequence (a real CMU walk,
``cmu_07_01_walk``, rendered by ``hppf_ros.data.synth`` over a textured room, four cameras),
read back through the HumanEva reader with its background recordings, as ``hppf track``
does for a bag converted from it. It is rendered once into the cache folder
(``default_sequence``); the tracker runs at 20 fps (every third 60 Hz frame).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest

from hppf_ros.config import TrackerConfig
from hppf_ros.data.humaneva import HumanEvaSequence
from hppf_ros.data.synth.cache import default_sequence
from hppf_ros.evaluate import error_3d
from hppf_ros.frame import CameraView
from hppf_ros.tracker import Tracker, TrackerError

#: Frame sets tracked in the accuracy test (20 fps: 1.5 s of walking).
N_ACCURACY = 31


@pytest.fixture(scope="module")
def sequence() -> HumanEvaSequence:
    return HumanEvaSequence(default_sequence(), "S2", "Combo", 1)


def make_tracker(seq: HumanEvaSequence, **overrides) -> Tracker:
    tracker = Tracker(dataclasses.replace(TrackerConfig(), **overrides))
    for cam in seq.camera_names:
        tracker.set_background(cam, list(seq.background(cam)))
    return tracker


def frames_20fps(seq: HumanEvaSequence, n: int) -> list[int]:
    return seq.frame_ids[::3][:n]


def run(tracker: Tracker, seq: HumanEvaSequence, frames: list[int]):
    estimates, errors = [], []
    for i, f in enumerate(frames):
        fs = seq.frame_set(f)
        est = tracker.initialise(fs, fs.ground_truth) if i == 0 else tracker.step(fs)
        estimates.append(est)
        errors.append(error_3d(fs.ground_truth, est.joints15).mean)
    return estimates, np.array(errors)


def test_hppf_tracks_the_synthetic_walk_within_the_accuracy_floor(sequence):
    tracker = make_tracker(sequence, particles=200, seed=0)
    start = time.perf_counter()
    estimates, errors = run(tracker, sequence, frames_20fps(sequence, N_ACCURACY))
    seconds = time.perf_counter() - start
    tracked = errors[1:]
    print(f"\nHPPF 200 particles, {len(tracked)} frames: mean {tracked.mean():.1f} mm, "
          f"max {tracked.max():.1f} mm, {1e3 * seconds / len(errors):.0f} ms/frame; "
          f"stages {estimates[-1].timings_ms}")
    # measured seed 0: 36.9 mm mean, 80.6 max (38.0 / 54.5 before the refinement and the
    # anthropometric limb girths)
    assert tracked.mean() <= 50.0
    assert tracked.max() <= 120.0
    assert not any(e.lost for e in estimates)
    last = estimates[-1]
    # the filter's budget (10 parts + the level-1 thighs) + the refinement's 34 poses,
    # whose scores also give the estimate's confidences
    assert last.evaluations == {"part": 2740, "body": 234}
    assert set(last.timings_ms) == {"observation", "motion", "likelihood", "resampling",
                                    "estimate", "total"}
    assert last.part_confidence.shape == (10,) and 0 < last.confidence <= 1
    assert last.action_primitives and all(isinstance(v, int)
                                          for v in last.action_primitives.values())
    assert last.stamp_ns == sequence.frame_set(frames_20fps(sequence, N_ACCURACY)[-1]).stamp_ns


def test_same_seed_same_estimates_other_seed_differs(sequence):
    frames = frames_20fps(sequence, 3)
    runs = [run(make_tracker(sequence, particles=40, seed=s), sequence, frames)[0]
            for s in (5, 5, 6)]
    assert all(np.array_equal(a.params, b.params) for a, b in zip(runs[0], runs[1], strict=True))
    assert not np.array_equal(runs[0][-1].params, runs[2][-1].params)


def test_track_loss_when_the_subject_disappears_and_reinitialisation(sequence):
    tracker = make_tracker(sequence, particles=40, seed=0)
    frames = frames_20fps(sequence, 12)
    first = sequence.frame_set(frames[0])
    tracker.initialise(first, first.ground_truth)
    confident = [tracker.step(sequence.frame_set(f)) for f in frames[1:3]]
    assert not any(e.lost for e in confident)
    empty = {cam: sequence.background(cam)[0] for cam in sequence.camera_names}
    lost_after = None
    for k, f in enumerate(frames[3:10]):
        fs = sequence.frame_set(f)
        blank = dataclasses.replace(fs, views=[CameraView(v.name, v.camera, empty[v.name])
                                               for v in fs.views])
        est = tracker.step(blank)
        assert est.confidence < tracker.config.filter.lost_confidence
        if est.lost and lost_after is None:
            lost_after = k + 1
    assert lost_after == tracker.config.filter.lost_frames
    fs = sequence.frame_set(frames[10])
    est = tracker.reinitialise(fs, fs.ground_truth)
    assert not est.lost and est.confidence > tracker.config.filter.lost_confidence
    est = tracker.step(sequence.frame_set(frames[11]))
    assert not est.lost
    assert error_3d(sequence.frame_set(frames[11]).ground_truth, est.joints15).mean < 100


def test_bad_input_is_named(sequence):
    tracker = make_tracker(sequence, particles=10)
    fs = sequence.frame_set(sequence.frame_ids[0])
    with pytest.raises(TrackerError, match="before initialise"):
        tracker.step(fs)
    with pytest.raises(TrackerError, match="15, 3"):
        tracker.initialise(fs, np.zeros((14, 3)))
    tracker.initialise(fs, fs.ground_truth)
    with pytest.raises(TrackerError, match="cameras"):
        tracker.step(fs.select(["C2", "C1", "C3", "C4"]))
