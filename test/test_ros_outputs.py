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

"""Unit tests of the node's message conversions, marker ids, parameters and mailbox."""

import threading

import numpy as np
import pytest
from geometry_msgs.msg import TransformStamped
from rclpy.serialization import serialize_message
from sensor_msgs.msg import CameraInfo, Image
from visualization_msgs.msg import Marker

from hppf_ros import rep155
from hppf_ros.camera import Camera
from hppf_ros.config import TrackerConfig, constraints, flatten
from hppf_ros.data.bag.topics import STREAM_QOS, TF_STATIC_QOS, background_qos
from hppf_ros.data.messages import (
    MessageError,
    camera_info_message_fields,
    fill_message,
    image_fields,
    transform_fields,
)
from hppf_ros.joints import BONES, JOINT_INDEX
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.model.params import N_PARAMS, PARAM_INDEX
from hppf_ros.model.shape import BodyShape
from hppf_ros.ros import outputs, qos, rep155_outputs
from hppf_ros.ros.bag_player import cdr_header_stamp_ns, message_class
from hppf_ros.ros.inputs import FrameAssembler, error_kind
from hppf_ros.ros.mailbox import LatestSlot
from hppf_ros.ros.params import core_descriptors

STAMP = 1_000_000_000_123_456_789


def pose_params() -> np.ndarray:
    p = np.zeros(N_PARAMS)
    p[PARAM_INDEX["root_z"]] = 1.0
    p[PARAM_INDEX["body_yaw"]] = 0.7
    p[PARAM_INDEX["left_elbow_flexion"]] = 0.5
    p[PARAM_INDEX["right_knee_flexion"]] = 0.3
    return p


@pytest.fixture(scope="module")
def body():
    shape = BodyShape.default()
    params = pose_params()
    pose = forward_kinematics(params[None], shape)
    single = type(pose)(pose.rotations[0], pose.origins[0], pose.joints[0])
    return params, shape, single


def camera() -> Camera:
    return Camera.look_at("C1", [4.0, 0.0, 1.5], [0.0, 0.0, 1.0], width=160, height=120,
                          fx=150.0, fy=150.0, cx=79.5, cy=59.5,
                          dist=np.array([-0.1, 0.01, 0.001, -0.001, 0.0]))


def test_joint_state_names_and_values(body):
    params, _, _ = body
    msg = outputs.joint_state(params, STAMP, "world", "abc12")
    assert msg.name == rep155.joint_names("abc12")
    assert all(n.endswith("_abc12") for n in msg.name)
    np.testing.assert_array_equal(msg.position, rep155.joint_state_values(params))
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(STAMP, 10**9)
    # angles about human_description's axes: elbow as ours, knee negative; the yaw is
    # the root transform's, not a joint
    position = dict(zip(msg.name, msg.position, strict=True))
    assert position["l_elbow_abc12"] == 0.5 and position["r_knee_abc12"] == -0.3
    assert len(msg.name) == 20 and "body_yaw_abc12" not in position


def test_body_pose_is_the_yaw_about_z_at_the_pelvis(body):
    params, _, pose = body
    tf = rep155_outputs.body_transform(params, STAMP, "world", "abc12")
    assert tf.child_frame_id == "body_abc12" and tf.header.frame_id == "world"
    q = tf.transform.rotation
    from scipy.spatial.transform import Rotation

    R = Rotation.from_quat([q.x, q.y, q.z, q.w]).as_matrix()
    np.testing.assert_allclose(R[:, 0], [np.cos(0.7), np.sin(0.7), 0.0], atol=1e-12)
    t = tf.transform.translation
    np.testing.assert_allclose([t.x, t.y, t.z], pose.joints[JOINT_INDEX["pelvis"]], atol=1e-12)


