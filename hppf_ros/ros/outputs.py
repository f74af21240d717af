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

"""Messages the tracker node publishes for one ``Estimate`` (all stamped with the image stamp).

- ``/humans/bodies/<id>/joint_states`` sensor_msgs/JointState: names and values from
  ``hppf_ros.rep155`` (REP-155 names with the ``_<id>`` suffix; angles in rad about the
  human_description URDF's axes; the root travels as the ``body_<id>`` transform).
- ``~/joints`` geometry_msgs/PoseArray: the 15 joints (``hppf_ros.joints.JOINT_NAMES``
  order, m, world frame), the shape of ``/ground_truth/joints``; empty (no poses) for a
  frame set in which nobody is tracked (searching), so every frame set is answered.
- ``~/body_pose`` geometry_msgs/TransformStamped world -> ``body_<id>``: origin at the
  pelvis (mid-hips), x forward, z up (REP-155's body root, as on ``/tf``).
- ``~/markers`` visualization_msgs/MarkerArray in the world frame, stable ``(ns, id)`` so
  viewers replace rather than pile up: ns ``<id>/joints`` id 0 SPHERE_LIST, ns
  ``<id>/bones`` id 0 LINE_LIST, ns ``<id>/parts`` ids 0..9 CYLINDER (one per body part,
  ``PART_NAMES`` order, alpha = part confidence); lifetime ``MARKER_LIFETIME_S`` so a
  track that stops fades; a new track starts with one DELETEALL marker.
- ``~/action_primitives`` diagnostic_msgs/DiagnosticArray (chosen because it is a
  standard, stamped message): one DiagnosticStatus ``hppf_tracker: action primitives``,
  ``hardware_id`` = body id, one KeyValue per BFV (key = BFV name, value = cluster id).
- ``~/overlay/<cam>`` sensor_msgs/Image rgb8: the input image with the projected model
  (part outlines, bones, joints).
- ``/diagnostics`` diagnostic_msgs/DiagnosticArray (``diagnostics``).
"""

from __future__ import annotations

import array
from collections.abc import Mapping, Sequence
from typing import Any

import cv2
import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Pose, PoseArray
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import Image, JointState
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from hppf_ros import rep155
from hppf_ros.data.messages import check_joints15, fill_message, image_fields
from hppf_ros.joints import BONES, LEFT_JOINTS, RIGHT_JOINTS
from hppf_ros.model.kinematics import BodyPose
from hppf_ros.model.shape import N_PARTS, BodyShape
from hppf_ros.ros.message_parts import colour, points, set_header, set_xyz, set_xyzw

MARKER_LIFETIME_S = 0.5
JOINT_DIAMETER_M = 0.05
BONE_WIDTH_M = 0.02
_CENTRE_RGB = (0.2, 0.4, 1.0)
_LEFT_RGB = (0.1, 0.9, 0.2)
_RIGHT_RGB = (1.0, 0.2, 0.2)
_PART_RGB = (1.0, 0.8, 0.1)


def marker_namespaces(body_id: str) -> dict[str, str]:
    """The three marker namespaces of a body."""
    return {k: f"{body_id}/{k}" for k in ("joints", "bones", "parts")}


def joint_state(params: np.ndarray, stamp_ns: int, frame_id: str, body_id: str) -> JointState:
    """The REP-155 JointState of a 24-parameter estimate (positions only).

    ``frame_id`` is the world frame, the frame of the ``root_*`` values (as ``hppf track``).
    """
    return joint_state_of_values(rep155.joint_state_values(params), stamp_ns, frame_id,
                                 body_id)


def joint_state_of_values(values: np.ndarray, stamp_ns: int, frame_id: str,
                          body_id: str) -> JointState:
    """The JointState of :func:`hppf_ros.rep155.joint_state_values`' ``(20,)`` values (rad)."""
    msg = JointState()
    set_header(msg.header, stamp_ns, frame_id)
    msg.name = rep155.joint_names(body_id)
    msg.position = array.array("d", np.ascontiguousarray(values, dtype=float).tobytes())
    return msg


