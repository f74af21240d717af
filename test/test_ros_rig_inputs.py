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

"""Real-rig inputs without DDS: image-topic names, TF chains, compressed images (issue 13).

Real rclpy message classes and real OpenCV encodings; no node.
"""

import cv2
import numpy as np
import pytest
from geometry_msgs.msg import TransformStamped
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from hppf_ros.camera.extrinsics import camera_to_transform
from hppf_ros.camera.model import Camera
from hppf_ros.config import ConfigError
from hppf_ros.data.messages import (
    MessageError,
    camera_info_message_fields,
    fill_message,
    image_fields,
)
from hppf_ros.ros.inputs import FrameAssembler, camera_input, camera_inputs, compressed_to_array

STAMP = 1_000_000_000 * 1_000_000_000


def camera() -> Camera:
    return Camera.look_at("C1", [4.0, -1.0, 1.5], [0.0, 0.0, 1.0], width=164, height=122,
                          fx=150.0, fy=150.0, cx=81.5, cy=60.5, dist=np.zeros(5))


def transform(parent: str, child: str, T: np.ndarray, stamp_ns: int = 0) -> TransformStamped:
    msg = TransformStamped()
    msg.header.frame_id, msg.child_frame_id = parent, child
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
    q = Rotation.from_matrix(T[:3, :3]).as_quat()
    tr, rot = msg.transform.translation, msg.transform.rotation
    tr.x, tr.y, tr.z = (float(v) for v in T[:3, 3])
    rot.x, rot.y, rot.z, rot.w = (float(v) for v in q)
    return msg


def pose(euler_deg, t) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("xyz", euler_deg, degrees=True).as_matrix()
    T[:3, 3] = t
    return T


def test_camera_entries_name_topics_and_cameras():
    c = camera_input("/camera1/color/image_raw")
    assert (c.name, c.image_topic, c.info_topic, c.extrinsics_topic) == (
        "camera1_color", "/camera1/color/image_raw", "/camera1/color/camera_info",
        "/camera1/color/extrinsics")
    assert c.transport_topic("compressed") == "/camera1/color/image_raw/compressed"
    c = camera_input("C1")
    assert (c.name, c.image_topic, c.info_topic) == ("C1", "C1/image_raw", "C1/camera_info")
    with pytest.raises(ConfigError, match="'/image_raw' is an image topic without a namespace"):
        camera_input("/image_raw")
    with pytest.raises(ConfigError, match="both name camera 'cam_left'"):
        camera_inputs(["/cam/left/image_raw", "/cam_left/image_rect"])


def test_tf_chain_gives_the_cameras_pose_through_the_images_frame_id():
    """world -> rig -> camera_link -> camera_color_optical_frame, static and dynamic."""
    cam = camera()
    centre, q = camera_to_transform(cam)
    world_opt = np.eye(4)
    world_opt[:3, :3], world_opt[:3, 3] = Rotation.from_quat(q).as_matrix(), centre
    world_rig = pose([0, 0, 30], [1.0, 2.0, 0.0])
    rig_link = pose([5, -80, 12], [0.3, 0.1, 1.4])
    link_opt = np.linalg.inv(world_rig @ rig_link) @ world_opt
    fa = FrameAssembler(["/camera1/color/image_raw"], "world")
    fa.tree.add(transform("world", "rig", world_rig), True, "/tf_static")
    fa.tree.add(transform("camera_link", "camera_color_optical_frame", link_opt), True,
                "/tf_static")
    image = fill_message(Image(), image_fields(np.zeros((122, 164, 3), np.uint8), STAMP,
                                               "camera_color_optical_frame"))
    info = fill_message(CameraInfo(), camera_info_message_fields(cam, STAMP,
                                                                 "camera_color_optical_frame"))
    with pytest.raises(MessageError, match="frame 'camera_link' has no parent") as err:
        fa.assemble(STAMP, [image], [info])
    assert err.value.topic == "/camera1/color/extrinsics"
    # The link's mount moves (dynamic /tf): the transform nearest the stamp is used.
    fa.tree.add(transform("rig", "camera_link", pose([0, 0, 0], [9, 9, 9]), STAMP - 10**9),
                False, "/tf")
    fa.tree.add(transform("rig", "camera_link", rig_link, STAMP + 1000), False, "/tf")
    fs = fa.assemble(STAMP, [image], [info])
    got = fs.views[0].camera
    np.testing.assert_allclose(got.R, cam.R, atol=1e-12)
    np.testing.assert_allclose(got.t, cam.t, atol=1e-12)
    assert fa.tf_frames["camera1_color"] == (
        "world -> rig -> camera_link -> camera_color_optical_frame")


