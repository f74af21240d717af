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

"""Message conversions on real rosbags dataclasses and real rclpy (Kilted wheel) messages."""

import cv2
import numpy as np
import pytest
from geometry_msgs.msg import PoseArray, TransformStamped
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image

from hppf_ros.camera import Camera
from hppf_ros.data.bag.codec import build, deserialize, serialize
from hppf_ros.data.messages import (
    MessageError,
    array_to_image_fields,
    camera_from_info_message,
    camera_info_message_fields,
    fill_message,
    header_stamp_ns,
    image_fields,
    image_to_array,
    joints_to_pose_array_fields,
    pose_array_to_joints,
    stamp_fields,
    transform_fields,
    transform_to_extrinsics,
)
from hppf_ros.limits import MAX_IMAGE_HEIGHT, MAX_IMAGE_PIXELS, MAX_IMAGE_WIDTH

TOPIC = "/C1/image_raw"


def _rgb(h: int = 5, w: int = 7, seed: int = 0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, (h, w, 3), dtype=np.uint8)


def _camera() -> Camera:
    return Camera.look_at("C1", centre_m=[3.0, -2.5, 1.6], target_m=[0.0, 0.2, 1.0],
                          width=656, height=490, fx=765.1, fy=764.3, cx=327.5, cy=244.25,
                          skew=0.001, dist=np.array([-0.2, 0.05, 1e-3, -2e-4, 0.01]))


def _rosbags_image(fields: dict):
    return build("sensor_msgs/msg/Image", fields)


def _rclpy_image(fields: dict) -> Image:
    return fill_message(Image(), fields)


# ------------------------------------------------------------------------------ images

@pytest.mark.parametrize("make", [_rosbags_image, _rclpy_image])
def test_rgb_round_trip_is_bit_identical(make):
    rgb = _rgb()
    msg = make(image_fields(rgb, 1_234_567_890_123, "C1_optical_frame"))
    assert header_stamp_ns(msg) == 1_234_567_890_123
    out = image_to_array(msg, TOPIC)
    assert out.dtype == np.uint8 and out.shape == (5, 7, 3)
    np.testing.assert_array_equal(out, rgb)
    out[0, 0, 0] ^= 1  # a copy, not a view of the message buffer
    np.testing.assert_array_equal(image_to_array(msg, TOPIC), rgb)


def test_rosbags_and_rclpy_cdr_decode_each_other():
    # Byte equality is not expected: Fast CDR leaves alignment padding uninitialised.
    rgb = _rgb()
    fields = image_fields(rgb, 42, "C1_optical_frame")
    raw_rosbags = serialize(_rosbags_image(fields))
    raw_rclpy = serialize_message(_rclpy_image(fields))
    assert len(raw_rosbags) == len(raw_rclpy)
    for msg in (deserialize_message(raw_rosbags, Image),
                deserialize(raw_rclpy, "sensor_msgs/msg/Image")):
        assert (header_stamp_ns(msg), msg.header.frame_id) == (42, "C1_optical_frame")
        np.testing.assert_array_equal(image_to_array(msg, TOPIC), rgb)


def _fields(encoding: str, pixels: np.ndarray, step: int | None = None) -> dict:
    h, w = pixels.shape[:2]
    rows = pixels.reshape(h, -1)
    step = rows.shape[1] if step is None else step
    padded = np.zeros((h, step), np.uint8)
    padded[:, : rows.shape[1]] = rows
    return {"header": {"stamp": stamp_fields(0), "frame_id": "c"}, "height": h, "width": w,
            "encoding": encoding, "is_bigendian": 0, "step": step, "data": padded.reshape(-1)}


def test_bgr_mono_and_padded_rows_convert_to_rgb():
    rgb = _rgb(4, 3, seed=1)
    bgr = rgb[:, :, ::-1]
    np.testing.assert_array_equal(image_to_array(_rosbags_image(_fields("bgr8", bgr)), TOPIC), rgb)
    padded = _rosbags_image(_fields("rgb8", rgb, step=3 * 3 + 5))
    np.testing.assert_array_equal(image_to_array(padded, TOPIC), rgb)
    mono = rgb[:, :, 1].copy()
    out = image_to_array(_rclpy_image(_fields("mono8", mono, step=4)), TOPIC)
    np.testing.assert_array_equal(out, np.repeat(mono[:, :, None], 3, axis=2))
    rgba = np.concatenate([rgb, np.full((4, 3, 1), 200, np.uint8)], axis=2)
    np.testing.assert_array_equal(image_to_array(_rosbags_image(_fields("rgba8", rgba)), TOPIC),
                                  rgb)