def joints_pose_array(joints15: np.ndarray, stamp_ns: int, frame_id: str) -> PoseArray:
    """``~/joints``: the 15 joints as a PoseArray (m), identity orientations.

    The message of :func:`hppf_ros.data.messages.joints_to_pose_array_fields` (the bag
    tools' field dict), written by attribute.
    """
    msg = no_joints(stamp_ns, frame_id)
    poses = []
    for xyz in check_joints15(joints15).tolist():
        pose = Pose()
        set_xyz(pose.position, xyz)
        poses.append(pose)
    msg.poses = poses
    return msg


def no_joints(stamp_ns: int, frame_id: str) -> PoseArray:
    """``~/joints`` of a frame set with nobody tracked (searching): no poses."""
    msg = PoseArray()
    set_header(msg.header, stamp_ns, frame_id)
    return msg


def _joint_colour(j: int) -> tuple[float, float, float]:
    if j in LEFT_JOINTS:
        return _LEFT_RGB
    return _RIGHT_RGB if j in RIGHT_JOINTS else _CENTRE_RGB


#: The joints' point indices of the bones' LINE_LIST (two per bone).
_BONE_POINTS = [i for bone in BONES for i in bone]
_LIFETIME = divmod(int(MARKER_LIFETIME_S * 1e9), 1_000_000_000)


def _marker(stamp_ns: int, frame_id: str, ns: str, marker_id: int, kind: int,
            scale: Sequence[float], color: ColorRGBA) -> Marker:
    """An ADD marker with ``MARKER_LIFETIME_S``; its pose is the identity until set."""
    msg = Marker()
    set_header(msg.header, stamp_ns, frame_id)
    msg.ns, msg.id, msg.type, msg.action = ns, marker_id, kind, Marker.ADD
    set_xyz(msg.scale, scale)
    msg.color = color
    msg.lifetime.sec, msg.lifetime.nanosec = _LIFETIME
    return msg


def part_cylinders(pose: BodyPose, shape: BodyShape) -> list[dict[str, Any]]:
    """Centre, orientation (x, y, z, w) and scale of each part's CYLINDER (m).

    RViz's cylinder is centred with its axis along local z: the part frame's +z runs along
    the frustum, so the centre is half a length up it and the diameters are twice the mean
    semi-axes (x) and that times the part's aspect (y).
    """
    quats = Rotation.from_matrix(pose.rotations).as_quat()  # (10, 4) x y z w
    lengths = np.asarray(shape.lengths, dtype=float)
    centres = pose.origins + pose.rotations[:, :, 2] * (lengths / 2)[:, None]
    dx = 2 * np.asarray(shape.radii, dtype=float).mean(axis=1)
    scales = np.stack([dx, dx * np.asarray(shape.aspect, dtype=float), lengths], axis=1)
    return [{"centre": centres[k], "quaternion": quats[k], "scale": tuple(scales[k].tolist())}
            for k in range(N_PARTS)]


def markers(joints15: np.ndarray, pose: BodyPose, shape: BodyShape,
            part_confidence: np.ndarray, stamp_ns: int, frame_id: str, body_id: str,
            reset: bool = False) -> MarkerArray:
    """``~/markers`` of one estimate; ``reset`` prepends a DELETEALL (new track)."""
    ns = marker_namespaces(body_id)
    out = MarkerArray()
    if reset:
        clear = Marker()
        set_header(clear.header, stamp_ns, frame_id)
        clear.action = Marker.DELETEALL
        out.markers.append(clear)
    joints = np.asarray(joints15, dtype=float)
    sphere = _marker(stamp_ns, frame_id, ns["joints"], 0, Marker.SPHERE_LIST,
                     (JOINT_DIAMETER_M,) * 3, colour(_CENTRE_RGB))
    sphere.points = points(joints)
    sphere.colors = [colour(_joint_colour(j)) for j in range(len(joints))]
    bones = _marker(stamp_ns, frame_id, ns["bones"], 0, Marker.LINE_LIST,
                    (BONE_WIDTH_M, 0.0, 0.0), colour((1.0, 1.0, 1.0)))
    bones.points = points(joints[_BONE_POINTS])
    out.markers += [sphere, bones]
    confidence = np.clip(np.nan_to_num(np.asarray(part_confidence, float)), 0.0, 1.0)
    for k, cyl in enumerate(part_cylinders(pose, shape)):
        part = _marker(stamp_ns, frame_id, ns["parts"], k, Marker.CYLINDER, cyl["scale"],
                       colour(_PART_RGB, 0.2 + 0.6 * float(confidence[k])))
        set_xyz(part.pose.position, cyl["centre"].tolist())
        set_xyzw(part.pose.orientation, cyl["quaternion"].tolist())
        out.markers.append(part)
    return out


