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


"""Detection without ground truth on the real synthetic walk, and the session that uses it.

The sequence is the package's default synthetic HumanEva-II sequence (``cmu_07_01_walk``,
four cameras, rendered once into the cache), read back with its background recordings as
in ``test/test_tracker.py``; its ground truth is used only to score what was found.
Numbers behind the bounds are in ``docs/detection.md``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hppf_ros import pipeline
from hppf_ros.config import TrackerConfig
from hppf_ros.data.humaneva import HumanEvaSequence
from hppf_ros.data.synth.cache import default_sequence
from hppf_ros.detect import (
    SEGMENT_FRACTIONS,
    Detector,
    DetectSettings,
    MotionHeading,
    ProportionError,
    bone_lengths,
    foreground_support,
    shape_from_stature,
    stature_from_hull_top,
    weakest_camera_support,
)
from hppf_ros.detect.shape_refine import ShapeRefineSettings
from hppf_ros.evaluate import error_3d
from hppf_ros.frame import CameraView
from hppf_ros.model.fit import fit_shape
from hppf_ros.session import TrackSession
from hppf_ros.tracker import Tracker

#: Start frames tried (60 Hz frames; 31 and 121 were front/back flips without the motion
#: heading), each detected on the frame sets that follow at 20 fps.
STARTS = (1, 31, 91, 121)


@pytest.fixture(scope="module")
def sequence() -> HumanEvaSequence:
    return HumanEvaSequence(default_sequence(), "S2", "Combo", 1)


@pytest.fixture(scope="module")
def tracker(sequence) -> Tracker:
    """A tracker whose observers hold the sequence's Gaussian background models."""
    tracker = Tracker(TrackerConfig(particles=10))
    for cam in sequence.camera_names:
        tracker.set_background(cam, list(sequence.background(cam)))
    return tracker


@pytest.fixture(scope="module")
def detector(sequence, tracker) -> Detector:
    fs = sequence.frame_set(sequence.frame_ids[0])
    return Detector([v.camera for v in fs.views], tracker.apm)


def _blank(seq: HumanEvaSequence, frame: int, stamp_ns: int | None = None):
    """The frame set of ``frame`` with every view its empty room (no ground truth)."""
    fs = seq.frame_set(frame)
    views = [CameraView(v.name, v.camera, seq.background(v.name)[i % 10])
             for i, v in enumerate(fs.views)]
    return dataclasses.replace(fs, views=views, ground_truth=None,
                               stamp_ns=fs.stamp_ns if stamp_ns is None else stamp_ns)


def _first_detection(sequence, tracker, detector, frame):
    """The session's path from ``frame``: wait (20 fps) until the hull has moved.

    ``(frame set, its observations, heading hint, frame sets waited)``.
    """
    heading = MotionHeading(detector.settings)
    for k in range(4):
        fs = sequence.frame_set(frame + 3 * k)
        obs = tracker.observe(fs)
        ready, hint = heading.update(detector.blobs(obs)[1])
        if ready:
            return fs, obs, hint, k
    raise AssertionError(f"frame {frame}: no heading after 4 frame sets")


def test_detection_finds_the_walker_at_every_start(sequence, tracker, detector):
    true = fit_shape(np.array([sequence.frame_set(f).ground_truth
                               for f in sequence.frame_ids[::3]]))
    true_length = true.lengths[[0, 6, 7]].sum() + true.head_top_distance
    for frame in STARTS:
        fs, obs, hint, k = _first_detection(sequence, tracker, detector, frame)
        # measured: moved 5 cm after 1 frame set (2 at frame 91), within 25 deg of the walk
        assert hint is not None and k <= 2, frame
        found = detector.detect(obs, hint)
        assert len(found.candidates) == 1, frame
        best = found.candidates[0]
        gt = fs.ground_truth
        # measured: joints 38-64 mm mean (57-147 before the limb search; start 121 had
        # its right shin folded up), body length 3-55 mm off, shape lengths 16-23 mm
        # mean, 39-53 mm worst (with the ankles' height left in the body length: 21-27
        # mean, 62 worst); without the heading the flipped starts were 357 and 235 mm
        assert np.linalg.norm(best.position_m[:2] - gt[0, :2]) < 0.08, frame
        assert error_3d(gt, best.joints15).mean < 85.0, frame
        assert abs(best.stature_m - true_length) < 0.07, frame
        assert 0.2 <= best.confidence <= 1.0
        error_mm = 1e3 * np.abs(best.shape.lengths - true.lengths)
        assert error_mm.mean() < 25.0 and error_mm.max() < 60.0, frame


