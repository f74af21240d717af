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


"""Settling a detected start (``hppf_ros.detect.settle``) on the real synthetic walk.

The sequence is the package's default synthetic one (``cmu_07_01_walk``, four cameras),
as in ``test/test_detect.py``; its ground truth builds a known bad start and scores it.
Numbers behind the bounds: ``docs/detection-bench.md``, "Why a detected start keeps its
basin".
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from hppf_ros import pipeline
from hppf_ros.config import TrackerConfig
from hppf_ros.data.humaneva import HumanEvaSequence
from hppf_ros.data.synth.cache import default_sequence
from hppf_ros.detect import Detector, shape_from_stature
from hppf_ros.detect.settle import SettleSettings, settle
from hppf_ros.evaluate import error_3d
from hppf_ros.filters.refine import whole_body
from hppf_ros.model.fit import fit_pose
from hppf_ros.model.kinematics import joint_positions
from hppf_ros.model.params import PARAM_INDEX
from hppf_ros.session import SessionError, TrackSession
from hppf_ros.tracker import Tracker

FRAME = 31


@pytest.fixture(scope="module")
def sequence() -> HumanEvaSequence:
    return HumanEvaSequence(default_sequence(), "S2", "Combo", 1)


@pytest.fixture(scope="module")
def scene(sequence):
    """``(tracker, colour-free likelihood, truth, shape, bad start)`` at ``FRAME``.

    The bad start: the pose fitted to the true joints (under a proportion shape) with the
    left elbow bent 1 rad further, the right knee 0.6 rad, and the pelvis 6 cm aside, the
    kind of wrong limb the detector's coordinate search stops at.
    """
    config = TrackerConfig(particles=60, seed=0)
    tracker = Tracker(config)
    for cam in sequence.camera_names:
        tracker.set_background(cam, list(sequence.background(cam)))
    fs = sequence.frame_set(FRAME)
    obs = tracker.observe(fs)
    shape = shape_from_stature(1.55)
    detector = Detector([v.camera for v in fs.views], tracker.apm, config)
    likelihood = detector.likelihood(shape, obs)
    bad = fit_pose(fs.ground_truth, shape)
    bad[PARAM_INDEX["left_elbow_flexion"]] += 1.0
    bad[PARAM_INDEX["right_knee_flexion"]] += 0.6
    bad[0] += 0.06
    return tracker, likelihood, fs.ground_truth, shape, bad


def _error(truth, params, shape):
    return error_3d(truth, joint_positions(params[None], shape)[0]).mean


def test_settings_are_checked_with_one_line_naming_the_field():
    for kwargs, field in (({"steps": -1}, "settle.steps"), ({"steps": 2.5}, "settle.steps"),
                          ({"widen": 0.5}, "settle.widen"), ({"particles": 1}, "settle.particles"),
                          ({"particles": -3}, "settle.particles")):
        with pytest.raises(ValueError, match=field):
            SettleSettings(**kwargs)
    with pytest.raises(SessionError, match="settle settings"):
        TrackSession(TrackerConfig(particles=10), settle_settings={"steps": 3})
    # the first step's diffusion is widen x, the last the motion model's own
    assert np.allclose(SettleSettings(steps=3, widen=4.0).scales(), [4.0, 2.0, 1.0])


def test_settling_lowers_the_error_of_a_bad_start(scene):
    tracker, likelihood, truth, shape, bad = scene
    settings = SettleSettings(steps=4, widen=2.0)
    out = settle(bad, shape, likelihood, tracker.motion, tracker.config, settings,
                 np.random.default_rng(0))
    before, after = _error(truth, bad, shape), _error(truth, out.params, shape)
    # measured (60 particles): 80.4 -> 56.1 mm, the score 40.3 nats up (seeds 1, 2:
    # 70.7 and 43.2 mm); 4 steps take 0.2-0.3 s
    assert after < before - 15.0
    assert out.log_likelihood > out.start_log_likelihood + 5.0 and out.chosen > 0
    assert np.isclose(out.log_likelihood, whole_body(likelihood, out.params[None])[0][0])
    # the same seed gives the same pose; off gives the start itself
    again = settle(bad, shape, likelihood, tracker.motion, tracker.config, settings,
                   np.random.default_rng(0))
    assert np.array_equal(again.params, out.params)
    off = settle(bad, shape, likelihood, tracker.motion, tracker.config, SettleSettings(),
                 np.random.default_rng(0))
    assert np.array_equal(off.params, bad) and off.chosen == 0


def _session(sequence, **kwargs):
    session = TrackSession(TrackerConfig(particles=40, seed=3), init_source="detect",
                           new_id=iter(f"b{i}" for i in range(9)).__next__, **kwargs)
    for cam in sequence.camera_names:
        session.set_background(cam, list(sequence.background(cam)))
    return session


def test_session_settles_a_detected_start_deterministically(sequence):
    frames = [dataclasses.replace(sequence.frame_set(f), ground_truth=None)
              for f in sequence.frame_ids[::3][:6]]

    def run(settings):
        session = _session(sequence, settle_settings=settings)
        steps = pipeline.run(session, frames).steps
        return session, np.array([s.estimate.params for s in steps if s.estimate is not None])

    plain, plain_params = run(None)
    off, off_params = run(SettleSettings(steps=0))
    assert plain.last_settle is None and plain.counters.settles == 0
    assert np.array_equal(off_params, plain_params)   # off: today's estimates, bit for bit
    settled, params = run(SettleSettings(steps=3, widen=2.0))
    again, again_params = run(SettleSettings(steps=3, widen=2.0))
    assert np.array_equal(params, again_params)
    s = settled.last_settle
    assert settled.counters.settles == 1 and s is not None and s.seconds > 0
    assert s.log_likelihood >= s.start_log_likelihood
    # the track starts at the settled pose, and the attempt's time includes settling
    assert np.array_equal(params[0], s.params)
    assert settled.counters.detection_seconds >= settled.counters.settle_seconds
    assert params.shape == plain_params.shape
