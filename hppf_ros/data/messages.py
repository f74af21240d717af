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

"""Message <-> numpy conversions shared by the bag tools (rosbags) and the ROS node (rclpy).

Readers are duck-typed: they only read attributes, so a rosbags typestore dataclass and an
rclpy message convert alike. Writers return nested dicts of plain fields ("field dicts":
sub-messages as dicts, sequences of sub-messages as lists of dicts, numeric arrays as numpy
arrays); ``hppf_ros.data.bag.codec.build`` turns one into a rosbags message and
``fill_message`` fills an rclpy message with it. Nothing here imports rclpy.

Every malformed input raises ``MessageError`` naming the topic and the field, because a
wrong encoding or a truncated buffer is otherwise only seen as a garbled image much later.
"""

from __future__ import annotations

import array
import dataclasses
import importlib
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from hppf_ros.camera.camera_info import camera_from_info, camera_info_fields
from hppf_ros.camera.extrinsics import camera_pose_from_transform, camera_to_transform
from hppf_ros.errors import HppfError
from hppf_ros.joints import JOINT_NAMES, N_JOINTS
from hppf_ros.limits import image_size_problem

if TYPE_CHECKING:
    from hppf_ros.camera import Camera


class MessageError(ValueError, HppfError):
    """A message field is malformed; ``topic`` and ``field`` say where."""

    def __init__(self, topic: str, field: str, problem: str) -> None:
        super().__init__(f"{topic}: field {field!r}: {problem}")
        self.topic = topic
        self.field = field


# ---------------------------------------------------------------------------- time, header

def stamp_fields(stamp_ns: int) -> dict[str, int]:
    """``builtin_interfaces/Time`` fields of an integer-ns stamp (sec, nanosec >= 0)."""
    sec, nanosec = divmod(int(stamp_ns), 1_000_000_000)
    return {"sec": sec, "nanosec": nanosec}


