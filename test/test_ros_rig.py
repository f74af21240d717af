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

"""The node on a real rig's inputs over real DDS (issue 13): nested image topics with their
extrinsics beside them (or a TF chain on /tf_static when tf2_msgs imports), free-running
stamps (C2 4 ms late, C4 3 ms early), one camera compressed (PNG), and one camera silent
for 16 frame sets. Frame sets are published one at a time, each after the answer to the
previous one, as a lock-step replay does.
"""

import cv2
import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TransformStamped
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_testing import Probe, Process, diagnostic_values, make_synthetic_bag, node_command
from ros_testing import stamp_ns as msg_stamp_ns
from scipy.spatial.transform import Rotation
from sensor_msgs.msg import CameraInfo, CompressedImage, Image

from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.messages import (
    camera_info_message_fields,
    fill_message,
    image_fields,
    transform_fields,
)
from hppf_ros.ros import qos

CAMS = ("C1", "C2", "C3", "C4")
JITTER_NS = {"C1": 0, "C2": 4_000_000, "C3": 0, "C4": -3_000_000}
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
JOINTS = "/hppf_tracker/joints"


@pytest.fixture(scope="module")
def frame_sets(tmp_path_factory):
    bag = make_synthetic_bag(tmp_path_factory.mktemp("rig"), seconds=1.5, cameras=4)
    with BagReader(bag) as reader:
        return list(reader.frame_sets())


def namespace(cam: str) -> str:
    return f"/rig/{cam.lower()}/color"


class Rig:
    """Publishes the frame sets as a rig's drivers would, and the node's probe."""

    def __init__(self, frame_sets, compressed=("C3",), tf_chain=False) -> None:
        self.frame_sets = frame_sets
        self.compressed = compressed
        self.probe = Probe("rig_probe")
        self.probe.subscribe(PoseArray, JOINTS)
        self.probe.subscribe(DiagnosticArray, "/diagnostics")
        self.pubs = {}
        for cam in CAMS:
            ns = namespace(cam)
            if cam in compressed:
                self.pubs[cam] = self.probe.publisher(CompressedImage,
                                                      f"{ns}/image_raw/compressed", RELIABLE)
            else:
                self.pubs[cam] = self.probe.publisher(Image, f"{ns}/image_raw", RELIABLE)
            self.pubs[cam + "/info"] = self.probe.publisher(CameraInfo, f"{ns}/camera_info",
                                                            RELIABLE)
            if tf_chain:
                continue
            ext = self.probe.publisher(TransformStamped, f"{ns}/extrinsics", qos.LATCHED_QOS)
            ext.publish(fill_message(TransformStamped(), transform_fields(
                frame_sets[0].view(cam).camera, 0, "world", f"{cam.lower()}_optical_frame")))
            self.pubs[cam + "/extrinsics"] = ext
        if tf_chain:
            from tf2_msgs.msg import TFMessage

            tf = self.probe.publisher(TFMessage, "/tf_static", qos.TF_STATIC_LISTENER_QOS)
            tf.publish(TFMessage(transforms=[
                t for cam in CAMS for t in tf_chain_of(frame_sets[0].view(cam).camera, cam)]))
            self.pubs["/tf_static"] = tf

    def params(self, tmp_path, **extra):
        fs0 = self.frame_sets[0]
        p = {"particles": 60, "cameras": [f"{namespace(c)}/image_raw" for c in CAMS],
             "body_id": "rig0", "init": {"use_ground_truth": False},
             "initial_pose": [float(v) for v in fs0.ground_truth.ravel()],
             "diagnostics_period_s": 0.1,
             "transport": {f"rig_{c.lower()}_color": "compressed" for c in self.compressed},
             "qos_overrides": {f"{namespace(c)}/{t}": {"subscription": {
                 "reliability": "reliable", "depth": 50}}
                 for c in CAMS for t in ("image_raw", "image_raw/compressed", "camera_info")},
             **extra}
        path = tmp_path / "params.yaml"
        path.write_text(yaml.safe_dump({"hppf_tracker": {"ros__parameters": p}}))
        return path

    def stamp(self, k: int, cam: str = "C1") -> int:
        return self.frame_sets[k].stamp_ns + JITTER_NS[cam]

    def send(self, k: int, cams=CAMS) -> None:
        view_set = self.frame_sets[k]
        for cam in cams:
            view = view_set.view(cam)
            frame = f"{cam.lower()}_optical_frame"
            stamp = self.stamp(k, cam)
            if cam in self.compressed:
                image = CompressedImage()
                image.header.frame_id = frame
                image.header.stamp.sec, image.header.stamp.nanosec = divmod(stamp, 10**9)
                image.format = "rgb8; png compressed bgr8"
                image.data = cv2.imencode(".png", cv2.cvtColor(view.image,
                                                               cv2.COLOR_RGB2BGR))[1].tobytes()
            else:
                image = fill_message(Image(), image_fields(view.image, stamp, frame))
            self.pubs[cam].publish(image)
            self.pubs[cam + "/info"].publish(fill_message(CameraInfo(), camera_info_message_fields(
                view.camera, stamp, frame)))

    def answered(self, k: int, timeout: float = 30.0) -> bool:
        return self.probe.wait_for(lambda m: any(msg_stamp_ns(j) == self.stamp(k)
                                                 for j in m[JOINTS]), timeout)

    def diagnostics(self) -> dict[str, str]:
        return diagnostic_values(self.probe.got("/diagnostics")[-1])

    def error_mm(self) -> dict[int, float]:
        """Mean joint error of every answer [mm], by frame set index."""
        truth = {self.stamp(k): fs.ground_truth for k, fs in enumerate(self.frame_sets)}
        out = {}
        for j in self.probe.got(JOINTS):
            got = np.array([[p.position.x, p.position.y, p.position.z] for p in j.poses])
            k = [self.stamp(i) for i in range(len(self.frame_sets))].index(msg_stamp_ns(j))
            out[k] = float(np.linalg.norm(got - truth[msg_stamp_ns(j)], axis=1).mean() * 1e3)
        return out

    def ready(self, node) -> None:
        """Every input matched and the latched extrinsics acknowledged by the node."""
        assert self.probe.wait_for(lambda m: all(p.get_subscription_count() > 0
                                                 for p in self.pubs.values()), 30), node.output()
        for name, pub in self.pubs.items():
            if name.endswith("extrinsics") or name == "/tf_static":
                assert pub.wait_for_all_acked(Duration(seconds=10))
        self.probe.wait_for(lambda m: False, 0.3)  # acknowledged; the callback runs next


