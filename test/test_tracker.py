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

"""TrackSession on the real synthetic sequence: accuracy floor, determinism, loss, restarts.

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

from hppf_ros import pipeline
from hppf_ros.config import TrackerConfig
from hppf_ros.data.humaneva import HumanEvaSequence
from hppf_ros.data.synth.cache import default_sequence
from hppf_ros.evaluate import error_3d
from hppf_ros.frame import CameraView
from hppf_ros.rep155 import BodyIdError
from hppf_ros.session import SessionError, TrackSession
from hppf_ros.tracker import Tracker, TrackerError

#: Frame sets tracked in the accuracy test (20 fps: 1.5 s of walking).
N_ACCURACY = 31


@pytest.fixture(scope="module")
def sequence() -> HumanEvaSequence:
    return HumanEvaSequence(default_sequence(), "S2", "Combo", 1)


def make_session(seq: HumanEvaSequence, **overrides) -> TrackSession:
    session = TrackSession(dataclasses.replace(TrackerConfig(), **overrides),
                           init_source="ground_truth", body_id="b0", new_id=_ids())
    for cam in seq.camera_names:
        session.set_background(cam, list(seq.background(cam)))
    return session


def _ids():
    """Body ids b1, b2, ... (the session's default ids are random)."""
    counter = iter(range(1, 1000))
    return lambda: f"b{next(counter)}"


def frames_20fps(seq: HumanEvaSequence, n: int) -> list[int]:
    return seq.frame_ids[::3][:n]


def run(session: TrackSession, seq: HumanEvaSequence, frames: list[int]):
    result = pipeline.run(session, (seq.frame_set(f) for f in frames))
    return [s.estimate for s in result.steps], result.scores()


def test_hppf_tracks_the_synthetic_walk_within_the_accuracy_floor(sequence):
    session = make_session(sequence, particles=200, seed=0)
    start = time.perf_counter()
    estimates, scores = run(session, sequence, frames_20fps(sequence, N_ACCURACY))
    seconds = time.perf_counter() - start
    tracked = scores.abs_mm
    print(f"\nHPPF 200 particles, {len(tracked)} frames: mean {tracked.mean():.1f} mm, "
          f"max {tracked.max():.1f} mm, {1e3 * seconds / len(estimates):.0f} ms/frame; "
          f"stages {estimates[-1].timings_ms}")
    # measured seed 0: 36.9 mm mean, 80.6 max (38.0 / 54.5 before the refinement and the
    # anthropometric limb girths)
    assert len(tracked) == N_ACCURACY - 1
    assert tracked.mean() <= 50.0
    assert tracked.max() <= 120.0
    assert scores.mean_abs_mm == pytest.approx(tracked.mean())
    assert scores.frames_failed == int(np.count_nonzero(tracked > 100.0))
    assert not any(e.lost for e in estimates)
    assert session.state == "tracking" and session.counters.initialisations == 1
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
    runs = [run(make_session(sequence, particles=40, seed=s), sequence, frames)[0]
            for s in (5, 5, 6)]
    assert all(np.array_equal(a.params, b.params) for a, b in zip(runs[0], runs[1], strict=True))
    assert not np.array_equal(runs[0][-1].params, runs[2][-1].params)


def test_observing_regions_around_the_body_gives_the_full_frame_estimates(sequence):
    """While tracking each camera is observed around the body only: same estimates."""
    frames = frames_20fps(sequence, 12)
    sessions = [make_session(sequence, particles=200, seed=3) for _ in range(2)]
    sessions[1].tracker.observe_regions = False
    areas = []
    real = sessions[0].tracker.observation_regions

    def spy(frame_set):
        regions = real(frame_set)
        if regions:
            areas.extend((c1 - c0) * (r1 - r0) / (v.camera.width * v.camera.height)
                         for v in frame_set.views for c0, r0, c1, r1 in [regions[v.name]])
        return regions

    sessions[0].tracker.observation_regions = spy
    cropped, whole = (run(s, sequence, frames)[0] for s in sessions)
    assert len(areas) == 4 * (len(frames) - 1)             # every camera of every step
    assert max(areas) < 0.45 and np.mean(areas) < 0.3       # measured 0.12-0.33
    for a, b in zip(cropped, whole, strict=True):
        np.testing.assert_array_equal(a.params, b.params)
        assert a.confidence == b.confidence
    # searching (low confidence) observes whole images
    tracker = sessions[0].tracker
    tracker.low_confidence_frames = 1
    assert real(sequence.frame_set(frames[-1])) is None


def _blank(seq: HumanEvaSequence, frame: int):
    """The frame set of ``frame`` with every view replaced by its empty room."""
    fs = seq.frame_set(frame)
    return dataclasses.replace(fs, views=[CameraView(v.name, v.camera, seq.background(v.name)[0])
                                          for v in fs.views])


def test_track_loss_when_the_subject_disappears_then_a_new_body(sequence):
    session = make_session(sequence, particles=40, seed=0)
    frames = frames_20fps(sequence, 12)
    lost_frames = session.config.filter.lost_frames
    frame_sets = ([sequence.frame_set(f) for f in frames[:3]]
                  + [_blank(sequence, f) for f in frames[3:3 + lost_frames]]
                  + [sequence.frame_set(f) for f in frames[3 + lost_frames:]])
    steps = pipeline.run(session, frame_sets).steps
    events = [s.event for s in steps]
    assert events == (["initialised"] + ["tracked"] * (2 + lost_frames) + ["initialised"]
                      + ["tracked"] * (len(frames) - 4 - lost_frames))
    blank = steps[3:3 + lost_frames]
    assert all(s.estimate.confidence < session.config.filter.lost_confidence for s in blank)
    assert [s.estimate.lost for s in blank] == [False] * (lost_frames - 1) + [True]
    # the lost body keeps its id to the end; the re-acquired one is a new body
    assert {s.body_id for s in steps[:3 + lost_frames]} == {"b0"}
    back = steps[3 + lost_frames]
    assert back.body_id == "b1" and back.new_body and back.source == "ground truth"
    assert not any(s.new_body for s in steps[4 + lost_frames:])
    assert session.counters.track_losses == 1 and session.counters.initialisations == 2
    last = steps[-1]
    assert not last.estimate.lost and last.body_id == "b1"
    assert error_3d(last.frame_set.ground_truth, last.estimate.joints15).mean < 100


def test_without_reacquire_a_loss_is_reported_and_the_filter_goes_on(sequence):
    session = make_session(sequence, particles=40, seed=0)
    session.reacquire = False
    frames = frames_20fps(sequence, 3 + session.config.filter.lost_frames + 2)
    frame_sets = ([sequence.frame_set(f) for f in frames[:3]]
                  + [_blank(sequence, f) for f in frames[3:]])
    steps = pipeline.run(session, frame_sets).steps
    assert [s.event for s in steps[1:]] == ["tracked"] * (len(frames) - 1)
    assert [s.estimate.lost for s in steps[-3:]] == [True, True, True]
    assert session.counters.track_losses == 1 and session.counters.initialisations == 1
    assert {s.body_id for s in steps} == {"b0"}


def test_a_starved_tracker_that_slid_off_the_walker_is_declared_lost(sequence):
    """Every 7th frame set (a node starved to 3 per second): the walker is lost and said so.

    The estimate slides along one camera's ray, where that camera still sees it on the
    subject; the confidence reads the weakest camera, so the slide counts as low.
    """
    session = make_session(sequence, particles=200, seed=0)
    session.reacquire = False
    lost_frames = session.config.filter.lost_frames
    frames = sequence.frame_ids[::21][:1 + lost_frames]
    steps = pipeline.run(session, (sequence.frame_set(f) for f in frames)).steps
    tracked = steps[1:]
    errors = [error_3d(sequence.frame_set(s.frame_set.frame).ground_truth,
                       s.estimate.joints15).mean for s in tracked]
    # measured: 284-387 mm, confidence 0.02-0.07 (0.06-0.11 with the cameras' mean, which
    # never declared the loss); with the default motion of docs/accuracy.md the next set
    # happens to land on the walker again (144 mm), so the test ends at the loss
    assert min(errors) > 200.0
    assert all(s.estimate.confidence < session.config.filter.lost_confidence for s in tracked)
    assert [s.estimate.lost for s in tracked] == [False] * (lost_frames - 1) + [True]
    assert session.counters.track_losses == 1


def test_a_camera_that_joins_late_is_taken_in_and_the_body_keeps_its_id(sequence):
    """Two cameras' calibrations arrive after the body was initialised on the other two."""
    session = make_session(sequence, particles=200, seed=0)
    frames = frames_20fps(sequence, 12)

    def first_two(frame):
        fs = sequence.frame_set(frame)
        return dataclasses.replace(fs, views=fs.views[:2])

    frame_sets = ([first_two(f) for f in frames[:4]]
                  + [sequence.frame_set(f) for f in frames[4:]])
    steps = pipeline.run(session, frame_sets).steps
    assert [s.event for s in steps] == ["initialised"] + ["tracked"] * 11
    assert session.counters.cameras_added == 1 and session.counters.initialisations == 1
    assert {s.body_id for s in steps} == {"b0"} and not any(s.new_body for s in steps[1:])
    # from the join on the tracker weighs all four cameras
    assert session.tracker.camera_names == sequence.frame_set(frames[0]).camera_names
    joined = [error_3d(sequence.frame_set(s.frame_set.frame).ground_truth,
                       s.estimate.joints15).mean for s in steps[1:]]
    # against the same frames tracked on all four cameras from the start
    full = make_session(sequence, particles=200, seed=0)
    reference = [error_3d(sequence.frame_set(s.frame_set.frame).ground_truth,
                          s.estimate.joints15).mean
                 for s in pipeline.run(full, [sequence.frame_set(f) for f in frames]).steps[1:]]
    # measured: 26-44 mm from the join on (mean 34.8), the four-camera run 35-47 (40.7);
    # two cameras before it 27-31 mm (the walk's easy start)
    assert max(joined) < 70.0
    assert np.mean(joined[3:]) < np.mean(reference[3:]) + 10.0


def test_a_jump_back_in_time_is_one_clean_restart(sequence):
    session = make_session(sequence, particles=40, seed=0)
    frames = frames_20fps(sequence, 4)
    looped = [sequence.frame_set(f) for f in frames + frames]
    steps = pipeline.run(session, looped).steps
    assert [s.event for s in steps] == (["initialised"] + ["tracked"] * 3) * 2
    assert session.counters.restarts == 1 and session.counters.initialisations == 2
    assert session.counters.track_losses == 0
    assert [s.body_id for s in steps] == ["b0"] * 4 + ["b1"] * 4
    # the second pass starts from the ground truth again, with the shape of the first
    np.testing.assert_allclose(steps[4].estimate.joints15, steps[0].estimate.joints15,
                               atol=1e-9)


def test_without_a_pose_frame_sets_wait_and_are_counted(sequence):
    session = make_session(sequence, particles=20, seed=0)
    frames = frames_20fps(sequence, 3)
    bare = [dataclasses.replace(sequence.frame_set(f), ground_truth=None) for f in frames]
    steps = pipeline.run(session, bare[:2]).steps
    assert [s.event for s in steps] == ["skipped", "skipped"]
    assert session.counters.skipped["initial_pose.missing"] == 2 and session.state == "waiting"
    session.init_source = "auto"
    session.set_initial_pose(sequence.frame_set(frames[2]).ground_truth, "test pose")
    step = session.process(bare[2])
    assert step.event == "initialised" and step.source == "test pose"
    with pytest.raises(BodyIdError, match="body_id"):
        TrackSession(TrackerConfig(particles=10), body_id="9lives")
    with pytest.raises(SessionError, match="init source"):
        TrackSession(TrackerConfig(particles=10), init_source="guess")


def make_tracker(seq: HumanEvaSequence, **overrides) -> Tracker:
    tracker = Tracker(dataclasses.replace(TrackerConfig(), **overrides))
    for cam in seq.camera_names:
        tracker.set_background(cam, list(seq.background(cam)))
    return tracker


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
