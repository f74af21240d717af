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

"""Camera pose <-> the TF transform world -> ``<cam>_optical_frame``, without importing ROS.

A TF transform (parent ``world``, child ``<cam>_optical_frame``) is the pose of the child in the
parent: it maps optical-frame coordinates into world coordinates. A ``Camera`` holds the
opposite map, ``Xc = R X + t`` (world -> optical). So the transform's rotation is ``R^T`` and
its translation the camera centre ``-R^T t``; getting this inverted is the classic bug
(ros-conventions.md 4.3). Quaternions are ROS order (x, y, z, w), as scipy's default.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from hppf_ros.camera.cal import CalibrationError
from hppf_ros.camera.model import Camera

__all__ = ["camera_pose_from_transform", "camera_to_transform", "optical_frame_id"]

#: tf2's tolerance on |q|^2 - 1 before it rejects a quaternion as denormalised.
_QUATERNION_TOL = 0.01


def optical_frame_id(camera_name: str) -> str:
    """The frame id of a camera's optical frame (z forward, x right, y down)."""
    return f"{camera_name}_optical_frame"


def camera_to_transform(camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """TF world -> optical frame of ``camera``: ``(translation_m (3,), quaternion_xyzw (4,))``.

    The pose of the camera in the world: rotation ``R^T``, translation ``-R^T t`` (the centre).
    """
    return camera.centre, Rotation.from_matrix(camera.R.T).as_quat()


def camera_pose_from_transform(
    translation_m: np.ndarray, quaternion_xyzw: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of ``camera_to_transform``: the world->camera ``(R (3, 3), t (3,) m)``.

    Quaternions off unit length by more than tf2 tolerates are rejected; others normalised.
    """
    c = np.asarray(translation_m, dtype=np.float64)
    q = np.asarray(quaternion_xyzw, dtype=np.float64)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise CalibrationError(f"transform: translation must be 3 finite numbers, got {c.tolist()}")
    if q.shape != (4,) or not np.all(np.isfinite(q)):
        raise CalibrationError(f"transform: rotation must be 4 finite numbers, got {q.tolist()}")
    n2 = float(q @ q)
    if abs(n2 - 1.0) > _QUATERNION_TOL:
        raise CalibrationError(
            f"transform: rotation quaternion (x, y, z, w) = {q.tolist()} is not normalised "
            f"(|q|^2 = {n2:.6g})"
        )
    R = Rotation.from_quat(q / np.sqrt(n2)).as_matrix().T
    return R, -R @ c
