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
