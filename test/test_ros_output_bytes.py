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

"""The node's per-step messages, built by attribute, carry what the field-dict path carries.

Every output of a step (joint states, /tf, skeleton2d, tracked ids, markers, body_pose,
action primitives, ~/joints) is built by its builder in ``hppf_ros.ros`` and, as a
reference, filled by the generic :func:`hppf_ros.data.messages.fill_message` from the field
dicts the message contract spells out, for estimates of the tracker on the default
synthetic walk. Both are serialized and read back; the fields must agree bit for bit
(floats compared as their bits, so -0.0 and 0.0 differ). The raw buffers themselves are not
compared: the CDR serializer leaves its alignment padding uninitialised, so two
serializations of one message differ in those bytes; their lengths must agree.
"""

from __future__ import annotations

import array
import struct
from typing import Any

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TransformStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from visualization_msgs.msg import Marker, MarkerArray

from hppf_ros import rep155
from hppf_ros.bench.run import open_sequence, tracking_frames
from hppf_ros.config import TrackerConfig
from hppf_ros.data.messages import fill_message, header_fields, joints_to_pose_array_fields
from hppf_ros.data.synth.cache import default_sequence
from hppf_ros.joints import BONES, JOINT_INDEX, LEFT_JOINTS, RIGHT_JOINTS
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.ros import outputs, rep155_outputs
from hppf_ros.tracker import Tracker

STAMP = 1_700_000_000_123_456_789
BODY = "abc12"

needs_hri = pytest.mark.skipif(not rep155_outputs.HAVE_HRI_MSGS, reason="hri_msgs missing")
needs_tf2 = pytest.mark.skipif(not rep155_outputs.HAVE_TF2_MSGS, reason="tf2_msgs missing")


@pytest.fixture(scope="module")
def steps() -> list[dict[str, Any]]:
    """Three tracked estimates (200 particles, seed 0) with the shape and a camera."""
    seq = open_sequence(default_sequence())
    frames = tracking_frames(seq, 3)
    first = seq.frame_set(frames[0])
    tracker = Tracker(TrackerConfig(seed=0))
    tracker.initialise(first, first.ground_truth)
    out = []
    for frame in frames[1:]:
        estimate = tracker.step(seq.frame_set(frame))
        out.append({"estimate": estimate, "shape": tracker.shape,
                    "pose": forward_kinematics(estimate.params, tracker.shape),
                    "camera": first.views[0].camera})
    return out


def exact(msg: Any) -> Any:
    """A message's fields as nested tuples, floats as their bits (exact comparison)."""
    if hasattr(msg, "get_fields_and_field_types"):
        return tuple((name, exact(getattr(msg, name)))
                     for name in msg.get_fields_and_field_types())
    if isinstance(msg, float):
        return struct.pack("<d", msg)
    if isinstance(msg, array.array | np.ndarray):
        return msg.tobytes()
    if isinstance(msg, list | tuple):
        return tuple(exact(v) for v in msg)
    return msg


def assert_same_on_the_wire(built: Any, reference: Any) -> None:
    wire, expected = serialize_message(built), serialize_message(reference)
    assert len(wire) == len(expected)
    cls = type(reference)
    assert exact(deserialize_message(wire, cls)) == exact(deserialize_message(expected, cls))


# -- the references: every field spelled out, filled by the generic walker -----------------

def reference_transform(params: np.ndarray) -> TransformStamped:
    translation, quat = rep155.body_root_transform(params)
    return fill_message(TransformStamped(), {
        "header": header_fields(STAMP, "world"), "child_frame_id": f"body_{BODY}",
        "transform": {"translation": dict(zip("xyz", map(float, translation), strict=True)),
                      "rotation": dict(zip("xyzw", map(float, quat), strict=True))}})


def _rgba(rgb: tuple[float, float, float], alpha: float = 1.0) -> dict[str, float]:
    return dict(zip("rgba", (*rgb, alpha), strict=True))


def _xyz(p: np.ndarray) -> dict[str, float]:
    return dict(zip("xyz", map(float, p), strict=True))


def reference_markers(step: dict[str, Any], reset: bool) -> MarkerArray:
    estimate, joints = step["estimate"], step["estimate"].joints15
    common = {"header": header_fields(STAMP, "world"), "action": Marker.ADD,
              "lifetime": {"sec": 0, "nanosec": 500_000_000}}
    colours = [_rgba(outputs._LEFT_RGB if j in LEFT_JOINTS else outputs._RIGHT_RGB
                     if j in RIGHT_JOINTS else outputs._CENTRE_RGB) for j in range(15)]
    fields = [
        {**common, "ns": f"{BODY}/joints", "id": 0, "type": Marker.SPHERE_LIST,
         "scale": _xyz([outputs.JOINT_DIAMETER_M] * 3), "color": _rgba(outputs._CENTRE_RGB),
         "points": [_xyz(p) for p in joints], "colors": colours},
        {**common, "ns": f"{BODY}/bones", "id": 0, "type": Marker.LINE_LIST,
         "scale": {"x": outputs.BONE_WIDTH_M}, "color": _rgba((1.0, 1.0, 1.0)),
         "points": [_xyz(joints[i]) for bone in BONES for i in bone]},
    ]
    confidence = np.clip(np.nan_to_num(estimate.part_confidence), 0.0, 1.0)
    for k, cyl in enumerate(outputs.part_cylinders(step["pose"], step["shape"])):
        fields.append({
            **common, "ns": f"{BODY}/parts", "id": k, "type": Marker.CYLINDER,
            "pose": {"position": _xyz(cyl["centre"]),
                     "orientation": dict(zip("xyzw", map(float, cyl["quaternion"]),
                                             strict=True))},
            "scale": dict(zip("xyz", cyl["scale"], strict=True)),
            "color": _rgba(outputs._PART_RGB, 0.2 + 0.6 * float(confidence[k]))})
    if reset:
        fields.insert(0, {"header": header_fields(STAMP, "world"),
                          "action": Marker.DELETEALL})
    return fill_message(MarkerArray(), {"markers": fields})


