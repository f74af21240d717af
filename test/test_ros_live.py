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

"""A live rig over real DDS, as README 'Live rig' runs it: ``fake_rig`` (three free-running
cameras at 20 Hz, stamps jittered +-5 ms, C3 compressed, ground truth and empty-room frames
published) into a
``tracker_node`` given only ``cameras`` and ``transport``; no bag player, no lock-step."""

import sys

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TransformStamped
from ros_testing import Probe, Process, diagnostic_values, make_synthetic_bag, node_command
from ros_testing import stamp_ns as msg_stamp_ns

from hppf_ros.bench.node import thread_cpu_s
from hppf_ros.data.messages import pose_array_to_joints
from hppf_ros.ros import qos
from hppf_ros.ros.fake_rig import frame_index, stamps_ns

JOINTS = "/hppf_tracker/joints"
TRUTH = "/ground_truth/joints"
CAMERAS = "[/rig/c1/color/image_raw, /rig/c2/color/image_raw, /rig/c3/color/image_raw]"
ANSWERS = 30


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    return make_synthetic_bag(tmp_path_factory.mktemp("live"), seconds=1.5, cameras=3)


def test_rig_stamps_jitter_per_camera_and_frames_go_forth_and_back():
    rng = np.random.default_rng(0)
    stamps = np.array([stamps_ns(10**18, 3, 5_000_000, rng) for _ in range(200)]) - 10**18
    assert np.abs(stamps).max() <= 5_000_000 and stamps.std() > 2_000_000
    assert (stamps[:, 0] != stamps[:, 1]).all()  # each camera its own
    assert [frame_index(t, 3) for t in range(7)] == [0, 1, 2, 1, 0, 1, 2]


def test_free_running_rig_is_tracked_by_a_node_given_only_its_cameras(bag, tmp_path):
    probe = Probe("live_probe")
    probe.subscribe(PoseArray, JOINTS)
    probe.subscribe(PoseArray, TRUTH)
    probe.subscribe(DiagnosticArray, "/diagnostics")
    rig = Process([sys.executable, "-m", "hppf_ros.ros.fake_rig", str(bag), "--compressed",
                   "C3", "--ground-truth", "--backgrounds"], tmp_path / "rig.log")
    node = Process(node_command("--ros-args", "-p", f"cameras:={CAMERAS}",
                                "-p", "transport.rig_c3_color:=compressed"),
                   tmp_path / "node.log")
    try:
        answered = probe.wait_for(lambda m: len(m[JOINTS]) >= ANSWERS, 45)
        # /diagnostics is periodic (1 s): wait for a report that has seen those sets
        probe.wait_for(lambda m: m["/diagnostics"] and int(diagnostic_values(
            m["/diagnostics"][-1]).get("sync.complete_sets", "0")) >= ANSWERS, 5)
        values = diagnostic_values(probe.got("/diagnostics")[-1])
        threads = thread_cpu_s(node.proc.pid)
    finally:
        node_code = node.stop()
        rig_code = rig.stop()
        probe.close()
    log = node.output()
    assert answered, log
    assert node_code == 0 and rig_code == 0, (log, rig.output())
    assert "rig_c3_color: /rig/c3/color/image_raw/compressed + /rig/c3/color/camera_info" in log
    assert "(approximate sync)" in log
    assert "fake_rig: cameras:=" + CAMERAS in rig.output()
    truth = {msg_stamp_ns(m): pose_array_to_joints(m, TRUTH) for m in probe.got(TRUTH)}
    errors_mm = []
    # the probe may hear the rig's ground truth later than the node does (discovery): the
    # answers before the first truth it heard are not scored
    scored = [a for a in probe.got(JOINTS) if msg_stamp_ns(a) >= min(truth)]
    assert len(scored) >= ANSWERS - 10, (len(scored), len(probe.got(JOINTS)))
    for answer in scored:
        stamp = msg_stamp_ns(answer)
        assert stamp in truth  # the set's stamp is C1's, as the rig stamped it
        got = pose_array_to_joints(answer, JOINTS)
        errors_mm.append(float(np.linalg.norm(got - truth[stamp], axis=1).mean() * 1e3))
    print("live rig: answers", len(errors_mm), "mean joint error [mm] median",
          round(float(np.median(errors_mm)), 1), "max", round(max(errors_mm), 1))
    print("diagnostics:", values)
    print("per answer [mm]:", [round(e) for e in errors_mm])
    assert values["cameras.missing"] == "" and int(values["sync.complete_sets"]) >= ANSWERS
    assert "initialised from ground truth" in log
    # the worker's own time per step is reported beside the latency it is part of
    assert 0.0 < float(values["step_ms.p50"]) <= float(values["latency_ms.max"])
    # the executor and the worker carry kernel thread names, and both have worked
    assert threads["hppf_worker"] > 0.0 and threads["hppf_executor"] > 0.0, threads
    # Tracked, not just answered: the node takes the newest set and drops the rest, so it
    # steps over several 50 ms frames at a time (measured: median 91 mm, 14 of 55 sets).
    assert float(np.median(errors_mm)) < 150.0, errors_mm