def _transform(parent: str, child: str, rotation: Rotation, translation) -> TransformStamped:
    msg = TransformStamped()
    msg.header.frame_id, msg.child_frame_id = parent, child
    t, q = msg.transform.translation, msg.transform.rotation
    t.x, t.y, t.z = (float(v) for v in translation)
    q.x, q.y, q.z, q.w = (float(v) for v in rotation.as_quat())
    return msg


def tf_chain_of(camera, cam: str) -> list[TransformStamped]:
    """``world -> rig_link -> <cam>_link -> <cam>_optical_frame``, composing to the camera's pose.

    The first two links are arbitrary (a rig mount and a camera body); the last one is what
    is left of the camera's world pose (``R``, ``t`` map world to camera: the optical frame's
    pose in the world is ``R.T``, ``-R.T t``).
    """
    pose_r = Rotation.from_matrix(camera.R.T)
    pose_t = -camera.R.T @ camera.t
    mount_r, mount_t = Rotation.from_euler("zyx", [0.3, -0.1, 0.05]), np.array([0.5, -0.2, 1.0])
    body_r = Rotation.from_euler("zyx", [float(CAMS.index(cam)) - 1.5, 0.2, 0.0])
    body_t = np.array([0.1 * CAMS.index(cam), 0.3, 0.2])
    link_r, link_t = mount_r * body_r, mount_r.apply(body_t) + mount_t
    optical_r = link_r.inv() * pose_r
    optical_t = link_r.inv().apply(pose_t - link_t)
    link = f"{cam.lower()}_link"
    return [_transform("world", "rig_link", mount_r, mount_t),
            _transform("rig_link", link, body_r, body_t),
            _transform(link, f"{cam.lower()}_optical_frame", optical_r, optical_t)]


