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

"""Direct writes of the parts every per-step output message shares (header, points, colours).

The node builds a dozen messages per frame set; the generic field-dict walker
(:func:`hppf_ros.data.messages.fill_message`, kept for the bag tools and the rare messages)
checks every field's type on the way, which cost more than the numbers themselves. These
writers set the same fields to the same values by attribute, so a message built with them
serializes to the same bytes as one filled from the field dicts of
:mod:`hppf_ros.data.messages` (pinned by ``test/test_ros_output_bytes.py``).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from geometry_msgs.msg import Point
from std_msgs.msg import ColorRGBA


def set_header(header: Any, stamp_ns: int, frame_id: str) -> None:
    """Write a ``std_msgs/Header`` in place: stamp from integer ns (nanosec >= 0), frame."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    header.stamp.sec = sec
    header.stamp.nanosec = nanosec
    header.frame_id = frame_id


def set_xyz(vector: Any, xyz: Sequence[float]) -> None:
    """Write ``x, y, z`` (a Point or Vector3) from three Python floats."""
    vector.x, vector.y, vector.z = xyz


def set_xyzw(quaternion: Any, xyzw: Sequence[float]) -> None:
    """Write a Quaternion's ``x, y, z, w`` from four Python floats."""
    quaternion.x, quaternion.y, quaternion.z, quaternion.w = xyzw


def points(xyz: np.ndarray) -> list[Point]:
    """``geometry_msgs/Point`` messages of ``(N, 3)`` coordinates (m)."""
    out = []
    for row in np.asarray(xyz, dtype=float).tolist():
        p = Point()
        p.x, p.y, p.z = row
        out.append(p)
    return out


def colour(rgb: Sequence[float], alpha: float = 1.0) -> ColorRGBA:
    """A ``std_msgs/ColorRGBA`` of an RGB triple in [0, 1] and an alpha."""
    c = ColorRGBA()
    c.r, c.g, c.b, c.a = float(rgb[0]), float(rgb[1]), float(rgb[2]), float(alpha)
    return c