def action_primitives(primitives: Mapping[str, int], stamp_ns: int,
                      body_id: str) -> DiagnosticArray:
    """``~/action_primitives``: BFV name -> matched cluster id, one KeyValue each."""
    status = DiagnosticStatus(
        level=DiagnosticStatus.OK, name="hppf_tracker: action primitives",
        message=f"{len(primitives)} BFV(s) matched", hardware_id=body_id,
        values=[KeyValue(key=str(k), value=str(int(v))) for k, v in sorted(primitives.items())])
    msg = DiagnosticArray(status=[status])
    set_header(msg.header, stamp_ns, "")
    return msg


def diagnostics(stamp_ns: int, name: str, hardware_id: str, level: bytes, message: str,
                values: Sequence[tuple[str, str]]) -> DiagnosticArray:
    """One ``/diagnostics`` status (``level``: DiagnosticStatus.OK/WARN/ERROR/STALE)."""
    status = DiagnosticStatus(level=level, name=name, message=message,
                              hardware_id=hardware_id,
                              values=[KeyValue(key=k, value=v) for k, v in values])
    msg = DiagnosticArray(status=[status])
    set_header(msg.header, stamp_ns, "")
    return msg


def _part_outline(camera: Any, centre: np.ndarray, rotation: np.ndarray, length: float,
                  radii: np.ndarray, aspect: float, samples: int = 12) -> np.ndarray | None:
    """Convex hull (pixels, int32) of a part's two end ellipses, or None if behind."""
    a = np.linspace(0, 2 * np.pi, samples, endpoint=False)
    rings = []
    for z, r in ((0.0, radii[0]), (length, radii[1])):
        local = np.stack([r * np.cos(a), aspect * r * np.sin(a), np.full_like(a, z)], axis=1)
        rings.append(local @ rotation.T + centre)
    uv, valid = camera.project(np.concatenate(rings))
    if not valid.all():
        return None
    return cv2.convexHull(np.round(uv).astype(np.int32))


def overlay(image: np.ndarray, camera: Any, joints15: np.ndarray, pose: BodyPose,
            shape: BodyShape, stamp_ns: int, frame_id: str) -> Image:
    """``~/overlay/<cam>``: a copy of ``image`` (RGB) with the projected model drawn on."""
    canvas = np.ascontiguousarray(image.copy())
    for k in range(N_PARTS):
        hull = _part_outline(camera, pose.origins[k], pose.rotations[k],
                             float(shape.lengths[k]), shape.radii[k], float(shape.aspect[k]))
        if hull is not None:
            cv2.polylines(canvas, [hull], True, (255, 204, 26), 1, cv2.LINE_AA)
    uv, valid = camera.project(np.asarray(joints15, float))
    px = np.round(np.nan_to_num(uv)).astype(int)
    for i, j in BONES:
        if valid[i] and valid[j]:
            cv2.line(canvas, tuple(px[i]), tuple(px[j]), (255, 255, 255), 1, cv2.LINE_AA)
    for j in range(len(px)):
        if valid[j]:
            rgb = tuple(int(255 * c) for c in _joint_colour(j))
            cv2.circle(canvas, tuple(px[j]), 3, rgb, -1, cv2.LINE_AA)
    return fill_message(Image(), image_fields(canvas, stamp_ns, frame_id))
