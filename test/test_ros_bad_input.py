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

"""A live tracker node survives every kind of bad input, reports it, and tracks again.

One node process (from the source tree) with two cameras; this test publishes real
Image/CameraInfo messages built from a synthetic bag, interleaving each kind of bad input
with a good frame set, and reads the node's answers and ``/diagnostics`` over DDS.
"""

import math
import time

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TransformStamped
from rclpy.duration import Duration
from rclpy.qos import QoSProfile, ReliabilityPolicy
from ros_testing import (
    Probe,
    Process,
    diagnostic_values,
    node_command,
    shared_synthetic_bag,
    stamp_ns,
)
from sensor_msgs.msg import CameraInfo, Image

from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.bag.topics import frame_stamp_ns
from hppf_ros.data.messages import (
    camera_info_message_fields,
    fill_message,
    image_fields,
    transform_fields,
)
from hppf_ros.ros import qos

CAMS = ("C1", "C2")
RELIABLE = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)


def stamp(k: int) -> int:
    return frame_stamp_ns(1 + 3 * k)


@pytest.fixture(scope="module")
def frame_sets(tmp_path_factory):
    bag = shared_synthetic_bag(tmp_path_factory)
    with BagReader(bag) as reader:
        return list(reader.frame_sets())


class Feeder:
    """Publishes frame sets (optionally spoilt) to the node, from prebuilt messages."""

    def __init__(self, probe: Probe, frame_sets) -> None:
        self.probe = probe
        self.frame_sets = frame_sets
        self.pubs = {}
        for cam in CAMS:
            self.pubs[f"/{cam}/image_raw"] = probe.publisher(Image, f"/{cam}/image_raw", RELIABLE)
            self.pubs[f"/{cam}/camera_info"] = probe.publisher(CameraInfo, f"/{cam}/camera_info",
                                                               RELIABLE)

    def messages(self, k: int, cam: str):
        fs = self.frame_sets[k % len(self.frame_sets)]
        view = fs.view(cam)
        image = fill_message(Image(), image_fields(view.image, stamp(k), f"{cam}_optical_frame"))
        info = fill_message(CameraInfo(), camera_info_message_fields(
            view.camera, stamp(k), f"{cam}_optical_frame"))
        return image, info

    def send(self, k: int, spoil=None, cams=CAMS) -> None:
        for cam in cams:
            image, info = self.messages(k, cam)
            if spoil is not None:
                spoil(cam, image, info)
            self.pubs[f"/{cam}/image_raw"].publish(image)
            self.pubs[f"/{cam}/camera_info"].publish(info)


