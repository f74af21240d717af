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

"""HumanEva error metrics: worked examples of humaneva.md 5.2/5.3, masks, skipping, 2D."""

import json

import numpy as np
import pytest

from hppf_ros.evaluate import error_2d, error_3d, error_pixels, summarise_errors
from hppf_ros.joints import (
    BODY_POSE_INDEX,
    JOINT_INDEX,
    N_BODY_POSE,
    body_pose_to_joints,
    joints_to_body_pose,
)

TD = BODY_POSE_INDEX["torsoDistal"]


def tree_pose(seed=0):
    """20 body_pose points of a tree model (copies of a joint coincide), metres, z in 3..5."""
    rng = np.random.default_rng(seed)
    joints = rng.uniform(-0.8, 0.8, size=(15, 3)) + np.array([0.0, 0.0, 4.0])
    return joints_to_body_pose(joints)


def part_pose(seed=1):
    """20 distinct body_pose points (a part-based model), metres."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-0.8, 0.8, size=(N_BODY_POSE, 3)) + np.array([0.0, 0.0, 4.0])


class Pinhole:
    """Test fixture with known maths: f = 1000 px, principal point (320, 240), camera at the
    origin looking along +z, no distortion."""

    f = 1000.0
    c = np.array([320.0, 240.0])

    def project(self, points_m):
        points_m = np.asarray(points_m, dtype=float)
        z = points_m[:, 2]
        ok = z > 1e-9
        safe = np.where(ok, z, 1.0)
        return self.f * points_m[:, :2] / safe[:, None] + self.c, ok


@pytest.mark.parametrize("mode", ["paper", "toolbox"])
@pytest.mark.parametrize("relative", [False, True])
def test_identical_poses_score_zero(mode, relative):
    seq = np.stack([part_pose(s) for s in range(3)])
    err = error_3d(seq, seq, mode=mode, relative=relative)
    assert err.n_evaluated == 3 and err.n_skipped == 0
    np.testing.assert_array_equal(err.per_frame, 0.0)
    assert err.mean == 0.0 and err.std == 0.0
    assert len(err.joint_names) == (14 if relative else 15)


def test_pelvis_shift_toolbox_1p5_paper_1p0():
    gt = tree_pose()
    est = gt.copy()
    est[TD, 0] += 0.015  # 15 mm
    # Toolbox: the 5 paired joints have two exact zeros and drop out -> 15 / 10.
    assert error_3d(gt, est, mode="toolbox").mean == pytest.approx(1.5, abs=1e-9)
    assert error_3d(gt, est, mode="paper").mean == pytest.approx(1.0, abs=1e-9)
    # The same numbers from 15-joint inputs (expanded as a tree model in toolbox mode).
    gt15, est15 = body_pose_to_joints(gt), body_pose_to_joints(est)
    assert error_3d(gt15, est15, mode="toolbox").mean == pytest.approx(1.5, abs=1e-9)
    assert error_3d(gt15, est15).mean == pytest.approx(1.0, abs=1e-9)
    err = error_3d(gt, est, mode="toolbox")
    assert err.unit == "mm" and err.mode == "toolbox" and not err.relative
    # Dropped entries are NaN, the pelvis entry carries the 15 mm.
    assert err.per_joint[0, JOINT_INDEX["pelvis"]] == pytest.approx(15.0)
    assert np.isnan(err.per_joint[0, JOINT_INDEX["left_elbow"]])
    assert err.per_joint[0, JOINT_INDEX["left_wrist"]] == 0.0


@pytest.mark.parametrize("mode", ["paper", "toolbox"])
def test_relative_pelvis_shift_is_15mm(mode):
    gt = part_pose()
    est = gt.copy()
    est[TD] += np.array([0.009, -0.012, 0.0])  # |.| = 15 mm
    err = error_3d(gt, est, mode=mode, relative=True)
    assert err.mean == pytest.approx(15.0, abs=1e-9)
    assert "pelvis" not in err.joint_names and len(err.joint_names) == 14
    # The absolute error only sees the pelvis itself.
    assert error_3d(gt, est, mode="paper").mean == pytest.approx(1.0, abs=1e-9)


def test_toolbox_relative_swaps_head_markers():
    gt = part_pose()
    est = gt.copy()
    est[BODY_POSE_INDEX["headDistal"], 2] += 0.030  # 30 mm on the top of the head
    # error_rel.m: thorax = mean(e(torsoProximal)=0, e(headDistal)=30) = 15, head =
    # e(headProximal) = 0, the four limb pairs drop (two zeros): 10 entries -> 1.5 mm.
    rel = error_3d(gt, est, mode="toolbox", relative=True)
    assert rel.mean == pytest.approx(1.5, abs=1e-9)
    assert rel.per_joint[0, rel.joint_names.index("thorax")] == pytest.approx(15.0)
    assert rel.per_joint[0, rel.joint_names.index("head")] == 0.0
    # error.m: head = e(headDistal) = 30, thorax dropped: 10 entries -> 3.0 mm.
    assert error_3d(gt, est, mode="toolbox").mean == pytest.approx(3.0, abs=1e-9)
    # Paper, relative: only the head joint moves, 30 mm over 14 joints.
    paper = error_3d(gt, est, relative=True)
    assert paper.mean == pytest.approx(30.0 / 14, abs=1e-9)
    assert paper.per_joint[0, paper.joint_names.index("head")] == pytest.approx(30.0)


def test_paired_entry_is_mean_of_errors_not_of_positions():
    gt = part_pose()
    est = gt.copy()
    est[BODY_POSE_INDEX["upperLArmDistal"], 0] += 0.004
    est[BODY_POSE_INDEX["lowerLArmProximal"], 0] -= 0.004
    tb = error_3d(gt, est, mode="toolbox")
    assert tb.per_joint[0, JOINT_INDEX["left_elbow"]] == pytest.approx(4.0)
    # Paper averages positions first: the two 4 mm moves cancel.
    assert error_3d(gt, est).per_joint[0, JOINT_INDEX["left_elbow"]] == pytest.approx(0.0)


def test_disabled_estimate_markers_drop_out():
    gt = tree_pose()
    est = gt.copy()
    est[TD, 1] += 0.015
    wrist = BODY_POSE_INDEX["lowerLArmDistal"]
    est[wrist] = np.nan  # not estimated: allowed because it is disabled
    enabled = np.ones(N_BODY_POSE, dtype=bool)
    enabled[wrist] = False
    assert error_3d(gt, est, mode="toolbox", est_enabled=enabled).mean == pytest.approx(15 / 9)
    assert error_3d(gt, est, est_enabled=enabled).mean == pytest.approx(15 / 14)
    # One copy of a pair disabled: the pair is the error of the other copy.
    est2 = gt.copy()
    est2[BODY_POSE_INDEX["lowerLArmProximal"], 0] += 0.006
    en2 = np.ones(N_BODY_POSE, dtype=bool)
    en2[BODY_POSE_INDEX["upperLArmDistal"]] = False
    tb = error_3d(gt, est2, mode="toolbox", est_enabled=en2)
    assert tb.per_joint[0, JOINT_INDEX["left_elbow"]] == pytest.approx(6.0)
    # Paper: a joint averaged from a disabled copy is unknown, so it is not scored.
    paper = error_3d(gt, est2, est_enabled=en2)
    assert np.isnan(paper.per_joint[0, JOINT_INDEX["left_elbow"]])
    assert paper.mean == 0.0


def test_relative_needs_the_root():
    gt = part_pose()
    enabled = np.ones(N_BODY_POSE, dtype=bool)
    enabled[TD] = False
    for mode in ("paper", "toolbox"):
        err = error_3d(gt, gt, mode=mode, relative=True, est_enabled=enabled)
        assert err.n_evaluated == 0 and err.n_skipped == 1 and np.isnan(err.mean)


def test_invalid_frames_are_skipped_and_counted():
    gt = np.stack([tree_pose(s) for s in range(5)])
    est = gt.copy()
    est[0] += np.array([0.0, 0.010, 0.0])   # every joint 10 mm off
    est[3] += np.array([0.020, 0.0, 0.0])   # 20 mm
    est[4] += np.array([0.0, 0.0, 0.040])   # 40 mm
    valid = np.array([True, False, True, True, True])
    gt[2, BODY_POSE_INDEX["headDistal"], 1] = np.nan  # invalid ground truth
    est[1] = np.nan  # a skipped frame may hold anything
    err = error_3d(gt, est, valid=valid)
    np.testing.assert_array_equal(err.evaluated, [True, False, False, True, True])
    assert err.n_evaluated == 3 and err.n_skipped == 2
    np.testing.assert_allclose(err.per_frame[[0, 3, 4]], [10.0, 20.0, 40.0])
    assert np.isnan(err.per_frame[[1, 2]]).all()
    assert err.mean == pytest.approx(70.0 / 3)
    assert err.std == pytest.approx(np.std([10.0, 20.0, 40.0]))
    np.testing.assert_allclose(err.per_joint_mean, 70.0 / 3)


def test_nan_in_a_disabled_ground_truth_marker_keeps_the_frame():
    gt = part_pose()
    gt[BODY_POSE_INDEX["headDistal"]] = np.nan
    enabled = np.ones(N_BODY_POSE, dtype=bool)
    enabled[BODY_POSE_INDEX["headDistal"]] = False
    est = np.nan_to_num(gt, nan=0.0)
    est[BODY_POSE_INDEX["headDistal"]] = [0.1, 0.2, 4.5]  # never compared: GT lacks it
    err = error_3d(gt, est, mode="toolbox", gt_enabled=enabled)
    assert err.n_evaluated == 1 and err.mean == 0.0
    assert np.isnan(err.per_joint[0, JOINT_INDEX["head"]])


def test_bad_input_is_rejected_with_a_clear_message():
    gt = part_pose()
    est = gt.copy()
    est[BODY_POSE_INDEX["upperRLegDistal"], 0] = np.nan
    with pytest.raises(ValueError, match="upperRLegDistal"):
        error_3d(gt, est, mode="toolbox")
    with pytest.raises(ValueError, match="ground truth must have shape"):
        error_3d(np.zeros((14, 3)), np.zeros((15, 3)))
    with pytest.raises(ValueError, match="frames"):
        error_3d(np.zeros((2, 15, 3)), np.zeros((3, 15, 3)))
    with pytest.raises(ValueError, match="mode"):
        error_3d(gt, gt, mode="squared")
    with pytest.raises(ValueError, match="est_enabled"):
        error_3d(gt, gt, est_enabled=np.ones(15, dtype=bool))
    with pytest.raises(ValueError, match="valid"):
        error_3d(gt, gt, valid=np.ones(2, dtype=bool))


@pytest.mark.parametrize("mode", ["paper", "toolbox"])
def test_2d_error_of_a_pose_against_itself_is_zero(mode):
    seq = np.stack([part_pose(s) for s in range(4)])
    err = error_2d(seq, seq, Pinhole(), mode=mode)
    assert err.unit == "px" and err.n_evaluated == 4
    np.testing.assert_array_equal(err.per_frame, 0.0)


def test_2d_error_in_pixels():
    gt = tree_pose()
    gt[TD] = [0.3, -0.2, 4.0]
    est = gt.copy()
    est[TD, 0] += 0.010  # 10 mm sideways at 4 m depth -> 1000 * 0.01 / 4 = 2.5 px
    assert error_2d(gt, est, Pinhole()).mean == pytest.approx(2.5 / 15)
    assert error_2d(gt, est, Pinhole(), mode="toolbox").mean == pytest.approx(2.5 / 10)
    assert error_2d(gt, est, Pinhole(), relative=True).mean == pytest.approx(2.5)
    # The same from poses already projected to pixels.
    px = lambda x: Pinhole().project(x)[0]  # noqa: E731
    assert error_pixels(px(gt), px(est)).mean == pytest.approx(2.5 / 15)


def test_2d_point_behind_the_camera_is_a_disabled_marker():
    gt = tree_pose()
    gt[TD] = [0.3, -0.2, 4.0]
    est = gt.copy()
    est[TD, 0] += 0.010
    head = BODY_POSE_INDEX["headDistal"]
    est[head] = [0.0, 0.0, -1.0]
    err = error_2d(gt, est, Pinhole())
    assert np.isnan(err.per_joint[0, JOINT_INDEX["head"]])
    assert err.mean == pytest.approx(2.5 / 14)


def test_summary_is_json_ready():
    gt = np.stack([tree_pose(s) for s in range(3)])
    est = gt + np.array([0.0, 0.0, 0.005])
    err = error_3d(gt, est, valid=np.array([True, True, False]))
    summary = summarise_errors(err, per_frame=True)
    text = json.dumps(summary, allow_nan=False)
    back = json.loads(text)
    assert back["unit"] == "mm" and back["mode"] == "paper" and back["relative"] is False
    assert back["mean"] == pytest.approx(5.0) and back["std"] == pytest.approx(0.0, abs=1e-9)
    assert back["n_evaluated"] == 2 and back["n_skipped"] == 1
    assert back["joints"][0] == "pelvis" and len(back["per_joint_mean"]) == 15
    assert back["per_frame"][2] is None
    empty = summarise_errors(error_3d(gt, est, valid=np.zeros(3, dtype=bool)))
    assert empty["mean"] is None and empty["n_evaluated"] == 0
    json.dumps(empty, allow_nan=False)


def test_2d_error_with_the_real_camera():
    from hppf_ros.camera import Camera

    cam = Camera.look_at(
        "C1", [4.0, -3.0, 1.5], [0.0, 0.0, 1.0], 656, 490, fx=760.0, fy=765.0, cx=328.0,
        cy=245.0, dist=np.array([-0.2, 0.05, 0.001, -0.001, 0.0]),
    )
    rng = np.random.default_rng(3)
    gt = joints_to_body_pose(rng.uniform(-0.4, 0.4, (2, 15, 3)) + np.array([0.0, 0.0, 1.0]))
    assert error_2d(gt, gt, cam, mode="toolbox").mean == 0.0
    assert error_2d(gt, gt, cam).mean == 0.0
    est = gt.copy()
    wrist = BODY_POSE_INDEX["lowerRArmDistal"]
    est[:, wrist] += np.array([0.02, -0.01, 0.03])
    moved = np.linalg.norm(cam.project(est[:, wrist])[0] - cam.project(gt[:, wrist])[0], axis=-1)
    assert moved.min() > 1.0  # a visible move, several pixels
    tb = error_2d(gt, est, cam, mode="toolbox")
    np.testing.assert_allclose(tb.per_frame, moved / 10, rtol=1e-12)  # 5 pairs drop out
    paper = error_2d(gt, est, cam)
    np.testing.assert_allclose(paper.per_frame, moved / 15, rtol=1e-12)
    # Paper mode averages in 3D and then projects: same as projecting the 15 joints.
    j_gt, j_est = body_pose_to_joints(gt), body_pose_to_joints(est)
    direct = error_pixels(cam.project(j_gt)[0], cam.project(j_est)[0])
    np.testing.assert_allclose(paper.per_frame, direct.per_frame, rtol=1e-12)