def run(rig, node, sets, cams_of=lambda k: CAMS, check=None):
    rig.ready(node)
    for k in sets:
        rig.send(k, cams_of(k))
        assert rig.answered(k), (k, node.output())
        if check is not None:
            check(k)


def test_nested_topics_jitter_and_compressed_are_tracked(frame_sets, tmp_path):
    rig = Rig(frame_sets)
    node = Process(node_command("--ros-args", "--params-file", str(rig.params(tmp_path))),
                   tmp_path / "node.log")
    try:
        run(rig, node, range(12))
        # /diagnostics is periodic: wait for the report that has seen the 12th set
        rig.probe.wait_for(lambda m: m["/diagnostics"] and diagnostic_values(
            m["/diagnostics"][-1]).get("sync.complete_sets") == "12", 10)
        values = rig.diagnostics()
    finally:
        code = node.stop()
        rig.probe.close()
    assert code == 0, node.output()
    log = node.output()
    assert "rig_c3_color: /rig/c3/color/image_raw/compressed + /rig/c3/color/camera_info" in log
    assert "(approximate sync)" in log
    errors = rig.error_mm()
    print("mean joint error per frame set [mm]:", {k: round(v, 1) for k, v in errors.items()})
    assert sorted(errors) == list(range(12))  # every set formed despite the jitter
    assert values["sync.complete_sets"] == "12" and values["cameras.missing"] == ""
    # Tracked from the start (60 particles at 164x122 px lose the walk later and
    # re-initialise at the initial_pose parameter, which is frame 0's pose).
    assert max(errors[k] for k in range(5)) < 100.0, errors
    assert values["frame_sets.skipped"] == "0", values


def test_camera_outage_goes_on_reports_and_takes_it_back(frame_sets, tmp_path):
    """C4 silent for frame sets 8..23: each is answered from three cameras, /diagnostics
    names C4 while it is out, and it is back in the sets after it returns."""
    rig = Rig(frame_sets, compressed=())
    node = Process(node_command("--ros-args", "--params-file", str(rig.params(tmp_path))),
                   tmp_path / "node.log")
    silent = range(8, 24)
    missing = {}

    def check(k):
        assert rig.probe.wait_for(lambda m: bool(m["/diagnostics"]), 10)
        rig.probe.wait_for(lambda m: False, 0.25)  # a fresh /diagnostics (period 0.1 s)
        missing[k] = rig.diagnostics()["cameras.missing"]

    n = len(frame_sets)
    assert n >= 28
    try:
        run(rig, node, range(n), lambda k: CAMS[:3] if k in silent else CAMS, check)
        values = rig.diagnostics()
    finally:
        code = node.stop()
        rig.probe.close()
    assert code == 0, node.output()
    print("cameras.missing per set:", missing)
    print("diagnostics:", values)
    assert all(missing[k] == "rig_c4_color" for k in silent), missing
    assert all(missing[k] == "" for k in range(n) if k < 8 or k > 24), missing
    assert int(values["sync.absent_sets./rig/c4/color/image_raw"]) >= 16
    errors = rig.error_mm()
    assert sorted(errors) == list(range(n))
    print("mean joint error [mm]:", np.mean(list(errors.values())))


def test_extrinsics_from_a_tf_chain_on_tf_static(frame_sets, tmp_path):
    pytest.importorskip("tf2_msgs.msg", reason="tf2_msgs is built by make setup (msgs/)")
    rig = Rig(frame_sets, compressed=(), tf_chain=True)
    node = Process(node_command("--ros-args", "--params-file", str(rig.params(tmp_path))),
                   tmp_path / "node.log")
    try:
        run(rig, node, range(4))
    finally:
        code = node.stop()
        rig.probe.close()
    assert code == 0, node.output()
    errors = rig.error_mm()
    print("TF chain: mean joint error per frame set [mm]:", errors)
    # the same sets as with the direct extrinsics: tracked from the start, so the chain of
    # three transforms gave each camera its pose
    assert sorted(errors) == [0, 1, 2, 3] and max(errors.values()) < 100.0, errors
    assert "extrinsics" not in "".join(
        line for line in node.output().splitlines() if "WARN" in line), node.output()
