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

"""sensor_msgs/CameraInfo fields <-> ``Camera``, without importing ROS.

The ROS layer (and the bag writer/reader) fill or read real messages; this module only deals
in the field values, so it works the same on an rclpy message, a rosbags dataclass or a dict,
and the core stays ROS-free.

Binning and ROI (ros-conventions.md 4.2): ``k`` and ``d`` describe the full calibrated
``width x height`` sensor; the image that arrives is the ROI (offsets in full-resolution pixels)
binned by ``binning_x/y`` (0 means 1). ``camera_from_info`` returns the camera of *that* image.
With the 0-based pixel-centre convention a binned pixel j covers full-resolution pixels
``b j .. b j + b - 1``, whose centre is ``b j + (b - 1) / 2``, hence
``cx' = (cx - x_offset - (b - 1) / 2) / b``. (``image_geometry`` omits the ``(b - 1) / 2``,
a quarter pixel at b = 2; the exact form keeps binned projections on the binned pixels.)
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from hppf_ros.camera.cal import CalibrationError
from hppf_ros.camera.model import (
    DISTORTION_MODELS,
    EQUIDISTANT,
    PLUMB_BOB,
    RATIONAL_POLYNOMIAL,
    Camera,
)

__all__ = ["PLUMB_BOB", "camera_from_info", "camera_info_fields"]

_NO_DISTORTION_MODELS = ("", "none")
_MISSING = object()


def camera_info_fields(camera: Camera) -> dict[str, Any]:
    """CameraInfo values for ``camera``: its distortion, ``k`` with ``skew*fx``, ``p = [K|0]``.

    Keys are exactly the sensor_msgs/CameraInfo field names (header excluded: the caller sets
    stamp and ``<cam>_optical_frame``). Full frame, no binning.
    """
    K = camera.K
    P = np.zeros((3, 4))
    P[:, :3] = K
    return {
        "height": camera.height,
        "width": camera.width,
        "distortion_model": camera.distortion_model,
        "d": [float(x) for x in camera.dist],
        "k": [float(x) for x in K.ravel()],
        "r": [float(x) for x in np.eye(3).ravel()],
        "p": [float(x) for x in P.ravel()],
        "binning_x": 0,
        "binning_y": 0,
        "roi": {"x_offset": 0, "y_offset": 0, "height": 0, "width": 0, "do_rectify": False},
    }


def _get(obj: Any, field: str, where: str, default: Any = _MISSING) -> Any:
    """Field ``field`` of a dict or of a message-like object."""
    if isinstance(obj, Mapping):
        value = obj.get(field, default)
    else:
        value = getattr(obj, field, default)
    if value is _MISSING:
        raise CalibrationError(f"{where}: missing field {field!r}")
    return value


def _numbers(value: Any, field: str, where: str, sizes: tuple[int, ...]) -> np.ndarray:
    try:
        if value is None or isinstance(value, str):  # NumPy would turn None into NaN
            raise TypeError(type(value).__name__)
        arr = np.asarray(value, dtype=np.float64).ravel()
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{where}: field {field!r} is not numeric: {value!r}") from exc
    if arr.size not in sizes:
        want = " or ".join(str(s) for s in sizes)
        raise CalibrationError(f"{where}: field {field!r} must have {want} values, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise CalibrationError(f"{where}: field {field!r} has non-finite values {arr.tolist()}")
    return arr


def _count(value: Any, field: str, where: str, positive: bool) -> int:
    try:
        n = int(value)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{where}: field {field!r} is not an integer: {value!r}") from exc
    if n != value or n < 0 or (positive and n == 0):
        kind = "a positive" if positive else "a non-negative"
        raise CalibrationError(f"{where}: field {field!r} must be {kind} integer, got {value!r}")
    return n


def _distortion(info: Any, where: str) -> tuple[str, np.ndarray]:
    """The distortion model and its coefficients (``hppf_ros.camera.model.DISTORTION_MODELS``).

    No distortion ("" or "none" with zero ``d``) is plumb_bob with zeros, and
    rational_polynomial with k4 = k5 = k6 = 0 is plumb_bob exactly, so both take the
    plumb_bob path (the one bags written by this package have).
    """
    model = _get(info, "distortion_model", where)
    d = _get(info, "d", where)
    d = np.asarray([], dtype=np.float64) if d is None else d
    if model in _NO_DISTORTION_MODELS:
        coeffs = _numbers(d, "d", where, tuple(range(0, 15)))
        if np.any(coeffs != 0):
            raise CalibrationError(
                f"{where}: field 'd' is non-zero ({coeffs.tolist()}) but distortion_model "
                f"is {model!r}; expected one of {', '.join(DISTORTION_MODELS)}"
            )
        return PLUMB_BOB, np.zeros(5)
    if model not in DISTORTION_MODELS:
        raise CalibrationError(
            f"{where}: field 'distortion_model' is {model!r}; supported: "
            f"{', '.join(DISTORTION_MODELS)} (or none)"
        )
    coeffs = _numbers(d, "d", where, (DISTORTION_MODELS[model],))
    if model == RATIONAL_POLYNOMIAL and not np.any(coeffs[5:]):
        return PLUMB_BOB, coeffs[:5]
    if model == EQUIDISTANT and not np.any(coeffs):
        return PLUMB_BOB, np.zeros(5)
    return model, coeffs


def camera_from_info(info: Any, name: str, R: np.ndarray, t: np.ndarray) -> Camera:
    """The camera of the image a CameraInfo describes (binning and ROI applied).

    ``info`` is a dict as ``camera_info_fields`` returns or any object with the CameraInfo
    attributes (rclpy message, rosbags dataclass); ``d``/``k`` may be lists, ``array('d')`` or
    NumPy arrays. ``R`` (3, 3) and ``t`` (3,) metres are the world->camera pose
    (``Xc = R X + t``), e.g. from ``extrinsics.camera_pose_from_transform``.
    Raises ``CalibrationError`` naming the offending field.
    """
    where = f"CameraInfo of camera {name!r}"
    width = _count(_get(info, "width", where), "width", where, positive=True)
    height = _count(_get(info, "height", where), "height", where, positive=True)
    k = _numbers(_get(info, "k", where), "k", where, (9,))
    if k[0] == 0:
        raise CalibrationError(f"{where}: uncalibrated camera (field 'k' has K[0] == 0)")
    if k[3] != 0 or k[6] != 0 or k[7] != 0 or k[8] != 1:
        raise CalibrationError(
            f"{where}: field 'k' is not an intrinsic matrix [[fx, s, cx], [0, fy, cy], [0, 0, 1]]: "
            f"{k.tolist()}"
        )
    model, dist = _distortion(info, where)
    for field, sizes in (("r", (0, 9)), ("p", (0, 12))):
        value = _get(info, field, where, None)
        if value is not None:
            _numbers(value, field, where, sizes)
    bx = _count(_get(info, "binning_x", where, 0), "binning_x", where, positive=False) or 1
    by = _count(_get(info, "binning_y", where, 0), "binning_y", where, positive=False) or 1
    roi = _get(info, "roi", where, None)
    box = [0, 0, 0, 0]
    if roi is not None:
        box = [
            _count(_get(roi, f, where + " roi"), "roi." + f, where, positive=False)
            for f in ("x_offset", "y_offset", "width", "height")
        ]
    x_off, y_off, roi_w, roi_h = box
    if box == [0, 0, 0, 0]:
        roi_w, roi_h = width, height
    if roi_w == 0 or roi_h == 0 or x_off + roi_w > width or y_off + roi_h > height:
        raise CalibrationError(
            f"{where}: field 'roi' (x_offset={x_off}, y_offset={y_off}, width={roi_w}, "
            f"height={roi_h}) is empty or outside the {width}x{height} calibrated frame"
        )
    if roi_w < bx or roi_h < by:
        raise CalibrationError(
            f"{where}: field 'binning_x/y' ({bx}, {by}) larger than the {roi_w}x{roi_h} image"
        )
    fx, fy = float(k[0]), float(k[4])
    return Camera(
        name=name, width=roi_w // bx, height=roi_h // by,
        fx=fx / bx, fy=fy / by,
        cx=(float(k[2]) - x_off - (bx - 1) / 2.0) / bx,
        cy=(float(k[5]) - y_off - (by - 1) / 2.0) / by,
        skew=float(k[1]) / fx, dist=dist, R=R, t=t, distortion_model=model,
    )
