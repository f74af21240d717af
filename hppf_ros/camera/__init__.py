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

"""Calibrated cameras: HumanEva ``.cal`` files, plumb_bob projection, CameraInfo and TF glue.

``Camera`` is the one camera model every layer uses; ``read_cal`` / ``write_cal`` handle the
HumanEva file boundary (mm); ``camera_info`` and ``extrinsics`` convert to and from the ROS
message fields without importing ROS.
"""

from hppf_ros.camera.cal import CalData, CalibrationError, read_cal, write_cal
from hppf_ros.camera.camera_info import camera_from_info, camera_info_fields
from hppf_ros.camera.extrinsics import (
    camera_pose_from_transform,
    camera_to_transform,
    optical_frame_id,
)
from hppf_ros.camera.model import Camera

__all__ = [
    "CalData",
    "CalibrationError",
    "Camera",
    "camera_from_info",
    "camera_info_fields",
    "camera_pose_from_transform",
    "camera_to_transform",
    "optical_frame_id",
    "read_cal",
    "write_cal",
]