def test_limb_search_undoes_a_wrongly_bent_limb(sequence, tracker, detector):
    """Start 121's detection without the limb search folds the right shin up (147 mm)."""
    plain = Detector(detector.cameras, tracker.apm,
                     settings=DetectSettings(limb_search_rounds=0, refine_top=3, heading_gap=1))
    for frame in (121, 91):
        fs, obs, hint, _ = _first_detection(sequence, tracker, detector, frame)
        old = plain.detect(obs, hint).candidates[0]
        new = detector.detect(obs, hint).candidates[0]
        gt = fs.ground_truth
        # measured: 147 -> 64 mm (121), 98 -> 39 mm (91); scores -111.4 -> -110.1 and
        # -94.0 -> -84.0 nats: the search finds poses the likelihood prefers
        assert new.log_likelihood > old.log_likelihood, frame
        assert error_3d(gt, new.joints15).mean < error_3d(gt, old.joints15).mean - 30.0, frame


def test_an_empty_room_gives_no_candidate(sequence, tracker, detector):
    for frame in sequence.frame_ids[:30:10]:
        found = detector.detect(tracker.observe(_blank(sequence, frame)))
        assert found.candidates == [] and found.blobs == []


def test_support_of_a_skeleton_slid_along_one_cameras_ray(sequence, tracker):
    """The tracker's confidence reads the weakest camera: the mean misses a ray slide."""
    fs = sequence.frame_set(sequence.frame_ids[30])
    obs = tracker.observe(fs)
    cameras = [v.camera for v in fs.views]
    gt = fs.ground_truth
    # measured: 0.76-0.95 per camera at the truth
    assert weakest_camera_support(gt, cameras, obs) > 0.7
    assert foreground_support(gt, cameras, obs) > 0.8
    # 1 m towards each camera along its ray through the pelvis: that camera still sees
    # the skeleton on the subject (0.48-0.75), the others mostly on the floor
    for camera in cameras:
        towards = camera.centre - gt[0]
        slid = gt + 1.0 * towards / np.linalg.norm(towards)
        # measured: mean 0.19-0.21, weakest 0.0
        assert foreground_support(slid, cameras, obs) > 0.15
        assert weakest_camera_support(slid, cameras, obs) < 0.02
    # a camera that sees fewer than half the points does not judge
    far = gt + np.array([30.0, 0.0, 0.0])
    assert weakest_camera_support(far, cameras, obs) == 0.0


def test_proportions_scale_with_stature():
    short, tall = bone_lengths(1.5), bone_lengths(1.8)
    assert tall["left_thigh"] / short["left_thigh"] == pytest.approx(1.2)
    assert short["left_thigh"] == pytest.approx(0.2592 * 1.5)
    # the fractions of the body's length L add up to L (shin + thigh + torso + the clip's
    # neck to head top); the head bone itself is HumanEva's constant, whatever the stature
    assert sum(short[k] for k in ("torso", "left_thigh", "left_shin")) + \
        SEGMENT_FRACTIONS["head"] * 1.5 == pytest.approx(1.5, abs=1e-3)
    assert short["head"] == tall["head"] == pytest.approx(0.311)
    assert shape_from_stature(1.8).lengths.sum() > shape_from_stature(1.5).lengths.sum()
    # the hull's top stands on the ankles' height above the floor, not at the floor:
    # length 1.60 m -> head top 0.9356 L above the ankles, ankles 0.039 of the top up
    top = 0.9356 * 1.60 / (1 - 0.039)
    assert stature_from_hull_top(top) == pytest.approx(1.60, abs=1e-3)
    with pytest.raises(ProportionError, match="stature 0.500 m"):
        bone_lengths(0.5)