def test_marker_ids_are_stable_and_reset_prepends_deleteall(body):
    params, shape, pose = body
    conf = np.linspace(0, 1, 10)
    a = outputs.markers(pose.joints, pose, shape, conf, STAMP, "world", "b1", reset=True)
    b = outputs.markers(pose.joints + 0.1, pose, shape, conf, STAMP + 1, "world", "b1")
    assert a.markers[0].action == Marker.DELETEALL
    assert all(m.action == Marker.ADD for m in b.markers)
    ids_a = [(m.ns, m.id, m.type) for m in a.markers[1:]]
    ids_b = [(m.ns, m.id, m.type) for m in b.markers]
    assert ids_a == ids_b
    assert ids_b[:2] == [("b1/joints", 0, Marker.SPHERE_LIST), ("b1/bones", 0, Marker.LINE_LIST)]
    assert ids_b[2:] == [("b1/parts", k, Marker.CYLINDER) for k in range(10)]
    joints, bones = b.markers[0], b.markers[1]
    assert len(joints.points) == len(joints.colors) == 15
    assert len(bones.points) == 2 * len(BONES)
    lifetime = joints.lifetime.sec + joints.lifetime.nanosec * 1e-9
    assert lifetime == pytest.approx(outputs.MARKER_LIFETIME_S)
    alphas = [m.color.a for m in b.markers[2:]]
    assert alphas == pytest.approx(0.2 + 0.6 * conf, abs=1e-6)


def test_part_cylinders_span_their_joints(body):
    _, shape, pose = body
    cyl = outputs.part_cylinders(pose, shape)
    from scipy.spatial.transform import Rotation

    for part, (a, b) in {2: ("left_shoulder", "left_elbow"), 3: ("left_elbow", "left_wrist"),
                         8: ("right_hip", "right_knee"), 9: ("right_knee", "right_ankle")}.items():
        axis = Rotation.from_quat(cyl[part]["quaternion"]).as_matrix()[:, 2]
        half = cyl[part]["scale"][2] / 2
        ends = cyl[part]["centre"] - half * axis, cyl[part]["centre"] + half * axis
        np.testing.assert_allclose(ends[0], pose.joints[JOINT_INDEX[a]], atol=1e-9)
        np.testing.assert_allclose(ends[1], pose.joints[JOINT_INDEX[b]], atol=1e-9)


def test_action_primitives_message(body):
    msg = outputs.action_primitives({"left_arm": 3, "torso": 17}, STAMP, "b1")
    status = msg.status[0]
    assert status.hardware_id == "b1"
    assert [(kv.key, kv.value) for kv in status.values] == [("left_arm", "3"), ("torso", "17")]
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == divmod(STAMP, 10**9)


def test_overlay_draws_the_projected_joints(body):
    _, shape, pose = body
    cam = camera()
    image = np.zeros((120, 160, 3), np.uint8)
    msg = outputs.overlay(image, cam, pose.joints, pose, shape, STAMP, "C1_optical_frame")
    drawn = np.frombuffer(bytes(msg.data), np.uint8).reshape(120, 160, 3)
    assert not image.any()  # the input is not drawn on
    uv, valid = cam.project(pose.joints)
    assert valid.all()
    for u, v in np.round(uv).astype(int):
        assert drawn[v, u].any(), (u, v)
    assert drawn.any(axis=2).mean() < 0.5  # the model, not a filled frame


# ---------------------------------------------------------------- inputs

def good_messages(cam: Camera):
    rgb = np.random.default_rng(1).integers(0, 255, (cam.height, cam.width, 3), np.uint8)
    image = fill_message(Image(), image_fields(rgb, STAMP, "C1_optical_frame"))
    info = fill_message(CameraInfo(), camera_info_message_fields(cam, STAMP, "C1_optical_frame"))
    return rgb, image, info


