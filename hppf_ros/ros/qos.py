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

"""QoS profiles of the tracker node and the bag player, in one place (ros-conventions.md 0, 6).

- Camera inputs: the sensor-data profile (best effort, keep last 5; the tracker node's
  readers keep 2, ``NODE_INPUT_QOS``). A best-effort reader
  matches both reliable and best-effort writers, so the node works with cameras, with
  ``ros2 bag play`` (reliable) and with ``bag_player``; users can switch it to reliable
  through ``qos_overrides.<topic>.subscription.reliability`` (QoSOverridingOptions).
- Latched data (extrinsics, initial pose): reliable, transient-local, depth 1, as tf2's
  static broadcaster, so a late joiner still gets the last value.
- Outputs: reliable, volatile, depth 10 (REP-155 consumers subscribe with system defaults).
- Replay: what rosbag2's player re-offers for a recorded topic (``bag_qos``).
- Background frames (``<cam>/background``): reliable, transient-local, deep enough for every
  frame of a recording (``BACKGROUND_QOS``), so a node started after the replay still gets
  them all.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_sensor_data,
)

#: Images and camera_info (best effort, keep last 5).
SENSOR_QOS: QoSProfile = qos_profile_sensor_data
#: The tracker node's image and camera_info subscriptions: the sensor-data profile kept
#: two deep. The node tracks only the newest complete frame set (older ones are dropped
#: in its mailbox), so a deeper reader queue holds nothing it would track; and Fast DDS
#: keeps every slot of a reader's history as a buffer of the message's size once used:
#: 5 x 0.96 MB per 656x490 camera, ~16 MB of the node's peak memory with four cameras
#: (docs/throughput.md). Two slots leave one frame interval (50 ms at 20 fps) for the
#: executor to take an image before a newer one replaces it.
NODE_INPUT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=2,
    reliability=qos_profile_sensor_data.reliability,
    durability=qos_profile_sensor_data.durability,
)


def reliable(depth: int, latched: bool) -> QoSProfile:
    """Reliable keep-last ``depth``, transient-local when ``latched`` (else volatile)."""
    durability = DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=ReliabilityPolicy.RELIABLE, durability=durability)


#: ``<cam>/extrinsics``, ``~/initial_pose`` and other latched topics.
LATCHED_QOS = reliable(1, latched=True)
#: ``/tf_static`` as tf2's listener subscribes it (transient-local, depth 100).
TF_STATIC_LISTENER_QOS = reliable(100, latched=True)
#: ``/tf`` as tf2's listener subscribes it (reliable, volatile, depth 100).
TF_LISTENER_QOS = reliable(100, latched=False)
#: ``<cam>/background``: room for every latched frame a bag carries (hppf bags carry 10).
BACKGROUND_QOS = reliable(100, latched=True)
#: Every tracker output stream.
OUTPUT_QOS = reliable(10, latched=False)
#: ``/clock`` as rclcpp's ClockQoS (best effort, depth 1).
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST, depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT, durability=DurabilityPolicy.VOLATILE,
)
#: rosbag2's fallback for a topic whose recorded publishers disagree (or recorded none).
REPLAY_DEFAULT_QOS = reliable(10, latched=False)

_RELIABILITY = {
    "reliable": ReliabilityPolicy.RELIABLE,
    "best_effort": ReliabilityPolicy.BEST_EFFORT,
}
_DURABILITY = {
    "volatile": DurabilityPolicy.VOLATILE,
    "transient_local": DurabilityPolicy.TRANSIENT_LOCAL,
}


def _policy_name(value: Any) -> str:
    """``'reliable'`` from a rosbags enum member, an int-like enum or a plain string."""
    name = getattr(value, "name", value)
    return str(name).lower()


def bag_qos(offered: Sequence[Any]) -> QoSProfile:
    """The profile rosbag2's player re-offers for a topic recorded with ``offered`` profiles.

    ``offered`` are the topic's recorded profiles (rosbags ``Qos`` objects). When all agree
    on reliability and durability (the policies that decide matching here; deadline and
    liveliness are left at their defaults, as the recording offered), that pair is
    re-offered with history keep-last 10; otherwise, or with nothing recorded, rosbag2's
    default (reliable, volatile, keep-last 10). A transient-local topic keeps its largest
    recorded depth when that is more than 10: a latched topic of N messages (the background
    frames) must hold all N for late joiners, as its recording publisher did.
    """
    pairs = {(_policy_name(q.reliability), _policy_name(q.durability)) for q in offered}
    if len(pairs) != 1:
        return REPLAY_DEFAULT_QOS
    reliability, durability = next(iter(pairs))
    if reliability not in _RELIABILITY or durability not in _DURABILITY:
        return REPLAY_DEFAULT_QOS
    depth = REPLAY_DEFAULT_QOS.depth
    if durability == "transient_local":
        depth = max([depth, *(int(getattr(q, "depth", 0) or 0) for q in offered)])
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST, depth=depth,
        reliability=_RELIABILITY[reliability], durability=_DURABILITY[durability],
    )