def test_a_camera_calibrated_late_is_left_out_then_joins_the_tracked_body(bag, tmp_path):
    """The node does not hear C3's extrinsics (remapped away, /tf_static too) until the
    test hands them over: it tracks on C1 and C2, counting C3 left out, then takes C3 in
    without a new body."""
    late = "/late/c3/extrinsics"
    probe = Probe("late_probe")
    probe.subscribe(PoseArray, JOINTS)
    probe.subscribe(PoseArray, TRUTH)
    probe.subscribe(DiagnosticArray, "/diagnostics")
    probe.subscribe(TransformStamped, "/rig/c3/color/extrinsics", qos.LATCHED_QOS)
    rig = Process([sys.executable, "-m", "hppf_ros.ros.fake_rig", str(bag), "--ground-truth",
                   "--backgrounds"], tmp_path / "rig.log")
    node = Process(node_command("--ros-args", "-p", f"cameras:={CAMERAS}",
                                "-r", f"/rig/c3/color/extrinsics:={late}",
                                "-r", "/tf_static:=/late/tf_static"),
                   tmp_path / "node.log")

    def diag(m, key):
        last = m["/diagnostics"][-1] if m["/diagnostics"] else None
        return int(diagnostic_values(last).get(key, "0")) if last is not None else 0

    try:
        before = probe.wait_for(lambda m: len(m[JOINTS]) >= 10
                                and diag(m, "cameras.left_out") >= 10, 60)
        values_before = diagnostic_values(probe.got("/diagnostics")[-1])
        answers_before = len(probe.got(JOINTS))
        assert probe.wait_for(lambda m: m["/rig/c3/color/extrinsics"], 10)
        handover = probe.publisher(TransformStamped, late, qos.LATCHED_QOS)
        handover.publish(probe.got("/rig/c3/color/extrinsics")[-1])
        joined = probe.wait_for(lambda m: diag(m, "cameras_added") >= 1
                                and len(m[JOINTS]) >= answers_before + 10, 60)
        values = diagnostic_values(probe.got("/diagnostics")[-1])
    finally:
        node_code = node.stop()
        rig_code = rig.stop()
        probe.close()
    log = node.output()
    print("before:", values_before)
    print("after:", values)
    assert before and joined, log
    assert node_code == 0 and rig_code == 0, (log, rig.output())
    assert int(values_before["left_out.extrinsics.transform"]) >= 10
    assert ("/rig/c3/color/extrinsics: field 'transform': no extrinsics" in log
            and "(camera left out of frame set" in log), log
    # C3 is taken into the body being tracked: no new initialisation, id or loss (on two
    # 164x122 cameras a loss before the hand-over happened in 1 of 12 runs: that is the
    # two cameras' depth, not the join)
    assert values["cameras_added"] == "1", (values, log)
    for key in ("initialisations", "track_losses", "body_id"):
        assert values[key] == values_before[key], (key, values, log)
    left_out_after = int(values["left_out.extrinsics.transform"])
    truth = {msg_stamp_ns(m): pose_array_to_joints(m, TRUTH) for m in probe.got(TRUTH)}
    errors_mm = [float(np.linalg.norm(pose_array_to_joints(a, JOINTS) - truth[msg_stamp_ns(a)],
                                      axis=1).mean() * 1e3)
                 for a in probe.got(JOINTS)[answers_before:] if msg_stamp_ns(a) in truth]
    before_mm = [float(np.linalg.norm(pose_array_to_joints(a, JOINTS) - truth[msg_stamp_ns(a)],
                                      axis=1).mean() * 1e3)
                 for a in probe.got(JOINTS)[:answers_before] if msg_stamp_ns(a) in truth]
    print("before the join [mm]:", [round(e) for e in before_mm])
    print("after the join [mm]:", [round(e) for e in errors_mm], "left out", left_out_after)
    assert len(errors_mm) >= 10 and float(np.median(errors_mm)) < 150.0, errors_mm
