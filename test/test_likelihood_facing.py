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


"""The front/back cue on real rendered frames of the synthetic walk (real OpenCV maps).

The walk's subject has a face in front and hair at the back (``hppf synth``): at the true
pose the cue must favour the true heading over the same pose turned 180 degrees, and a
nearly equal score for the pose turned 90 degrees either way would mean it reads nothing
but noise.
"""

from __future__ import annotations

import numpy as np
import pytest

from hppf_ros.config import TrackerConfig
from hppf_ros.data.humaneva import HumanEvaSequence
from hppf_ros.data.synth.cache import default_sequence
from hppf_ros.likelihood import BodyLikelihood
from hppf_ros.likelihood.facing import (
    FacingBodyLikelihood,
    FacingCue,
    head_surface_points,
    make_body_likelihood,
)
from hppf_ros.model.fit import fit_pose
from hppf_ros.model.params import PARAM_INDEX
from hppf_ros.model.shape import BodyShape
from hppf_ros.tracker import Tracker

YAW = PARAM_INDEX["body_yaw"]


@pytest.fixture(scope="module")
def walk():
    """(tracker initialised at frame 0's truth, its sequence, the 20 fps frame ids)."""
    seq = HumanEvaSequence(default_sequence(), "S2", "Combo", 1)
    tracker = Tracker(TrackerConfig())
    for cam in seq.camera_names:
        tracker.set_background(cam, list(seq.background(cam)))
    frames = seq.frame_ids[::3]
    first = seq.frame_set(frames[0])
    tracker.initialise(first, first.ground_truth)
    return tracker, seq, frames


def turned(params: np.ndarray, deg: float) -> np.ndarray:
    out = params.copy()
    out[YAW] += np.radians(deg)
    return out


def test_surface_points_lie_on_the_head_in_front_and_behind():
    shape = BodyShape.default()
    p = np.zeros((1, 24))
    p[0, PARAM_INDEX["root_z"]] = 1.0
    world, normals = head_surface_points(p, shape)
    assert world.shape == normals.shape == (1, 2, 10, 3)
    # facing world +x at zero yaw: the front points are ahead of the back ones, normals out
    assert np.all(world[0, 0, :, 0] > world[0, 1, :, 0] + 0.1)
    assert np.all(normals[0, 0, :, 0] > 0.5) and np.all(normals[0, 1, :, 0] < -0.5)
    np.testing.assert_allclose(np.linalg.norm(normals, axis=-1), 1.0)
    # turned 180 degrees about the pelvis (at the origin): the front now points to -x
    front, _ = head_surface_points(turned(p[0], 180.0)[None], shape)
    np.testing.assert_allclose(front[0, 0, :, :2], -world[0, 0, :, :2], atol=1e-9)
    np.testing.assert_allclose(front[0, :, :, 2], world[0, :, :, 2], atol=1e-9)
    assert np.all(front[0, 0, :, 0] < front[0, 1, :, 0] - 0.1)


def test_true_heading_beats_the_turned_round_pose_on_rendered_frames(walk):
    tracker, seq, frames = walk
    cue = FacingCue(tracker.shape, [v.camera for v in seq.frame_set(frames[0]).views])
    first = seq.frame_set(frames[0])
    truth0 = tracker.history[0]
    cue.set_reference(truth0, tracker.observe(first))
    assert cue.log_ratio is not None and np.ptp(cue.log_ratio) > 1.0   # face vs hair
    margins = []
    for f in frames[5:30:6]:
        fs = seq.frame_set(f)
        obs = tracker.observe(fs)
        truth = fit_pose(fs.ground_truth, tracker.shape)
        poses = np.stack([truth, turned(truth, 180.0), turned(truth, 90.0),
                          turned(truth, -90.0)])
        s = cue.log_facing(poses, obs)
        margins.append(s[0] - s[1])
        assert s[0] > s[1] + 1.0                    # nats, over the four cameras
        assert s[0] > max(s[2], s[3]) - 0.5 * (s[0] - s[1])
    assert np.mean(margins) > 2.0
    # no reference yet, or weight 0: no term at all
    fresh = FacingCue(tracker.shape, cue.cameras.values())
    assert np.all(fresh.log_facing(poses, obs) == 0.0)
    fresh.weight = 0.0
    fresh.set_reference(truth0, tracker.observe(first))
    assert np.all(fresh.log_facing(poses, obs) == 0.0)


def test_facing_likelihood_adds_the_cue_to_the_global_term_only(walk):
    tracker, seq, frames = walk
    fs = seq.frame_set(frames[10])
    obs = tracker.observe(fs)
    cams = [v.camera for v in fs.views]
    plain = BodyLikelihood(tracker.shape, cams)
    facing = FacingBodyLikelihood(tracker.shape, cams, facing_weight=2.0)
    first_obs = tracker.observe(seq.frame_set(frames[0]))
    for lik in (plain, facing):
        lik.set_observations(first_obs)
        lik.set_reference_colours(tracker.history[0])
        lik.set_observations(obs)
    truth = fit_pose(fs.ground_truth, tracker.shape)
    poses = np.stack([truth, turned(truth, 180.0)])
    cue = facing.facing.log_facing(poses, obs)
    assert cue[0] > cue[1]
    np.testing.assert_allclose(facing.log_global(poses), plain.log_global(poses) + cue)
    np.testing.assert_array_equal(facing.log_parts(poses, np.arange(10)),
                                  plain.log_parts(poses, np.arange(10)))
    with pytest.raises(ValueError, match="facing weight"):
        FacingCue(tracker.shape, cams, weight=-1.0)


def test_value_bins_merge_brightness_and_the_tracker_factory(walk):
    tracker, seq, frames = walk
    first = seq.frame_set(frames[0])
    obs0 = tracker.observe(first)
    cams = [v.camera for v in first.views]
    cfg = TrackerConfig()
    merged = FacingCue(tracker.shape, cams, value_bins=cfg.observe.colour_bins[2])
    merged.set_reference(tracker.history[0], obs0)
    # 8 x 4 x 4 HSV bins with the 4 value bins merged: 32 hue-saturation bins
    assert merged.log_ratio.shape == (int(obs0[0].colour_bins) // 4,)
    fs = seq.frame_set(frames[20])
    truth = fit_pose(fs.ground_truth, tracker.shape)
    s = merged.log_facing(np.stack([truth, turned(truth, 180.0)]), tracker.observe(fs))
    assert s[0] > s[1] + 1.0
    assert type(make_body_likelihood(tracker.shape, cams, cfg.likelihood, cfg.model,
                                     cfg.observe)) is BodyLikelihood
    cfg.likelihood.facing_weight = 0.5
    lik = make_body_likelihood(tracker.shape, cams, cfg.likelihood, cfg.model, cfg.observe)
    assert isinstance(lik, FacingBodyLikelihood)
    assert lik.facing.weight == 0.5 and lik.facing.value_bins == 4
    with pytest.raises(ValueError, match="value_bins"):
        FacingCue(tracker.shape, cams, value_bins=0)