def test_bad_input_is_skipped_counted_and_tracking_recovers(frame_sets, tmp_path):
    fs0 = frame_sets[0]
    c1 = fs0.view("C1").camera
    c1_tf = transform_fields(c1, 0, "world", "C1_optical_frame")["transform"]
    params = {"hppf_tracker": {"ros__parameters": {
        "particles": 100, "cameras": list(CAMS), "body_id": "bad0",
        # exact: the stamps here are identical, and the stopped-camera check below counts
        # the C1-only stamps the exact policy gives up (approximate drops them from its queue)
        "sync": {"mode": "exact"},
        "init": {"use_ground_truth": False},
        "initial_pose": [float(v) for v in fs0.ground_truth.ravel()],
        "diagnostics_period_s": 0.2, "warn_throttle_s": 0.0,
        "extrinsics": {"C1": {
            "translation": [c1_tf["translation"][a] for a in "xyz"],
            "rotation": [c1_tf["rotation"][a] for a in "xyzw"]}},
        "qos_overrides": {f"/{c}/{t}": {"subscription": {"reliability": "reliable",
                                                         "depth": 50}}
                          for c in CAMS for t in ("image_raw", "camera_info")},
    }}}
    params_path = tmp_path / "params.yaml"
    params_path.write_text(yaml.safe_dump(params))
    probe = Probe("bad_input_probe")
    probe.subscribe(PoseArray, "/hppf_tracker/joints")
    probe.subscribe(DiagnosticArray, "/diagnostics")
    feeder = Feeder(probe, frame_sets)
    node = Process(node_command("--ros-args", "--params-file", str(params_path)),
                   tmp_path / "node.log")

    def answered(k: int, timeout: float = 30.0) -> bool:
        return probe.wait_for(lambda m: any(stamp_ns(j) == stamp(k)
                                            for j in m["/hppf_tracker/joints"]), timeout)

    def counter(key: str, value: int, timeout: float = 15.0) -> bool:
        def ok(m):
            return bool(m["/diagnostics"]) and \
                diagnostic_values(m["/diagnostics"][-1]).get(key) == str(value)
        return probe.wait_for(ok, timeout)

    try:
        assert probe.wait_for(lambda m: all(p.get_subscription_count() > 0
                                            for p in feeder.pubs.values()), 30), node.output()
        # Missing extrinsics for C2 (no parameter, nothing latched yet).
        feeder.send(1)
        assert counter("skipped.extrinsics.transform", 1), node.output()
        ext = probe.publisher(TransformStamped, "/C2/extrinsics", qos.LATCHED_QOS)
        ext.publish(fill_message(TransformStamped(), transform_fields(
            fs0.view("C2").camera, 0, "world", "C2_optical_frame")))
        # the next frame set must find the extrinsics there: wait until the node has them
        assert probe.wait_for(lambda m: ext.get_subscription_count() > 0, 30), node.output()
        assert ext.wait_for_all_acked(Duration(seconds=10)), node.output()
        time.sleep(0.2)  # acknowledged by DDS; give the node's callback a moment to run
        ok_stamps = []
        k = 2
        feeder.send(k)
        assert answered(k), node.output()
        ok_stamps.append(k)

        def bad_then_good(spoil, key: str, count: int, cams=CAMS):
            nonlocal k
            k += 1
            feeder.send(k, spoil, cams)
            assert counter(key, count), (key, node.output())
            k += 1
            feeder.send(k)
            assert answered(k), (key, node.output())
            ok_stamps.append(k)

        def encoding(cam, image, info):
            if cam == "C1":
                image.encoding = "32FC1"

        def step(cam, image, info):
            if cam == "C2":
                image.step = image.width * 3 - 1

        def size(cam, image, info):
            if cam == "C1":
                image.height -= 2
                image.data = image.data[: image.step * image.height]

        def uncalibrated(cam, image, info):
            if cam == "C2":
                info.k = [0.0] * 9

        def nan_info(cam, image, info):
            if cam == "C1":
                d = list(info.d)
                d[0] = math.nan
                info.d = d

        bad_then_good(encoding, "skipped.image_raw.encoding", 1)
        bad_then_good(step, "skipped.image_raw.step", 1)
        bad_then_good(size, "skipped.image_raw.height", 1)
        bad_then_good(uncalibrated, "skipped.camera_info.camera_info", 1)
        bad_then_good(nan_info, "skipped.camera_info.camera_info", 2)
        log = node.output()
        for text in ("C1/image_raw: field 'encoding'", "C2/image_raw: field 'step'",
                     "C1/image_raw: field 'height'", "uncalibrated camera",
                     "field 'd' has non-finite values", "C2/extrinsics: field 'transform'"):
            assert text in log, text

        # Duplicate stamp: the last good set's C1 messages again.
        feeder.send(k, cams=("C1",))
        assert counter("skipped.header.stamp.duplicate", 2), node.output()
        # Out of order: an older stamp than the last frame set.
        feeder.send(k - 3, cams=("C1",))
        assert counter("skipped.header.stamp.out_of_order", 2), node.output()
        k += 1
        feeder.send(k)
        assert answered(k), node.output()

        # Camera C2 stops for 2.5 s, then comes back.
        deadline = time.monotonic() + 2.6
        while time.monotonic() < deadline:
            k += 1
            feeder.send(k, cams=("C1",))
            time.sleep(0.1)
        assert probe.wait_for(lambda m: "C2/image_raw" in diagnostic_values(
            m["/diagnostics"][-1]).get("stopped_inputs", ""), 10), node.output()
        stopped_warning = "C2/image_raw: no message for more than"
        assert stopped_warning in node.output()
        k += 1
        feeder.send(k)
        assert answered(k), node.output()
        assert counter("stopped_inputs", ""), node.output()  # both cameras deliver again
        last = diagnostic_values(probe.got("/diagnostics")[-1])
        assert int(last["frame_sets.incomplete"]) >= 20  # the C1-only stamps were given up

        # Faster than the tracker: a burst of sets; only the newest waits, the rest drop.
        first = k + 1
        burst = [feeder.messages(j, cam) for j in range(first, first + 20) for cam in CAMS]
        for image, info in burst:
            cam = image.header.frame_id.split("_")[0]
            feeder.pubs[f"/{cam}/image_raw"].publish(image)
            feeder.pubs[f"/{cam}/camera_info"].publish(info)
        k = first + 19
        assert answered(k), node.output()  # the newest set is always tracked
        time.sleep(0.5)
        values = diagnostic_values(probe.got("/diagnostics")[-1])
        assert node.proc.poll() is None  # still alive after everything
    finally:
        code = node.stop()
        probe.close()
    assert code == 0, node.output()
    processed = int(values["frame_sets.processed"])
    dropped = int(values["frame_sets.dropped"])
    skipped = int(values["frame_sets.skipped"])
    complete = int(values["sync.complete_sets"])
    print("diagnostics after the run:", values)
    assert dropped > 0, values
    # Every complete set was tracked, dropped by the mailbox or skipped as bad input.
    input_skips = sum(int(v) for key, v in values.items()
                      if key.startswith("skipped.header.stamp"))
    assert processed + dropped + (skipped - input_skips) == complete, values
    answers = {stamp_ns(j) for j in probe.got("/hppf_tracker/joints")}
    assert {stamp(j) for j in ok_stamps} <= answers
    assert np.isfinite(float(values["confidence"]))
