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

"""The tracker node's REP-155 publishers, whose per-body topics live as long as the body.

REP-155 consumers (libhri/pyhri, hri_rviz, robot_state_publisher) find a body by its id on
``/humans/bodies/tracked`` and read its topics under ``/humans/bodies/<id>/``; a body that
is gone must disappear from the list and its topics must stop being offered, or a consumer
keeps drawing a stale person. So the per-body publishers (``urdf``, latched and published
once from the body's shape; ``joint_states``; ``skeleton2d``) are created for a new id and
destroyed when the id leaves: a new id (after a loss or a restart), or nobody tracked
(searching, lost). The shared ones (``/tf`` ``world -> body_<id>``,
``/humans/bodies/tracked``) live as long as the node. The topics whose message package
does not import here (tf2_msgs, hri_msgs) are left out; :attr:`BodyOutputs.disabled` says
which, for the node's one start-up line.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import TransformStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from hppf_ros import rep155
from hppf_ros.camera import Camera
from hppf_ros.model.shape import BodyShape
from hppf_ros.ros import outputs, qos, rep155_outputs

TRACKED_TOPIC = "/humans/bodies/tracked"
#: The per-body topics' QoS: the URDF latched (a late robot_state_publisher still gets it).
URDF_QOS = qos.LATCHED_QOS
#: ``/tf`` as tf2_ros's TransformBroadcaster offers it (reliable, volatile, depth 100).
TF_QOS = qos.TF_LISTENER_QOS


def skeleton2d_topic(body_id: str) -> str:
    """``/humans/bodies/<id>/skeleton2d``."""
    rep155.check_body_id(body_id)
    return f"/humans/bodies/{body_id}/skeleton2d"


class BodyOutputs:
    """The REP-155 publishers of one node: per-body topics for the current id, plus /tf, ids.

    ``node`` creates and destroys the publishers; ``world_frame`` is the parent of
    ``body_<id>`` (the frame the estimates are in). Not thread-safe: one caller (the node's
    worker) publishes.
    """

    def __init__(self, node: Any, world_frame: str) -> None:
        self._node = node
        self._world = world_frame
        self.body_id: str | None = None
        self._per_body: dict[str, Any] = {}
        self.tf_pub = (node.create_publisher(rep155_outputs.TFMessage, "/tf", TF_QOS)
                       if rep155_outputs.HAVE_TF2_MSGS else None)
        self.tracked_pub = (node.create_publisher(rep155_outputs.IdsList, TRACKED_TOPIC,
                                                  qos.OUTPUT_QOS)
                            if rep155_outputs.HAVE_HRI_MSGS else None)

    @property
    def disabled(self) -> list[str]:
        """The REP-155 outputs left out, each with the message package it lacks."""
        out = []
        if not rep155_outputs.HAVE_TF2_MSGS:
            out.append("/tf body_<id> (tf2_msgs)")
        if not rep155_outputs.HAVE_HRI_MSGS:
            out += [f"{TRACKED_TOPIC} (hri_msgs)", "/humans/bodies/<id>/skeleton2d (hri_msgs)"]
        return out

    def _start_body(self, body_id: str, shape: BodyShape) -> None:
        """Publishers of a new body id, its URDF sent once (latched)."""
        self._end_body()
        node = self._node
        pubs = {
            "urdf": node.create_publisher(String, rep155.urdf_topic(body_id), URDF_QOS),
            "joint_states": node.create_publisher(
                JointState, rep155.joint_states_topic(body_id), qos.OUTPUT_QOS),
        }
        if rep155_outputs.HAVE_HRI_MSGS:
            pubs["skeleton2d"] = node.create_publisher(
                rep155_outputs.Skeleton2D, skeleton2d_topic(body_id), qos.OUTPUT_QOS)
        pubs["urdf"].publish(rep155_outputs.urdf_message(shape, body_id))
        self._per_body, self.body_id = pubs, body_id

    def _end_body(self) -> None:
        for pub in self._per_body.values():
            self._node.destroy_publisher(pub)
        self._per_body, self.body_id = {}, None

    def publish(self, body_id: str, params: np.ndarray, joints15: np.ndarray,
                shape: BodyShape, stamp_ns: int, tracked: bool,
                reference: tuple[Camera, int, str] | None) -> TransformStamped:
        """One estimate of ``body_id``: joint states, ``/tf``, the ids, the 2-D skeleton.

        ``params`` (24,) and ``joints15`` (15, 3) m are in the world frame, ``stamp_ns`` the
        frame set's stamp. ``tracked``: whether the body counts as tracked (not while its
        estimate is flagged lost). ``reference``: the skeleton2d camera with its image's
        stamp [ns] and frame id, or None when that camera is not in this frame set.
        Returns the ``world -> body_<id>`` transform (what ``/tf`` carried, built also
        without tf2_msgs), for the node's ``~/body_pose``: the joint states and it come
        from one kinematics pass (:func:`hppf_ros.rep155.body_state`).
        """
        if body_id != self.body_id:
            self._start_body(body_id, shape)
        values, translation, quat = rep155.body_state(params)
        self._per_body["joint_states"].publish(
            outputs.joint_state_of_values(values, stamp_ns, self._world, body_id))
        transform = rep155_outputs.root_transform(translation, quat, stamp_ns, self._world,
                                                  body_id)
        if self.tf_pub is not None:
            self.tf_pub.publish(rep155_outputs.tf_message([transform]))
        if "skeleton2d" in self._per_body and reference is not None:
            camera, image_stamp, frame_id = reference
            self._per_body["skeleton2d"].publish(
                rep155_outputs.skeleton2d(joints15, camera, image_stamp, frame_id))
        self._publish_ids([body_id] if tracked else [], stamp_ns)
        return transform

    def nobody(self, stamp_ns: int) -> None:
        """No body in this frame set (searching): retire the last id's topics, list none."""
        self._end_body()
        self._publish_ids([], stamp_ns)

    def _publish_ids(self, ids: list[str], stamp_ns: int) -> None:
        if self.tracked_pub is not None:
            self.tracked_pub.publish(rep155_outputs.tracked_ids(ids, stamp_ns, self._world))
