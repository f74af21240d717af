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

"""REP-155 messages beyond the joint states: the body URDF, its root on TF, ids, 2-D skeleton.

The numbers come from the ROS-free core (:mod:`hppf_ros.rep155`,
:mod:`hppf_ros.rep155_urdf`); this module only puts them into messages, so that the node
and the tests build them one way:

- ``/humans/bodies/<id>/urdf`` std_msgs/String (:func:`urdf_message`), latched;
- ``world -> body_<id>`` geometry_msgs/TransformStamped (:func:`body_transform`), the
  frame the joint states are drawn under, for ``/tf`` (:func:`tf_message`, needs
  tf2_msgs) and ``~/body_pose``;
- ``/humans/bodies/tracked`` hri_msgs/IdsList (:func:`tracked_ids`) and
  ``/humans/bodies/<id>/skeleton2d`` hri_msgs/Skeleton2D (:func:`skeleton2d`), both
  needing hri_msgs.

tf2_msgs and hri_msgs are built into the environment from their definitions
(``msgs/``); until they import, :data:`HAVE_TF2_MSGS` / :data:`HAVE_HRI_MSGS` are False and
their builders raise :class:`MissingMessagePackageError` (a caller checks the flag first; REP-155
consumers must never see another type on those topics).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import TransformStamped
from std_msgs.msg import String

from hppf_ros import rep155
from hppf_ros.camera import Camera
from hppf_ros.errors import HppfError
from hppf_ros.model.shape import BodyShape
from hppf_ros.rep155_urdf import body_urdf
from hppf_ros.ros.message_parts import set_header, set_xyz, set_xyzw

try:
    from tf2_msgs.msg import TFMessage
except ImportError:
    TFMessage = None
try:
    from hri_msgs.msg import IdsList, NormalizedPointOfInterest2D, Skeleton2D
except ImportError:
    IdsList = NormalizedPointOfInterest2D = Skeleton2D = None

#: Whether tf2_msgs / hri_msgs import in this environment.
HAVE_TF2_MSGS: bool = TFMessage is not None
HAVE_HRI_MSGS: bool = IdsList is not None


class MissingMessagePackageError(ImportError, HppfError):
    """A message package REP-155 needs (tf2_msgs, hri_msgs) is not importable here."""


def _require(available: bool, package: str) -> None:
    if not available:
        raise MissingMessagePackageError(f"{package}: the message package does not import in "
                                    f"this environment (build msgs/{package})")


def urdf_message(shape: BodyShape, body_id: str) -> String:
    """``/humans/bodies/<id>/urdf``: human_description's URDF sized from ``shape``."""
    return String(data=body_urdf(shape, body_id))


def body_transform(params: np.ndarray, stamp_ns: int, parent_frame: str,
                   body_id: str) -> TransformStamped:
    """``parent_frame -> body_<id>`` for a 24-parameter estimate (m, unit quaternion).

    ``parent_frame`` is the frame the parameters are in (the tracker's world frame).
    """
    translation, quat = rep155.body_root_transform(params)
    if translation.shape != (3,):
        raise ValueError(f"params: expected one pose (24,), got {np.shape(params)}")
    return root_transform(translation, quat, stamp_ns, parent_frame, body_id)


def root_transform(translation: np.ndarray, quat: np.ndarray, stamp_ns: int,
                   parent_frame: str, body_id: str) -> TransformStamped:
    """``parent_frame -> body_<id>`` of a root translation ``(3,)`` m and quaternion ``(4,)``.

    The quaternion is x, y, z, w, as :func:`hppf_ros.rep155.body_root_transform` returns
    it, or :func:`hppf_ros.rep155.body_state`, which gives the joint states of the same
    kinematics pass (the node publishes both every step).
    """
    msg = TransformStamped()
    set_header(msg.header, stamp_ns, parent_frame)
    msg.child_frame_id = rep155.body_frame(body_id)
    set_xyz(msg.transform.translation, translation.tolist())
    set_xyzw(msg.transform.rotation, quat.tolist())
    return msg


def tf_message(transforms: Sequence[TransformStamped]) -> Any:
    """tf2_msgs/TFMessage for ``/tf`` holding ``transforms``."""
    _require(HAVE_TF2_MSGS, "tf2_msgs")
    return TFMessage(transforms=list(transforms))


def tracked_ids(body_ids: Sequence[str], stamp_ns: int, frame_id: str = "") -> Any:
    """hri_msgs/IdsList for ``/humans/bodies/tracked`` (the bodies tracked at ``stamp_ns``)."""
    _require(HAVE_HRI_MSGS, "hri_msgs")
    for body_id in body_ids:
        rep155.check_body_id(body_id)
    msg = IdsList()
    set_header(msg.header, stamp_ns, frame_id)
    msg.ids = list(body_ids)
    return msg


def skeleton2d(joints15: np.ndarray, camera: Camera, stamp_ns: int, frame_id: str) -> Any:
    """hri_msgs/Skeleton2D of the world joints seen by ``camera`` (the reference camera).

    ``frame_id`` and ``stamp_ns`` are those of that camera's image; the 18 keypoints are
    :func:`hppf_ros.rep155.skeleton2d_keypoints`.
    """
    _require(HAVE_HRI_MSGS, "hri_msgs")
    points = []
    for x, y, c in rep155.skeleton2d_keypoints(joints15, camera).tolist():
        point = NormalizedPointOfInterest2D()
        point.x, point.y, point.c = x, y, c
        points.append(point)
    msg = Skeleton2D()
    set_header(msg.header, stamp_ns, frame_id)
    msg.skeleton = points
    return msg