def test_a_camera_without_extrinsics_is_left_out_while_enough_others_remain():
    """Three cameras, one not yet calibrated: the other two make the frame set."""
    names = ["C1", "C2", "C3"]
    fa = FrameAssembler(names, "world")
    cams = [Camera.look_at(n, [4.0 * np.cos(a), 4.0 * np.sin(a), 1.5], [0.0, 0.0, 1.0],
                           width=164, height=122, fx=150.0, fy=150.0, cx=81.5, cy=60.5,
                           dist=np.zeros(5)) for n, a in zip(names, (0.0, 2.0, 4.0), strict=True)]
    for cam in cams[:2]:
        fa.set_extrinsics(cam.name, cam.R, cam.t, "parameters")
    images = [fill_message(Image(), image_fields(np.zeros((122, 164, 3), np.uint8), STAMP,
                                                 f"{n}_optical_frame")) for n in names]
    infos = [fill_message(CameraInfo(), camera_info_message_fields(c, STAMP,
                                                                   f"{c.name}_optical_frame"))
             for c in cams]
    # without a list to report it in, one camera's error is the set's (as before)
    with pytest.raises(MessageError, match="no extrinsics world -> C3_optical_frame"):
        fa.assemble(STAMP, images, infos)
    left_out = []
    fs = fa.assemble(STAMP, images, infos, left_out=left_out, min_views=2)
    assert fs.camera_names == ["C1", "C2"]
    assert [e.topic for e in left_out] == ["C3/extrinsics"]
    # with fewer than min_views left the set is refused with the first camera's error
    with pytest.raises(MessageError, match="C3"):
        fa.assemble(STAMP, images[1:], infos[1:], cameras=names[1:], left_out=[],
                    min_views=2)
    # once it is calibrated it is in
    fa.set_extrinsics("C3", cams[2].R, cams[2].t, "parameters")
    assert fa.assemble(STAMP, images, infos, left_out=[], min_views=2).camera_names == names


def test_compressed_images_decode_to_the_raw_pixels():
    rgb = np.random.default_rng(3).integers(0, 255, (122, 164, 3), np.uint8)
    msg = CompressedImage()
    msg.format = "rgb8; png compressed bgr8"
    msg.data = cv2.imencode(".png", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))[1].tobytes()
    np.testing.assert_array_equal(compressed_to_array(msg, "/c/image_raw/compressed"), rgb)
    smooth = np.zeros((122, 164, 3), np.uint8)
    smooth[:, :, 0] = np.arange(164, dtype=np.uint8)[None]  # a red ramp, lossy-friendly
    msg.format = "rgb8; jpeg compressed bgr8"
    msg.data = cv2.imencode(".jpg", cv2.cvtColor(smooth, cv2.COLOR_RGB2BGR),
                            [cv2.IMWRITE_JPEG_QUALITY, 95])[1].tobytes()
    decoded = compressed_to_array(msg, "/c/image_raw/compressed")
    assert decoded.shape == (122, 164, 3)
    assert np.abs(decoded.astype(int) - smooth).mean() < 2.0  # red stays red (not BGR)
    msg.data = b"\x89PNG not really"
    with pytest.raises(MessageError, match="field 'data'.*cannot decode"):
        compressed_to_array(msg, "/c/image_raw/compressed")
