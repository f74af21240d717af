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

"""REP-155 message builders: URDF, body root transform, tracked ids and the 2-D skeleton."""

import cv2
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String

from hppf_ros import rep155
from hppf_ros.camera import Camera
from hppf_ros.joints import JOINT_INDEX
from hppf_ros.model.kinematics import joint_positions
from hppf_ros.model.params import N_PARAMS, PARAM_INDEX
from hppf_ros.model.shape import BodyShape
from hppf_ros.rep155_urdf import body_urdf
from hppf_ros.ros import rep155_outputs as out

STAMP = 1_700_000_000_250_000_001


def leaning_pose():
    p = np.zeros(N_PARAMS)
    p[PARAM_INDEX["root_x"]], p[PARAM_INDEX["root_z"]] = 0.4, 0.95
    p[PARAM_INDEX["body_yaw"]] = 2.0
    p[PARAM_INDEX["spine_tilt"]], p[PARAM_INDEX["spine_azimuth"]] = 0.3, 1.0
    p[PARAM_INDEX["left_shoulder_flexion"]] = 0.8
    return p


def camera():
    return Camera.look_at("C1", [4.0, 0.5, 1.4], [0.0, 0.0, 1.0], width=640, height=480,
                          fx=500.0, fy=500.0, cx=319.5, cy=239.5,
                          dist=np.array([-0.2, 0.05, 0.001, -0.002, 0.0]))


def test_urdf_message_survives_serialisation():
    shape = BodyShape.default()
    msg = out.urdf_message(shape, "k2")
    back = deserialize_message(serialize_message(msg), String)
    assert back.data == body_urdf(shape, "k2") and "body_k2" in back.data


def test_body_transform_is_the_root_transform():
    p = leaning_pose()
    tf = out.body_transform(p, STAMP, "world", "k2")
    assert tf.header.frame_id == "world" and tf.child_frame_id == "body_k2"
    assert (tf.header.stamp.sec, tf.header.stamp.nanosec) == divmod(STAMP, 10**9)
    t, q = rep155.body_root_transform(p)
    tr, rot = tf.transform.translation, tf.transform.rotation
    np.testing.assert_array_equal([tr.x, tr.y, tr.z], t)
    np.testing.assert_array_equal([rot.x, rot.y, rot.z, rot.w], q)
    assert [tr.x, tr.y, tr.z] == [0.4, 0.0, 0.95]
    # a leaning torso: the root is no pure yaw any more, but stays a unit quaternion
    assert abs(rot.x) > 0.05 and np.linalg.norm(q) == pytest.approx(1.0)
    with pytest.raises(ValueError, match="one pose"):
        out.body_transform(np.stack([p, p]), STAMP, "world", "k2")


def test_builders_of_missing_packages_say_which():
    if not out.HAVE_TF2_MSGS:
        with pytest.raises(out.MissingMessagePackageError, match="tf2_msgs"):
            out.tf_message([])
    if not out.HAVE_HRI_MSGS:
        with pytest.raises(out.MissingMessagePackageError, match="hri_msgs"):
            out.tracked_ids(["k2"], STAMP)
    if out.HAVE_TF2_MSGS and out.HAVE_HRI_MSGS:
        pytest.skip("both message packages import")


def test_skeleton_keypoints_are_the_projected_joints_normalised():
    cam = camera()
    joints = joint_positions(leaning_pose(), BodyShape.default())
    kp = rep155.skeleton2d_keypoints(joints, cam)
    assert kp.shape == (18, 3)
    # OpenCV's own projection of the same points, independently of Camera.project
    rvec, _ = cv2.Rodrigues(cam.R)
    uv, _ = cv2.projectPoints(joints, rvec, cam.t, cam.K, cam.dist)
    uv = uv[:, 0]
    for k, name in ((1, "thorax"), (2, "right_shoulder"), (7, "left_wrist"),
                    (13, "left_ankle")):
        np.testing.assert_allclose(kp[k, :2], (uv[JOINT_INDEX[name]] + 0.5) / [640, 480],
                                   atol=1e-6)
        assert kp[k, 2] == 1.0
    np.testing.assert_array_equal(kp[[0, 14, 15, 16, 17]], 0.0)


def test_skeleton_keypoints_outside_the_image_have_no_confidence():
    cam = camera()
    joints = joint_positions(leaning_pose(), BodyShape.default()).copy()
    joints[JOINT_INDEX["left_wrist"]] = [0.0, 30.0, 1.0]        # far to the side
    joints[JOINT_INDEX["right_ankle"]] = [8.0, 0.5, 1.0]        # behind the camera
    kp = rep155.skeleton2d_keypoints(joints, cam)
    assert kp[7, 2] == 0.0 and kp[10, 2] == 0.0
    assert np.all((kp[:, :2] >= 0) & (kp[:, :2] <= 1))
    assert kp[2, 2] == 1.0
    with pytest.raises(ValueError, match="joints15"):
        rep155.skeleton2d_keypoints(joints[:14], cam)


@pytest.mark.skipif(not out.HAVE_HRI_MSGS, reason="hri_msgs does not import yet")
def test_hri_messages_round_trip():
    cam = camera()
    joints = joint_positions(leaning_pose(), BodyShape.default())
    msg = out.skeleton2d(joints, cam, STAMP, "C1_optical_frame")
    back = deserialize_message(serialize_message(msg), type(msg))
    got = np.array([[p.x, p.y, p.c] for p in back.skeleton])
    np.testing.assert_allclose(got, rep155.skeleton2d_keypoints(joints, cam), atol=1e-6)
    assert back.header.frame_id == "C1_optical_frame"
    ids = out.tracked_ids(["k2", "m9"], STAMP)
    assert list(deserialize_message(serialize_message(ids), type(ids)).ids) == ["k2", "m9"]


@pytest.mark.skipif(not out.HAVE_TF2_MSGS, reason="tf2_msgs does not import yet")
def test_tf_message_holds_the_body_transform():
    tf = out.body_transform(leaning_pose(), STAMP, "world", "k2")
    msg = out.tf_message([tf])
    back = deserialize_message(serialize_message(msg), type(msg))
    assert [t.child_frame_id for t in back.transforms] == ["body_k2"]


def test_body_state_is_the_joint_values_and_root_transform_of_one_pass():
    rng = np.random.default_rng(14)
    for params in (rng.normal(0.0, 1.0, N_PARAMS), rng.normal(0.0, 1.0, (5, N_PARAMS))):
        values, translation, quat = rep155.body_state(params)
        root = rep155.body_root_transform(params)
        assert values.tobytes() == rep155.joint_state_values(params).tobytes()
        assert translation.tobytes() == root[0].tobytes() and quat.tobytes() == root[1].tobytes()
        assert values.shape == params.shape[:-1] + (20,)
    msg = out.root_transform(translation[0], quat[0], 10**9 + 7, "world", "b1")
    built = out.body_transform(params[0], 10**9 + 7, "world", "b1")
    assert msg == built and msg.child_frame_id == "body_b1"