def test_frame_assembler_builds_the_bag_readers_frame_set():
    cam = camera()
    rgb, image, info = good_messages(cam)
    fa = FrameAssembler(["C1"], "world")
    with pytest.raises(MessageError) as err:
        fa.assemble(STAMP, [image], [info])
    assert err.value.topic == "C1/extrinsics" and error_kind(err.value) == "extrinsics.transform"
    tf = fill_message(TransformStamped(), transform_fields(cam, 0, "world", "C1_optical_frame"))
    assert fa.extrinsics_from_transform(tf, "C1/extrinsics", "topic") == "C1"
    fs = fa.assemble(STAMP, [image], [info])
    np.testing.assert_array_equal(fs.views[0].image, rgb)
    uv_node, _ = fs.views[0].camera.project(np.array([[0.3, 0.2, 1.1]]))
    uv_true, _ = cam.project(np.array([[0.3, 0.2, 1.1]]))
    np.testing.assert_allclose(uv_node, uv_true, atol=1e-9)
    tf.header.frame_id = "map"
    with pytest.raises(MessageError, match="expected the world frame 'world'"):
        fa.extrinsics_from_transform(tf, "C1/extrinsics", "topic")
    tf.child_frame_id = "C9_optical_frame"
    assert fa.extrinsics_from_transform(tf, "C1/extrinsics", "topic") is None


@pytest.mark.parametrize("spoil, kind", [
    (lambda im, info: setattr(im, "encoding", "32FC1"), "image_raw.encoding"),
    (lambda im, info: setattr(im, "step", 10), "image_raw.step"),
    (lambda im, info: setattr(info, "width", 200), "image_raw.width"),
    (lambda im, info: setattr(info, "k", [0.0] * 9), "camera_info.camera_info"),
    (lambda im, info: setattr(info, "distortion_model", "pinhole_spline"),
     "camera_info.camera_info"),
])
def test_frame_assembler_names_the_bad_field(spoil, kind):
    cam = camera()
    _, image, info = good_messages(cam)
    fa = FrameAssembler(["C1"], "world")
    fa.set_extrinsics("C1", cam.R, cam.t, "parameters")
    spoil(image, info)
    with pytest.raises(MessageError) as err:
        fa.assemble(STAMP, [image], [info])
    assert error_kind(err.value) == kind


def test_parameter_extrinsics_win_over_topics():
    cam = camera()
    fa = FrameAssembler(["C1"], "world")
    fa.set_extrinsics("C1", cam.R, cam.t, "parameters")
    assert not fa.set_extrinsics("C1", np.eye(3), np.zeros(3), "C1/extrinsics")
    np.testing.assert_array_equal(fa.extrinsics["C1"][0], cam.R)


# ---------------------------------------------------------------- parameters, qos, mailbox

def test_every_config_leaf_is_declared_with_a_range_or_is_not_numeric():
    declared = core_descriptors()
    flat = flatten(TrackerConfig())
    assert set(declared) == set(flat)
    for name, (default, d) in declared.items():
        assert d.read_only and d.description == constraints()[name].description
        sample = default[0] if isinstance(default, list) and default else default
        numeric = isinstance(sample, int | float) and not isinstance(sample, bool)
        if numeric:   # arrays: check_config checks each item (ROS ranges are for scalars)
            assert constraints()[name].ranged, f"{name}: give its Constraint a range"
            rng = d.integer_range or d.floating_point_range
            assert len(rng) == (0 if isinstance(default, list) else 1), name
            if isinstance(default, list):
                continue
            assert len(rng) == 1 and rng[0].from_value <= sample <= rng[0].to_value, name


def test_bag_qos_follows_rosbag2():
    latched = qos.bag_qos([TF_STATIC_QOS])
    assert latched.durability == qos.LATCHED_QOS.durability and latched.depth == 10
    assert qos.bag_qos([STREAM_QOS]) == qos.REPLAY_DEFAULT_QOS
    assert qos.bag_qos([]) == qos.REPLAY_DEFAULT_QOS
    assert qos.bag_qos([TF_STATIC_QOS, STREAM_QOS]) == qos.REPLAY_DEFAULT_QOS  # disagree
    # A latched topic deeper than 10 (background frames) keeps its recorded depth.
    deep = qos.bag_qos([background_qos(25)])
    assert (deep.depth, deep.durability, deep.reliability) == (
        25, qos.LATCHED_QOS.durability, qos.LATCHED_QOS.reliability)
    assert qos.bag_qos([background_qos(3)]).depth == 10
    assert qos.bag_qos([background_qos(25), background_qos(40)]).depth == 40