def stamp_to_ns(stamp: Any) -> int:
    """Integer ns of a ``builtin_interfaces/Time`` (exact; no float round trip)."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def header_fields(stamp_ns: int, frame_id: str) -> dict[str, Any]:
    """``std_msgs/Header`` fields."""
    return {"stamp": stamp_fields(stamp_ns), "frame_id": frame_id}


def header_stamp_ns(msg: Any) -> int:
    """Integer-ns header stamp of any stamped message."""
    return stamp_to_ns(msg.header.stamp)


# ------------------------------------------------------------------------------- images

def _pick(rgb_index: tuple[int, int, int]) -> Callable[[np.ndarray], np.ndarray]:
    """Channels ``rgb_index`` of ``(H, W, C)`` pixels as a fresh RGB array (mono replicated)."""
    if rgb_index == (0, 1, 2):
        return lambda px: np.array(px[:, :, :3])  # a writable copy that outlives the buffer
    return lambda px: np.ascontiguousarray(px[:, :, list(rgb_index)])


def _cv2_code(code_name: str) -> Callable[[np.ndarray], np.ndarray]:
    """``cv2.cvtColor`` with ``cv2.<code_name>`` (OpenCV imported on first use)."""
    def convert(px: np.ndarray) -> np.ndarray:
        import cv2

        src = px[:, :, 0] if px.shape[2] == 1 else px
        return cv2.cvtColor(np.ascontiguousarray(src), getattr(cv2, code_name))
    return convert


def scale_16_to_8(values: np.ndarray) -> np.ndarray:
    """16-bit values to 8 bits over the full range: ``round(v * 255 / 65535)`` = ``(v+128)//257``.

    The full 0..65535 range maps to 0..255, as cv_bridge's 16 -> 8 bit conversion does
    (``convertTo(CV_8U, 255 / 65535)``): a 12-bit camera stored in 16 bits comes out dark,
    but nothing saturates, whatever the sensor's bit depth.
    """
    return ((values.astype(np.uint32) + 128) // 257).astype(np.uint8)


@dataclasses.dataclass(frozen=True)
class _Encoding:
    """How one ``sensor_msgs/Image`` encoding becomes ``(H, W, 3)`` uint8 RGB.

    ``channels`` values of ``depth`` bytes per pixel (yuv422: 2 bytes shared per pixel);
    ``convert`` maps the ``(H, W, channels)`` uint8 / uint16 pixels to RGB uint8;
    ``even_width`` / ``even_height``: the size must be even (a Bayer mosaic's 2 x 2 cells,
    yuv422's pixel pairs sharing U and V).
    """

    channels: int
    convert: Callable[[np.ndarray], np.ndarray]
    depth: int = 1
    even_width: bool = False
    even_height: bool = False


def _sixteen(rgb_index: tuple[int, int, int]) -> Callable[[np.ndarray], np.ndarray]:
    pick = _pick(rgb_index)
    return lambda px: pick(scale_16_to_8(px))


# ROS image_encodings names; OpenCV names a Bayer pattern by its second row's 2nd/3rd
# pixels, hence bayer_rggb8 -> BayerBG (cv_bridge's table). ROS yuv422 is UYVY.
_ENCODINGS: dict[str, _Encoding] = {
    "rgb8": _Encoding(3, _pick((0, 1, 2))),
    "bgr8": _Encoding(3, _pick((2, 1, 0))),
    "rgba8": _Encoding(4, _pick((0, 1, 2))),
    "bgra8": _Encoding(4, _pick((2, 1, 0))),
    "mono8": _Encoding(1, _pick((0, 0, 0))),
    "8UC1": _Encoding(1, _pick((0, 0, 0))),
    "8UC3": _Encoding(3, _pick((2, 1, 0))),  # OpenCV's default channel order is BGR
    "bayer_rggb8": _Encoding(1, _cv2_code("COLOR_BayerBG2RGB"), even_width=True, even_height=True),
    "bayer_bggr8": _Encoding(1, _cv2_code("COLOR_BayerRG2RGB"), even_width=True, even_height=True),
    "bayer_gbrg8": _Encoding(1, _cv2_code("COLOR_BayerGR2RGB"), even_width=True, even_height=True),
    "bayer_grbg8": _Encoding(1, _cv2_code("COLOR_BayerGB2RGB"), even_width=True, even_height=True),
    "yuv422": _Encoding(2, _cv2_code("COLOR_YUV2RGB_UYVY"), even_width=True),
    "uyvy": _Encoding(2, _cv2_code("COLOR_YUV2RGB_UYVY"), even_width=True),
    "yuv422_yuy2": _Encoding(2, _cv2_code("COLOR_YUV2RGB_YUYV"), even_width=True),
    "yuyv": _Encoding(2, _cv2_code("COLOR_YUV2RGB_YUYV"), even_width=True),
    "mono16": _Encoding(1, _sixteen((0, 0, 0)), depth=2),
    "16UC1": _Encoding(1, _sixteen((0, 0, 0)), depth=2),
    "rgb16": _Encoding(3, _sixteen((0, 1, 2)), depth=2),
    "bgr16": _Encoding(3, _sixteen((2, 1, 0)), depth=2),
    "rgba16": _Encoding(4, _sixteen((0, 1, 2)), depth=2),
    "bgra16": _Encoding(4, _sixteen((2, 1, 0)), depth=2),
}

#: The encodings ``image_to_array`` accepts.
IMAGE_ENCODINGS = tuple(_ENCODINGS)


def _as_bytes(data: Any, topic: str, field: str) -> np.ndarray:
    """A flat uint8 view of a ``uint8[]`` field: numpy, bytes, array('B') or a list."""
    if isinstance(data, np.ndarray):
        if data.dtype != np.uint8:
            raise MessageError(topic, field, f"expected uint8 data, got dtype {data.dtype}")
        return data.reshape(-1)
    if isinstance(data, bytes | bytearray | memoryview | array.array):
        return np.frombuffer(data, dtype=np.uint8)
    try:
        return np.asarray(data, dtype=np.uint8).reshape(-1)
    except (TypeError, ValueError) as err:
        raise MessageError(topic, field, f"not a byte sequence ({err})") from None


def image_to_array(msg: Any, topic: str) -> np.ndarray:
    """``(H, W, 3)`` uint8 RGB copy of a sensor_msgs/Image.

    Accepts rgb8, bgr8, rgba8, bgra8, mono8 (and 8UC1/8UC3 as mono/BGR); the four 8-bit
    Bayer mosaics (demosaiced by OpenCV, bilinear); yuv422 / uyvy and yuv422_yuy2 / yuyv
    (OpenCV's YUV -> RGB); mono16, rgb16, bgr16, rgba16, bgra16 (and 16UC1), byte order from
    ``is_bigendian``, scaled to 8 bits by :func:`scale_16_to_8`. Up to the size bounds of
    ``hppf_ros.limits`` (checked on the header fields first). Rows may be padded
    (``step >= width * bytes per pixel``); ``data`` must hold exactly ``step * height``
    bytes, as the message definition requires.
    """
    height, width, step = int(msg.height), int(msg.width), int(msg.step)
    encoding = str(msg.encoding)
    if encoding not in _ENCODINGS:
        raise MessageError(topic, "encoding",
                           f"unsupported encoding {encoding!r} (expected one of "
                           f"{', '.join(_ENCODINGS)})")
    if height <= 0:
        raise MessageError(topic, "height", f"expected > 0, got {height}")
    if width <= 0:
        raise MessageError(topic, "width", f"expected > 0, got {width}")
    too_big = image_size_problem(width, height)
    if too_big is not None:  # before any array of that size exists
        raise MessageError(topic, *too_big)
    spec = _ENCODINGS[encoding]
    for field, size, even in (("width", width, spec.even_width),
                              ("height", height, spec.even_height)):
        if even and size % 2:
            raise MessageError(topic, field, f"{size} is odd; {encoding} needs an even {field}")
    row_bytes = width * spec.channels * spec.depth
    if step < row_bytes:
        raise MessageError(topic, "step",
                           f"{step} bytes is too small for {width} px x {spec.channels} "
                           f"channel(s) of {encoding} (expected >= {row_bytes})")
    data = _as_bytes(msg.data, topic, "data")
    if data.size != step * height:
        raise MessageError(topic, "data",
                           f"has {data.size} bytes, expected step * height = {step} * {height} "
                           f"= {step * height}")
    rows = data.reshape(height, step)[:, :row_bytes]
    if spec.depth == 2:
        order = ">" if int(getattr(msg, "is_bigendian", 0)) else "<"
        rows = np.ascontiguousarray(rows).view(f"{order}u2")
    return spec.convert(rows.reshape(height, width, spec.channels))


def array_to_image_fields(rgb: np.ndarray) -> dict[str, Any]:
    """Image fields (no header) of an ``(H, W, 3)`` uint8 RGB array: rgb8, unpadded rows."""
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"expected an (H, W, 3) uint8 RGB image, got {rgb.shape} {rgb.dtype}")
    height, width, _ = rgb.shape
    return {
        "height": height,
        "width": width,
        "encoding": "rgb8",
        "is_bigendian": 0,
        "step": width * 3,
        "data": np.ascontiguousarray(rgb).reshape(-1),
    }


def image_fields(rgb: np.ndarray, stamp_ns: int, frame_id: str) -> dict[str, Any]:
    """Full sensor_msgs/Image fields, header included."""
    return {"header": header_fields(stamp_ns, frame_id), **array_to_image_fields(rgb)}


# --------------------------------------------------------------------------- camera info

def camera_info_message_fields(camera: Camera, stamp_ns: int, frame_id: str) -> dict[str, Any]:
    """Full sensor_msgs/CameraInfo fields (the camera's distortion model), header included."""
    return {"header": header_fields(stamp_ns, frame_id), **camera_info_fields(camera)}


def camera_from_info_message(msg: Any, topic: str, name: str, R: np.ndarray,
                             t: np.ndarray) -> Camera:
    """A ``Camera`` from a CameraInfo message plus extrinsics (world->camera ``R``, ``t`` m).

    Errors of the camera module (which name the field) are re-raised as ``MessageError``
    naming the topic as well.
    """
    try:
        return camera_from_info(msg, name, R, t)
    except (ValueError, TypeError, AttributeError) as err:
        # The camera module's message names the offending CameraInfo field.
        raise MessageError(topic, "camera_info", str(err)) from err


# ----------------------------------------------------------------------------- transforms

def transform_fields(camera: Camera, stamp_ns: int, parent: str,
                     child: str) -> dict[str, Any]:
    """geometry_msgs/TransformStamped fields ``parent -> child`` for a camera's extrinsics.

    The transform is the pose of the camera's optical frame in the world (x_world = R^T
    (x_cam - t)), i.e. what tf2 calls world -> ``<cam>_optical_frame``; metres.
    """
    translation, quaternion = camera_to_transform(camera)
    tx, ty, tz = (float(v) for v in translation)
    qx, qy, qz, qw = (float(v) for v in quaternion)
    return {
        "header": header_fields(stamp_ns, parent),
        "child_frame_id": child,
        "transform": {
            "translation": {"x": tx, "y": ty, "z": tz},
            "rotation": {"x": qx, "y": qy, "z": qz, "w": qw},
        },
    }


def transform_to_extrinsics(msg: Any, topic: str) -> tuple[np.ndarray, np.ndarray]:
    """World->camera ``(R (3,3), t (3,) m)`` from a TransformStamped world -> optical frame."""
    tr, rot = msg.transform.translation, msg.transform.rotation
    try:
        return camera_pose_from_transform(np.array([tr.x, tr.y, tr.z], dtype=float),
                                          np.array([rot.x, rot.y, rot.z, rot.w], dtype=float))
    except ValueError as err:  # the camera module says which part (translation, rotation)
        raise MessageError(topic, "transform", str(err)) from err


# -------------------------------------------------------------------------------- joints

def check_joints15(joints15: np.ndarray) -> np.ndarray:
    """``joints15`` as a float array, if it is 15 finite joints ``(15, 3)`` (m)."""
    joints15 = np.asarray(joints15, dtype=float)
    if joints15.shape != (N_JOINTS, 3) or not np.all(np.isfinite(joints15)):
        raise ValueError(f"expected finite ({N_JOINTS}, 3) joints, got shape {joints15.shape}")
    return joints15


def joints_to_pose_array_fields(joints15: np.ndarray, stamp_ns: int,
                                frame_id: str) -> dict[str, Any]:
    """geometry_msgs/PoseArray fields of 15 joints (metres), identity orientations.

    Pose ``i`` is joint ``hppf_ros.joints.JOINT_NAMES[i]``: pelvis, thorax, left shoulder,
    elbow, wrist, right shoulder, elbow, wrist, left hip, knee, ankle, right hip, knee, ankle,
    head.
    """
    joints15 = check_joints15(joints15)
    poses = [
        {
            "position": {"x": float(x), "y": float(y), "z": float(z)},
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
        }
        for x, y, z in joints15
    ]
    return {"header": header_fields(stamp_ns, frame_id), "poses": poses}


def pose_array_to_joints(msg: Any, topic: str) -> np.ndarray:
    """``(15, 3)`` joint positions (metres) from a PoseArray in ``JOINT_NAMES`` order."""
    poses = list(msg.poses)
    if len(poses) != N_JOINTS:
        raise MessageError(topic, "poses",
                           f"expected {N_JOINTS} poses ({', '.join(JOINT_NAMES)}), "
                           f"got {len(poses)}")
    joints = np.array([[p.position.x, p.position.y, p.position.z] for p in poses], dtype=float)
    if not np.all(np.isfinite(joints)):
        bad = int(np.flatnonzero(~np.isfinite(joints).all(axis=1))[0])
        raise MessageError(topic, f"poses[{bad}].position",
                           f"not finite ({JOINT_NAMES[bad]}): {joints[bad]}")
    return joints


# ------------------------------------------------------------------- rclpy-style filling

def fill_message(msg: Any, fields: Mapping[str, Any]) -> Any:
    """Fill a default-constructed message object (rclpy style) from a field dict; returns it.

    Sub-message dicts fill the existing sub-message; lists of dicts become element messages
    of the type named by ``msg.get_fields_and_field_types()``; numpy arrays go into rclpy's
    ``array.array`` / fixed ``numpy`` fields as one buffer copy (rclpy's setter would check a
    megabyte image element by element otherwise).
    """
    for name, value in fields.items():
        current = getattr(msg, name)
        if isinstance(value, Mapping):
            fill_message(current, value)
            continue
        if isinstance(value, list) and value and isinstance(value[0], Mapping):
            element = _element_class(msg, name)
            value = [fill_message(element(), v) for v in value]
        elif isinstance(current, array.array):
            value = array.array(current.typecode,
                                np.ascontiguousarray(value, dtype=current.typecode).tobytes())
        elif isinstance(current, np.ndarray):
            value = np.asarray(value, dtype=current.dtype)
        setattr(msg, name, value)
    return msg


def _element_class(msg: Any, name: str) -> type:
    """The element class of a ``sequence<pkg/Type>`` field of an rclpy message."""
    spec = msg.get_fields_and_field_types()[name]
    inner = spec[spec.index("<") + 1 : spec.rindex(">")].split(",")[0]
    package, type_name = inner.split("/")
    return getattr(importlib.import_module(f"{package}.msg"), type_name)
