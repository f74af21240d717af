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

"""Topic names, frame names, QoS and time base shared by the bag writer, reader and player.

Per camera ``<cam>``: ``/<cam>/image_raw`` (sensor_msgs/Image, rgb8) and its sibling
``/<cam>/camera_info`` (plumb_bob), both with ``header.frame_id = <cam>_optical_frame``.
Extrinsics live once in ``/tf_static`` (world -> ``<cam>_optical_frame``), ground truth in
``/ground_truth/joints``. Names are absolute in bags; the node remaps as it likes.

``/<cam>/background`` (sensor_msgs/Image, rgb8, ``frame_id`` ``<cam>_optical_frame``): the
camera's empty-room frames, for HumanEva's Gaussian background model. All of a camera's
frames carry one stamp and bag time, 1 ms before the first frame set, and the topic is
recorded reliable + transient-local with depth = the number of frames, so a replay
re-offers them latched and a tracker that joins late still receives every one (without
them it would fall back to the adaptive model, blind for its warm-up frames). How many
frames each camera got is in ``custom_data`` ``background_frames`` (JSON ``{cam: n}``).
"""

from __future__ import annotations

from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)

from hppf_ros.camera.extrinsics import optical_frame_id
from hppf_ros.data.humaneva.sync import VIDEO_RATE_HZ, video_stamp_ns

WORLD_FRAME = "world"
TF_STATIC = "/tf_static"
GROUND_TRUTH_JOINTS = "/ground_truth/joints"

IMAGE_TYPE = "sensor_msgs/msg/Image"
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
TF_MESSAGE_TYPE = "tf2_msgs/msg/TFMessage"
POSE_ARRAY_TYPE = "geometry_msgs/msg/PoseArray"

_OPTICAL_SUFFIX = optical_frame_id("")
_IMAGE_SUFFIX = "/image_raw"
_INFO_SUFFIX = "/camera_info"
_BACKGROUND_SUFFIX = "/background"
#: Background frames are stamped (and bag-timed) this long before the first frame set.
BACKGROUND_LEAD_NS = 1_000_000

#: Time base of HumanEva bags: frame ``F`` (60 Hz synchronised id) is stamped
#: ``HUMANEVA_EPOCH_NS + round((F - 1) * 1e9 / 60)``. The base is 1e9 s (2001-09-09) and not 0,
#: because ROS treats a zero stamp as "unset" (tf2 reads it as "latest", sim time as "no
#: clock yet"); a round number keeps ``(stamp - base)`` readable as seconds into the take.
HUMANEVA_EPOCH_NS = 1_000_000_000 * 1_000_000_000
HUMANEVA_FRAME_RATE_HZ = VIDEO_RATE_HZ


def image_topic(camera: str) -> str:
    """``/<camera>/image_raw``."""
    return f"/{camera}{_IMAGE_SUFFIX}"


def camera_info_topic(camera: str) -> str:
    """``/<camera>/camera_info``."""
    return f"/{camera}{_INFO_SUFFIX}"


def background_topic(camera: str) -> str:
    """``/<camera>/background``."""
    return f"/{camera}{_BACKGROUND_SUFFIX}"


def _camera_of(topic: str, suffix: str) -> str | None:
    if topic.startswith("/") and topic.endswith(suffix) and topic.count("/") == 2:
        return topic[1 : -len(suffix)]
    return None


def camera_of_image_topic(topic: str) -> str | None:
    """The camera name of an ``/<cam>/image_raw`` topic, or None for any other topic."""
    return _camera_of(topic, _IMAGE_SUFFIX)


def camera_of_background_topic(topic: str) -> str | None:
    """The camera name of an ``/<cam>/background`` topic, or None for any other topic."""
    return _camera_of(topic, _BACKGROUND_SUFFIX)


#: ``<camera>_optical_frame`` (REP-103: z forward, x right, y down); the camera module's name.
optical_frame = optical_frame_id


def camera_of_frame(frame_id: str) -> str | None:
    """The camera name of a ``<cam>_optical_frame`` frame id, or None."""
    if frame_id.endswith(_OPTICAL_SUFFIX) and len(frame_id) > len(_OPTICAL_SUFFIX):
        return frame_id[: -len(_OPTICAL_SUFFIX)]
    return None


def frame_stamp_ns(frame: int, epoch_ns: int = HUMANEVA_EPOCH_NS,
                   rate_hz: int = HUMANEVA_FRAME_RATE_HZ) -> int:
    """Integer-ns stamp of synchronised frame ``frame`` (1-based): epoch + (F-1)/rate s.

    The offset from the epoch is the HumanEva reader's replay stamp (``video_stamp_ns``),
    so a bag's ``stamp - epoch`` equals ``HumanEvaSequence.frame_set(F).stamp_ns``.
    """
    return epoch_ns + int(video_stamp_ns(int(frame), rate_hz))


def stamp_frame(stamp_ns: int, epoch_ns: int = HUMANEVA_EPOCH_NS,
                rate_hz: int = HUMANEVA_FRAME_RATE_HZ) -> int:
    """Inverse of ``frame_stamp_ns``: the frame number nearest to ``stamp_ns``."""
    return 1 + round((stamp_ns - epoch_ns) * rate_hz / 1e9)


# 0 s is rmw's "default" duration (= infinite deadline/lifespan/lease), what rclpy offers.
_DEFAULT_TIME = QosTime(sec=0, nsec=0)


def _qos(depth: int, reliability: QosReliability, durability: QosDurability) -> Qos:
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=depth,
        reliability=reliability,
        durability=durability,
        deadline=_DEFAULT_TIME,
        lifespan=_DEFAULT_TIME,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=_DEFAULT_TIME,
        avoid_ros_namespace_conventions=False,
    )


#: ``/tf_static``: what tf2's StaticTransformBroadcaster offers (latched), so ``ros2 bag play``
#: re-offers it transient-local and late joiners still get the extrinsics.
TF_STATIC_QOS = _qos(1, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL)
#: Images, camera_info and ground truth: rosbag2's playback default (reliable, volatile,
#: keep-last 10); the tracker subscribes best-effort, which matches a reliable publisher.
STREAM_QOS = _qos(10, QosReliability.RELIABLE, QosDurability.VOLATILE)


def background_qos(frames: int) -> Qos:
    """``/<cam>/background`` of ``frames`` frames: reliable, transient-local, depth ``frames``.

    Latched with room for every frame, so a replay keeps them all for late joiners.
    """
    if frames < 1:
        raise ValueError(f"background QoS: need at least 1 frame, got {frames}")
    return _qos(frames, QosReliability.RELIABLE, QosDurability.TRANSIENT_LOCAL)
