"""Calibrated cameras: HumanEva ``.cal`` files, plumb_bob projection, CameraInfo and TF glue.

``Camera`` is the one camera model every layer uses; ``read_cal`` / ``write_cal`` handle the
HumanEva file boundary (mm); ``camera_info`` and ``extrinsics`` convert to and from the ROS
message fields without importing ROS.
"""

from hppf_ros.camera.cal import CalData, CalibrationError, read_cal, write_cal
from hppf_ros.camera.model import Camera

__all__ = ["CalData", "CalibrationError", "Camera", "read_cal", "write_cal"]
