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

"""``inputs.image_from_cdr`` reads rclpy's own serialized Images as rclpy deserialises them;
``inputs.CameraInfoCache`` deserialises a CameraInfo only when its calibration changes."""

from __future__ import annotations

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import CameraInfo, Image

from hppf_ros.data.messages import MessageError, camera_from_info_message, image_to_array
from hppf_ros.ros.inputs import CameraInfoCache, image_from_cdr


def _image(rng: np.random.Generator, encoding: str, height: int, width: int, channels: int,
           depth: int, frame_id: str, bigendian: int = 0, pad: int = 0) -> Image:
    msg = Image()
    msg.header.stamp.sec, msg.header.stamp.nanosec = 1_700_000_123, 987_654_321
    msg.header.frame_id = frame_id
    msg.height, msg.width, msg.encoding, msg.is_bigendian = height, width, encoding, bigendian
    msg.step = width * channels * depth + pad
    msg.data = rng.integers(0, 256, msg.step * height, dtype=np.uint8).tobytes()
    return msg


# frame ids of 0..3 characters move every later field across the 4-byte alignment
@pytest.mark.parametrize(("encoding", "channels", "depth", "bigendian", "pad", "frame_id"), [
    ("rgb8", 3, 1, 0, 0, ""), ("bgr8", 3, 1, 0, 5, "a"), ("mono16", 1, 2, 1, 0, "ab"),
    ("rgb16", 3, 2, 0, 2, "abc"), ("mono8", 1, 1, 0, 3, "C1_optical_frame")])
def test_serialized_image_reads_like_the_deserialised_message(encoding, channels, depth,
                                                              bigendian, pad, frame_id):
    rng = np.random.default_rng(7)
    msg = _image(rng, encoding, 5, 7, channels, depth, frame_id, bigendian, pad)
    buffer = serialize_message(msg)
    cdr = image_from_cdr(buffer, "/C1/image_raw")
    back = deserialize_message(buffer, Image)
    assert (cdr.header.stamp.sec, cdr.header.stamp.nanosec) == (1_700_000_123, 987_654_321)
    assert cdr.header.frame_id == frame_id
    assert (cdr.height, cdr.width, cdr.encoding, cdr.step, cdr.is_bigendian) == (
        5, 7, encoding, msg.step, bigendian)
    assert cdr.data.tobytes() == bytes(back.data)
    np.testing.assert_array_equal(image_to_array(cdr, "t"), image_to_array(back, "t"))


def test_a_cut_serialized_image_names_the_field():
    msg = _image(np.random.default_rng(1), "rgb8", 4, 4, 3, 1, "cam")
    buffer = serialize_message(msg)
    with pytest.raises(MessageError, match=r"/C1/image_raw: field 'data'.*truncated"):
        image_from_cdr(buffer[:-1], "/C1/image_raw")
    with pytest.raises(MessageError, match=r"field 'encoding'"):
        image_from_cdr(buffer[:30], "/C1/image_raw")
    with pytest.raises(MessageError, match="no CDR encapsulation header"):
        image_from_cdr(b"\x00", "/C1/image_raw")


def _info(sec: int, frame_id: str, fx: float) -> bytes:
    msg = CameraInfo()
    msg.header.stamp.sec, msg.header.stamp.nanosec = sec, 250_000_000
    msg.header.frame_id = frame_id
    msg.width, msg.height, msg.distortion_model = 656, 490, "plumb_bob"
    msg.d = [0.01, -0.02, 0.0, 0.0, 0.0]
    msg.k = [fx, 0.0, 328.0, 0.0, fx, 245.0, 0.0, 0.0, 1.0]
    msg.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    msg.p = [fx, 0.0, 328.0, 0.0, 0.0, fx, 245.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    return serialize_message(msg)


def test_camera_info_is_deserialised_only_when_its_calibration_changes():
    cache = CameraInfoCache(lambda b: deserialize_message(b, CameraInfo))
    first = cache.read(_info(100, "C1_optical_frame", 765.0), "/C1/camera_info")
    later = [cache.read(_info(100 + k, "C1_optical_frame", 765.0), "/C1/camera_info")
             for k in range(1, 4)]
    # every stamp is the message's own; the calibration is the first message's object
    assert [s for s, _ in [first, *later]] == [(100 + k) * 10**9 + 250_000_000
                                              for k in range(4)]
    assert all(m is first[1] for _, m in later) and cache.deserialised == 1
    R, t = np.eye(3), np.zeros(3)
    assert camera_from_info_message(first[1], "t", "C1", R, t).K[0, 0] == 765.0
    # a new focal length, then another frame id (the fields after it move): read anew
    _, changed = cache.read(_info(104, "C1_optical_frame", 800.0), "/C1/camera_info")
    assert cache.deserialised == 2
    assert camera_from_info_message(changed, "t", "C1", R, t).K[0, 0] == 800.0
    _, moved = cache.read(_info(105, "cam", 800.0), "/C1/camera_info")
    assert cache.deserialised == 3 and moved.header.frame_id == "cam"
    with pytest.raises(MessageError, match=r"/C1/camera_info: field 'header.frame_id'"):
        cache.read(_info(106, "cam", 800.0)[:14], "/C1/camera_info")