@pytest.mark.parametrize("make", [_rosbags_image, _rclpy_image])
def test_image_errors_name_topic_and_field(make):
    rgb = _rgb(4, 3)
    bad = _fields("rgb8", rgb)
    bad["encoding"] = "32FC1"
    with pytest.raises(MessageError, match=r"^/C1/image_raw: field 'encoding': .*'32FC1'") as e:
        image_to_array(make(bad), TOPIC)
    assert (e.value.topic, e.value.field) == (TOPIC, "encoding")

    small_step = _fields("rgb8", rgb)
    small_step["step"] = 8
    small_step["data"] = small_step["data"][: 8 * 4]
    with pytest.raises(MessageError, match=r"field 'step': 8 bytes is too small .*>= 9") as e:
        image_to_array(make(small_step), TOPIC)
    assert e.value.field == "step"

    short = _fields("rgb8", rgb)
    short["data"] = short["data"][:-1]
    with pytest.raises(MessageError, match=r"field 'data': has 35 bytes, expected .* = 36"):
        image_to_array(make(short), TOPIC)

    long = _fields("rgb8", rgb)
    long["data"] = np.concatenate([long["data"], [0]]).astype(np.uint8)
    with pytest.raises(MessageError, match=r"field 'data': has 37 bytes"):
        image_to_array(make(long), TOPIC)

    empty = _fields("rgb8", rgb)
    empty.update(height=0, data=np.zeros(0, np.uint8))
    with pytest.raises(MessageError, match=r"field 'height': expected > 0"):
        image_to_array(make(empty), TOPIC)


def test_array_to_image_fields_rejects_non_rgb():
    with pytest.raises(ValueError, match=r"\(H, W, 3\) uint8"):
        array_to_image_fields(np.zeros((4, 4), np.uint8))
    with pytest.raises(ValueError, match=r"\(H, W, 3\) uint8"):
        array_to_image_fields(np.zeros((4, 4, 3), np.float32))


# ------------------------------------------------------------------------------ joints