def _session(seq: HumanEvaSequence, **kwargs) -> TrackSession:
    ids = iter(range(1, 100))
    session = TrackSession(TrackerConfig(particles=60, seed=0), body_id="b0",
                           new_id=lambda: f"b{next(ids)}", **kwargs)
    for cam in seq.camera_names:
        session.set_background(cam, list(seq.background(cam)))
    return session


def test_session_without_ground_truth_searches_then_locks_and_tracks(sequence):
    session = _session(sequence, init_source="auto")
    frames = sequence.frame_ids[::3][:10]
    empty = [_blank(sequence, f) for f in frames[:2]]
    bare = [dataclasses.replace(sequence.frame_set(f), ground_truth=None) for f in frames[2:]]
    steps = pipeline.run(session, empty + bare).steps
    # nobody, nobody, the subject first seen (which way do they face?), then detected
    assert [s.reason for s in steps[:3]] == ["detection.none"] * 2 + ["detection.heading"]
    assert all(s.estimate is None for s in steps[:3])
    assert session.counters.skipped["detection.none"] == 2
    first = steps[3]   # locks on the next frame set, the hull having moved 5 cm
    assert first.event == "initialised" and first.source == "detection"
    assert first.body_id == "b0" and first.new_body
    assert [s.event for s in steps[4:]] == ["tracked"] * 6
    assert session.state == "tracking" and session.counters.detections == 4
    truth = [sequence.frame_set(f).ground_truth for f in frames[4:]]
    errors = [error_3d(g, s.estimate.joints15).mean for g, s in zip(truth, steps[4:],
                                                                        strict=True)]
    # measured (60 particles, seed 0): 88-126 mm per frame; from the ground truth 6-52
    assert np.mean(errors) < 140.0 and max(errors) < 180.0


def test_searching_state_and_keeping_up(sequence):
    session = _session(sequence, init_source="detect", keep_up=True)
    frame = sequence.frame_ids[0]
    # three empty frame sets 1 ns apart: the first attempt takes far longer than that
    stamps = [10**9, 10**9 + 1, 10**9 + 2]
    steps = pipeline.run(session, [_blank(sequence, frame, t) for t in stamps]).steps
    assert [s.reason for s in steps] == ["detection.none", "detection.busy", "detection.busy"]
    assert session.state == "searching" and session.counters.detections == 1
    assert session.needs_pose
    # init source 'detect' ignores the ground truth the frame set carries
    # (the first sighting only fixes where the subject stands: detection.heading)
    for k, stamp in ((3, 5 * 10**9), (6, 6 * 10**9)):
        later = sequence.frame_set(sequence.frame_ids[k])
        step = session.process(dataclasses.replace(later, stamp_ns=stamp))
    assert session.counters.skipped["detection.heading"] == 1
    assert step.event == "initialised" and step.source == "detection"
    assert session.state == "tracking"


def test_session_refines_a_detected_size_and_tracks_on(sequence):
    """With shape refinement on, the detected shape is swapped after its frame sets."""
    settings = ShapeRefineSettings(frame_sets=2)
    session = _session(sequence, init_source="detect", shape_settings=settings)
    frames = sequence.frame_ids[::3][:7]
    steps = pipeline.run(session, [dataclasses.replace(sequence.frame_set(f),
                                                       ground_truth=None) for f in frames]).steps
    events = [s.event for s in steps]
    first = events.index("initialised")
    assert events[first + 1:] == ["tracked"] * (len(frames) - first - 1)
    refined = session.shape_refinement
    assert refined is not None and refined.frame_sets == 2
    assert session.counters.shape_refinements == 1 and refined.seconds > 0
    detected = steps[first]   # the detected body's shape, scaled
    assert session.tracker.shape is refined.shape
    assert 0.94 <= refined.scale <= 1.06 and refined.overlap.max() > 0.6
    assert np.allclose(refined.shape.lengths / refined.scale,
                       session.last_detection.candidates[0].shape.lengths)
    # the track goes on with the same body after the swap
    assert all(s.body_id == detected.body_id for s in steps[first:])
    truth = sequence.frame_set(frames[-1]).ground_truth
    assert error_3d(truth, steps[-1].estimate.joints15).mean < 200.0