def test_node_inputs_are_the_sensor_data_profile_two_deep():
    """The node's image readers match what a camera driver offers, with a short queue."""
    node_qos, sensor = qos.NODE_INPUT_QOS, qos.SENSOR_QOS
    assert (node_qos.reliability, node_qos.durability, node_qos.history) == (
        sensor.reliability, sensor.durability, sensor.history)
    assert (node_qos.depth, sensor.depth) == (2, 5)


def test_cdr_header_stamp_matches_rclpy_serialisation():
    msg = fill_message(Image(), image_fields(np.zeros((2, 3, 3), np.uint8), STAMP, "x"))
    assert cdr_header_stamp_ns(serialize_message(msg)) == STAMP
    assert message_class("sensor_msgs/msg/Image") is Image
    assert message_class("no_such_pkg/msg/Thing") is None


def test_latest_slot_keeps_only_the_newest():
    slot = LatestSlot()
    assert slot.take(timeout_s=0.01) is None
    for i in range(5):
        slot.put(i)
    assert slot.take() == 4 and slot.dropped == 4 and slot.accepted == 5
    got = []
    t = threading.Thread(target=lambda: got.append(slot.take(timeout_s=5)))
    t.start()
    slot.put("x")
    t.join()
    assert got == ["x"]
    slot.close()
    assert slot.take(timeout_s=5) is None


def test_background_collector_groups_one_burst_per_set():
    from hppf_ros.data.bag.codec import build
    from hppf_ros.ros.inputs import BackgroundCollector

    rng = np.random.default_rng(4)
    frames = [rng.integers(0, 256, (4, 5, 3), dtype=np.uint8) for _ in range(3)]

    def msg(rgb, stamp=STAMP):
        return build("sensor_msgs/msg/Image", image_fields(rgb, stamp, "C1_optical_frame"))

    c = BackgroundCollector("/C1/background", settle_s=0.5)
    assert not c.settled(0.0) and c.version == 0
    for k, f in enumerate(frames):
        c.add(msg(f), now=0.1 * k)
    assert not c.settled(0.6) and c.settled(0.75)         # 0.5 s after the last frame
    assert c.version == 1 and len(c.frames) == 3
    for got, want in zip(c.frames, frames, strict=True):
        np.testing.assert_array_equal(got, want)
    c.add(msg(frames[2][:, ::-1].copy()), now=3.0)        # a late (repaired) frame joins
    assert (c.version, len(c.frames)) == (1, 4)
    with pytest.raises(MessageError, match=r"/C1/background: field 'height'"):
        c.add(msg(frames[0][:3]), now=3.1)                 # wrong size: rejected, set kept
    assert len(c.frames) == 4
    held = list(c.frames)
    assert c.pending == 4 and len(c.take()) == 4 and c.pending == 0 and c.take() is None
    for k, f in enumerate(held):                           # a replay loop re-publishes
        c.add(msg(f), now=9.0 + 0.1 * k)
    assert (c.version, len(c.frames), c.pending) == (1, 4, 0)
    assert c.settled(9.4)                                  # nothing new to wait for
    c.add(msg(frames[0]), now=10.0)                        # a re-publication that differs
    c.add(msg(frames[2]), now=10.1)                        # at frame 1: a new set
    assert (c.version, len(c.frames), c.pending) == (2, 2, 2) and not c.settled(10.5)
    np.testing.assert_array_equal(c.frames[1], frames[2])
    c.add(msg(frames[1], STAMP + 1), now=11.0)             # another stamp: a new set
    assert (c.version, len(c.frames), c.stamp_ns) == (3, 1, STAMP + 1)