# -- the pins ----------------------------------------------------------------------------

def test_joint_state(steps):
    for step in steps:
        params = step["estimate"].params
        reference = fill_message(JointState(), {
            "header": header_fields(STAMP, "world"), "name": rep155.joint_names(BODY),
            "position": rep155.joint_state_values(params)})
        assert_same_on_the_wire(outputs.joint_state(params, STAMP, "world", BODY), reference)
        # the node's path (BodyOutputs.publish): one kinematics pass for both messages
        values, _, _ = rep155.body_state(params)
        assert_same_on_the_wire(
            outputs.joint_state_of_values(values, STAMP, "world", BODY), reference)


def test_body_pose_and_tf(steps):
    for step in steps:
        params = step["estimate"].params
        reference = reference_transform(params)
        assert_same_on_the_wire(rep155_outputs.body_transform(params, STAMP, "world", BODY),
                                reference)
        # the node's ~/body_pose and /tf transform (BodyOutputs.publish)
        _, translation, quat = rep155.body_state(params)
        node = rep155_outputs.root_transform(translation, quat, STAMP, "world", BODY)
        assert_same_on_the_wire(node, reference)
        if rep155_outputs.HAVE_TF2_MSGS:
            assert_same_on_the_wire(rep155_outputs.tf_message([node]),
                                    rep155_outputs.TFMessage(transforms=[reference]))


@needs_hri
def test_skeleton2d(steps):
    for step in steps:
        camera, joints = step["camera"], step["estimate"].joints15
        uv, valid = camera.project(joints)
        xy = (uv + 0.5) / np.array([camera.width, camera.height], dtype=float)
        keypoints = []
        for name in rep155.SKELETON2D_JOINTS:
            if name is None:
                keypoints.append({"x": 0.0, "y": 0.0, "c": 0.0})
                continue
            j = JOINT_INDEX[name]
            x, y = np.clip(np.nan_to_num(xy[j]), 0.0, 1.0)
            inside = bool(valid[j] and 0 <= xy[j, 0] <= 1 and 0 <= xy[j, 1] <= 1)
            keypoints.append({"x": float(x), "y": float(y), "c": float(inside)})
        assert any(k["c"] == 1.0 for k in keypoints)
        reference = fill_message(rep155_outputs.Skeleton2D(), {
            "header": header_fields(STAMP, "C1_optical_frame"), "skeleton": keypoints})
        built = rep155_outputs.skeleton2d(joints, camera, STAMP, "C1_optical_frame")
        assert_same_on_the_wire(built, reference)


@needs_hri
def test_tracked_ids():
    for ids in ([BODY], []):
        reference = fill_message(rep155_outputs.IdsList(),
                                 {"header": header_fields(STAMP, "world"), "ids": ids})
        assert_same_on_the_wire(rep155_outputs.tracked_ids(ids, STAMP, "world"), reference)


def test_markers(steps):
    for step in steps:
        estimate = step["estimate"]
        for reset in (False, True):
            built = outputs.markers(estimate.joints15, step["pose"], step["shape"],
                                    estimate.part_confidence, STAMP, "world", BODY,
                                    reset=reset)
            assert len(built.markers) == 12 + reset
            assert_same_on_the_wire(built, reference_markers(step, reset))


def test_action_primitives(steps):
    for primitives in (steps[-1]["estimate"].action_primitives, {"torso": 3, "left_arm": 17}):
        reference = fill_message(DiagnosticArray(), {
            "header": header_fields(STAMP, ""),
            "status": [{"level": b"\x00", "name": "hppf_tracker: action primitives",
                        "message": f"{len(primitives)} BFV(s) matched", "hardware_id": BODY,
                        "values": [{"key": k, "value": str(v)}
                                   for k, v in sorted(primitives.items())]}]})
        built = outputs.action_primitives(primitives, STAMP, BODY)
        assert_same_on_the_wire(built, reference)


def test_joints_and_no_joints(steps):
    for step in steps:
        joints = step["estimate"].joints15
        reference = fill_message(PoseArray(),
                                 joints_to_pose_array_fields(joints, STAMP, "world"))
        assert_same_on_the_wire(outputs.joints_pose_array(joints, STAMP, "world"), reference)
    reference = fill_message(PoseArray(), {"header": header_fields(STAMP, "world")})
    assert_same_on_the_wire(outputs.no_joints(STAMP, "world"), reference)
    with pytest.raises(ValueError, match=r"expected finite \(15, 3\) joints"):
        outputs.joints_pose_array(np.full((15, 3), np.nan), STAMP, "world")