def test_pose_array_round_trip_and_errors():
    joints = np.random.default_rng(3).normal(size=(15, 3))
    fields = joints_to_pose_array_fields(joints, 5, "world")
    for msg in (build("geometry_msgs/msg/PoseArray", fields), fill_message(PoseArray(), fields)):
        np.testing.assert_array_equal(pose_array_to_joints(msg, "/gt"), joints)
        assert msg.header.frame_id == "world"
        assert [p.orientation.w for p in msg.poses] == [1.0] * 15
    short = dict(fields, poses=fields["poses"][:14])
    with pytest.raises(MessageError, match=r"^/gt: field 'poses': expected 15 poses .*got 14"):
        pose_array_to_joints(build("geometry_msgs/msg/PoseArray", short), "/gt")
    nan = joints.copy()
    nan[4, 1] = np.nan
    nan_fields = dict(fields, poses=[dict(p) for p in fields["poses"]])
    nan_fields["poses"][4] = {"position": {"x": 0.0, "y": float("nan"), "z": 0.0},
                              "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}
    with pytest.raises(MessageError, match=r"field 'poses\[4\].position': not finite \(left_wrist"):
        pose_array_to_joints(fill_message(PoseArray(), nan_fields), "/gt")
    with pytest.raises(ValueError, match=r"\(15, 3\)"):
        joints_to_pose_array_fields(joints[:3], 0, "world")


# --------------------------------------------------------------------- camera messages

def test_transform_round_trip_gives_the_extrinsics_back():
    cam = _camera()
    fields = transform_fields(cam, 77, "world", "C1_optical_frame")
    for msg in (build("geometry_msgs/msg/TransformStamped", fields),
                fill_message(TransformStamped(), fields)):
        assert (msg.header.frame_id, msg.child_frame_id) == ("world", "C1_optical_frame")
        R, t = transform_to_extrinsics(msg, "/tf_static")
        np.testing.assert_allclose(R, cam.R, atol=1e-12)
        np.testing.assert_allclose(t, cam.t, atol=1e-12)
        # the transform is the camera's pose in the world: translation = optical centre
        tr = msg.transform.translation
        np.testing.assert_allclose([tr.x, tr.y, tr.z], [3.0, -2.5, 1.6], atol=1e-12)
    bad = build("geometry_msgs/msg/TransformStamped", fields)
    bad.transform.rotation.w *= 2.0
    with pytest.raises(MessageError, match=r"^/tf_static: field 'transform': .*not normalised"):
        transform_to_extrinsics(bad, "/tf_static")


def test_camera_info_round_trip_rosbags_and_rclpy():
    cam = _camera()
    fields = camera_info_message_fields(cam, 99, "C1_optical_frame")
    for msg in (build("sensor_msgs/msg/CameraInfo", fields),
                deserialize_message(serialize_message(fill_message(CameraInfo(), fields)),
                                    CameraInfo)):
        assert msg.distortion_model == "plumb_bob" and header_stamp_ns(msg) == 99
        back = camera_from_info_message(msg, "/C1/camera_info", "C1", cam.R, cam.t)
        for name in ("width", "height", "fx", "fy", "cx", "cy", "skew"):
            assert getattr(back, name) == pytest.approx(getattr(cam, name), abs=1e-12), name
        np.testing.assert_allclose(back.dist, cam.dist, atol=1e-15)


def test_camera_info_error_names_topic():
    fields = camera_info_message_fields(_camera(), 0, "C1_optical_frame")
    fields["k"] = np.zeros(9)  # an uncalibrated camera
    msg = build("sensor_msgs/msg/CameraInfo", fields)
    with pytest.raises(MessageError, match=r"^/C1/camera_info: "):
        camera_from_info_message(msg, "/C1/camera_info", "C1", np.eye(3), np.zeros(3))


def test_oversized_image_is_refused_from_its_header_before_any_array():
    # data is one byte: the size check must come before the buffer is read or reshaped
    for width, height, field, text in (
            (MAX_IMAGE_WIDTH + 1, 2, "width", f"{MAX_IMAGE_WIDTH + 1} px exceeds"),
            (2, MAX_IMAGE_HEIGHT + 1, "height", f"{MAX_IMAGE_HEIGHT + 1} px exceeds"),
            (5000, 5000, "width", f"5000 x 5000 = 25000000 px exceeds the largest accepted image, "
                                  f"{MAX_IMAGE_PIXELS} px")):
        msg = _rclpy_image({"height": height, "width": width, "encoding": "rgb8",
                            "step": width * 3, "data": np.zeros(1, np.uint8)})
        with pytest.raises(MessageError, match=rf"^/C1/image_raw: field '{field}': {text}"):
            image_to_array(msg, TOPIC)


# ----------------------------------------------------------------- bayer, yuv422, 16-bit

#: ROS bayer encoding -> the colour (0 R, 1 G, 2 B) of the mosaic's 2 x 2 cell, row-major.
BAYER_CELLS = {"bayer_rggb8": (0, 1, 1, 2), "bayer_bggr8": (2, 1, 1, 0),
               "bayer_gbrg8": (1, 2, 0, 1), "bayer_grbg8": (1, 0, 2, 1)}


def _mosaic(rgb: np.ndarray, encoding: str) -> np.ndarray:
    """What a sensor with that colour filter array records of the scene ``rgb``."""
    cell = BAYER_CELLS[encoding]
    raw = np.empty(rgb.shape[:2], np.uint8)
    for i, colour in enumerate(cell):
        dy, dx = divmod(i, 2)
        raw[dy::2, dx::2] = rgb[dy::2, dx::2, colour]
    return raw


@pytest.mark.parametrize("encoding", sorted(BAYER_CELLS))
@pytest.mark.parametrize("make", [_rosbags_image, _rclpy_image])
def test_bayer_is_demosaiced_as_opencv_does(encoding, make):
    # A flat-coloured scene: whatever the interpolation, every pixel gets the colour back,
    # which only the right pattern -> OpenCV code mapping gives (a wrong one swaps R and B).
    colour = np.array([200, 90, 30], np.uint8)
    flat = np.broadcast_to(colour, (8, 10, 3)).copy()
    out = image_to_array(make(_fields(encoding, _mosaic(flat, encoding), step=12)), TOPIC)
    np.testing.assert_array_equal(out[2:-2, 2:-2], flat[2:-2, 2:-2])
    # A random mosaic: exactly cv2.cvtColor with cv_bridge's code for that pattern.
    raw = np.random.default_rng(3).integers(0, 256, (6, 8), dtype=np.uint8)
    code = {"bayer_rggb8": cv2.COLOR_BayerBG2RGB, "bayer_bggr8": cv2.COLOR_BayerRG2RGB,
            "bayer_gbrg8": cv2.COLOR_BayerGR2RGB, "bayer_grbg8": cv2.COLOR_BayerGB2RGB}[encoding]
    out = image_to_array(make(_fields(encoding, raw)), TOPIC)
    assert out.shape == (6, 8, 3) and out.dtype == np.uint8
    np.testing.assert_array_equal(out, cv2.cvtColor(raw, code))


@pytest.mark.parametrize("encoding, code, u_first", [
    ("yuv422", cv2.COLOR_YUV2RGB_UYVY, True), ("uyvy", cv2.COLOR_YUV2RGB_UYVY, True),
    ("yuv422_yuy2", cv2.COLOR_YUV2RGB_YUYV, False), ("yuyv", cv2.COLOR_YUV2RGB_YUYV, False)])
def test_yuv422_converts_as_opencv_does(encoding, code, u_first):
    rng = np.random.default_rng(4)
    packed = rng.integers(16, 236, (4, 6, 2), dtype=np.uint8)
    out = image_to_array(_rosbags_image(_fields(encoding, packed, step=6 * 2 + 4)), TOPIC)
    np.testing.assert_array_equal(out, cv2.cvtColor(packed, code))
    # Grey (U = V = 128) with luma Y: R = G = B, and the luma bytes are where the layout says.
    grey = np.full((2, 4, 2), 128, np.uint8)
    luma = np.array([[60, 120, 180, 240], [30, 90, 150, 210]], np.uint8)
    grey[:, :, 1 if u_first else 0] = luma
    out = image_to_array(_rosbags_image(_fields(encoding, grey)), TOPIC).astype(int)
    assert np.all(out[..., 0] == out[..., 1]) and np.all(out[..., 1] == out[..., 2])
    assert np.all(np.diff(out[..., 0], axis=1) > 0)           # luma order kept


@pytest.mark.parametrize("bigendian", [0, 1])
@pytest.mark.parametrize("encoding, channels", [("mono16", 1), ("rgb16", 3), ("bgr16", 3)])
def test_16_bit_is_scaled_over_the_full_range(encoding, channels, bigendian):
    rng = np.random.default_rng(5)
    values = rng.integers(0, 65536, (5, 7, channels), dtype=np.uint16)
    values[0, 0] = 0
    values[0, 1] = 65535
    fields = _fields(encoding, values.astype(">u2" if bigendian else "<u2").view(np.uint8))
    fields["is_bigendian"] = bigendian
    out = image_to_array(_rclpy_image(fields), TOPIC)
    eight = cv2.convertScaleAbs(values if channels > 1 else values[..., 0], alpha=255 / 65535)
    if channels == 1:
        want = cv2.cvtColor(eight, cv2.COLOR_GRAY2RGB)
    else:
        want = eight if encoding == "rgb16" else cv2.cvtColor(eight, cv2.COLOR_BGR2RGB)
    np.testing.assert_array_equal(out, want)
    assert tuple(out[0, 0]) == (0, 0, 0) and tuple(out[0, 1]) == (255, 255, 255)


def test_new_encodings_refuse_impossible_sizes():
    odd = _fields("bayer_rggb8", np.zeros((4, 5), np.uint8))
    with pytest.raises(MessageError, match=r"^/C1/image_raw: field 'width': 5 is odd"):
        image_to_array(_rosbags_image(odd), TOPIC)
    short = _fields("mono16", np.zeros((4, 5, 2), np.uint8))
    short["step"] = 9
    short["data"] = short["data"][:36]
    with pytest.raises(MessageError, match=r"field 'step': 9 bytes is too small .*>= 10"):
        image_to_array(_rosbags_image(short), TOPIC)
