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

"""Synthetic Plug-in-Gait markers: the toolbox conversion gives back the clip's joints."""

from pathlib import Path

import numpy as np
import pytest

from hppf_ros.data.clips import load_clip
from hppf_ros.data.humaneva.body_pose import (
    HEAD_LENGTH_MM,
    SHAPE_MARKERS,
    BodyPoseConverter,
    limb_parameters,
    resolve_dynamic,
)
from hppf_ros.data.humaneva.mocap import MocapTrial
from hppf_ros.data.synth.body import BodyShape, build_body
from hppf_ros.data.synth.markers import VALIDITY_MARKERS, synthesise_mocap
from hppf_ros.data.synth.skeleton import clip_pose, rest_pose
from hppf_ros.joints import BODY_POSE_INDEX, JOINT_INDEX, body_pose_to_joints

HEAD = JOINT_INDEX["head"]


@pytest.fixture(scope="module")
def synth():
    clip = load_clip("cmu_07_01_walk")
    rows = np.arange(100, 142)              # 21 video frames' worth of rows
    offset = np.array([-0.52, 0.3, 0.0])
    shape = BodyShape.sample(np.random.default_rng(11))
    pose = clip_pose(clip, rows, offset)
    rest = rest_pose(clip, 5)
    mocap = synthesise_mocap(pose, build_body(pose, shape), rest, build_body(rest, shape),
                             shape, "S2")
    dyn = MocapTrial(Path("Combo_1.mat"), mocap.dynamic_mm, mocap.labels, 120.0)
    static = MocapTrial(Path("Static.mat"), mocap.static_mm, mocap.labels, 120.0)
    params = limb_parameters(static, mocap.mp)
    return clip, rows, offset, mocap, dyn, params


def test_labels_resolve_uniquely_in_plug_in_gait_order(synth):
    *_, mocap, dyn, _ = synth
    layout = resolve_dynamic(dyn)
    assert layout.order_problems == ()
    assert layout.matches["LASI"].label == "S2:LASI"
    assert set(SHAPE_MARKERS) <= set(VALIDITY_MARKERS)
    # every validity marker has x + y + z != 0 in every row (otherwise the frame is invalid)
    assert np.all(dyn.markers[:, layout.validity].sum(axis=2) != 0)


def test_toolbox_conversion_reproduces_targets_and_clip_joints(synth):
    clip, rows, offset, mocap, dyn, params = synth
    conv = BodyPoseConverter(dyn, params)
    assert params[0, 0] == pytest.approx(mocap.p11_mm, abs=1e-9)
    assert params[5, 0] == 0.0 and params[7, 0] == 0.0
    clip_mm = (clip.joints15[rows] + offset) * 1000.0
    for p in range(1, dyn.n_rows - 1):      # every row (floor(p) + 1 must exist)
        points, valid = conv.convert(float(p))
        assert valid, p
        joints = body_pose_to_joints(points)
        np.testing.assert_allclose(joints, mocap.targets_mm[p - 1], atol=0.01, rtol=0)
        keep = np.arange(15) != HEAD
        np.testing.assert_allclose(joints[keep], clip_mm[p - 1][keep], atol=0.01, rtol=0)
        # head: the toolbox's fixed 316.103 mm from the thorax origin, toward Head_end
        head_prox = points[BODY_POSE_INDEX["headProximal"]]
        assert np.linalg.norm(joints[HEAD] - head_prox) == pytest.approx(HEAD_LENGTH_MM)
        head_end = (clip.joint("Head_end")[rows[p - 1]] + offset) * 1000.0
        direction = (head_end - head_prox) / np.linalg.norm(head_end - head_prox)
        np.testing.assert_allclose((joints[HEAD] - head_prox) / HEAD_LENGTH_MM, direction,
                                   atol=1e-9)
        # thorax: torsoProximal and headProximal straddle the neck by a few mm only
        spread = np.linalg.norm(points[BODY_POSE_INDEX["torsoProximal"]] - head_prox)
        assert 2.0 < spread < 15.0


def test_shape_markers_describe_the_rendered_body(synth):
    *_, mocap, _, params = synth
    # P11 = half the shoulder-marker distance minus a marker radius: a torso radius
    assert 120.0 < params[0, 0] < 220.0
    # the head's cone radius is a head size
    assert 70.0 < params[9, 0] < 130.0
