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

"""The colcon-installed ``bag_player --lockstep`` and ``tracker_node`` track a synthetic bag.

Three real processes over real DDS: the installed player and node, found the way
``ros2 run`` finds them (ament index -> ``<prefix>/lib/hppf_ros``), and this test's rclpy
probe. Every frame set must come out, with its stamp and the REP-155 names, and the joints
must equal what ``hppf track`` computes offline from the same bag with the same YAML, both
using the Gaussian background model learnt from the bag's ``/<cam>/background`` frames.
"""

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from ros_testing import Probe, Process, diagnostic_values, shared_synthetic_bag, stamp_ns
from sensor_msgs.msg import JointState
from test_packaging import prefix, ros2run_executables, run_env, workspace  # noqa: F401
from visualization_msgs.msg import Marker, MarkerArray

from hppf_ros import rep155
from hppf_ros.data.bag.reader import BagReader

BODY_ID = "hppf0"
JOINTS = "/hppf_tracker/joints"


@pytest.fixture(scope="module")
def bag(tmp_path_factory) -> Path:
    return shared_synthetic_bag(tmp_path_factory)


@pytest.fixture(scope="module")
def params_file(tmp_path_factory) -> Path:
    """The default YAML with few particles, no loss handling, reliable inputs."""
    repo = Path(__file__).resolve().parents[1]
    doc = yaml.safe_load((repo / "config" / "tracker.yaml").read_text())
    p = doc["hppf_tracker"]["ros__parameters"]
    p["particles"] = 40
    p["filter"]["lost_frames"] = 1_000_000  # hppf track does not re-initialise on loss
    p["body_id"] = BODY_ID
    p["qos_overrides"] = {f"/{c}/{t}": {"subscription": {"reliability": "reliable"}}
                          for c in ("C1", "C2") for t in ("image_raw", "camera_info")}
    path = tmp_path_factory.mktemp("ros_integration") / "params.yaml"
    path.write_text(yaml.safe_dump(doc))
    return path


@pytest.fixture(scope="module")
def offline(bag, params_file, tmp_path_factory):
    """``hppf track`` on the same bag: {stamp: (joints (15, 3), joint_states message)}."""
    import subprocess
    import sys

    out = tmp_path_factory.mktemp("offline") / "result"
    run = subprocess.run(
        [str(Path(sys.executable).parent / "hppf"), "track", str(bag), "--config",
         str(params_file), "--body-id", BODY_ID, "--out", str(out), "--json",
         str(out.parent / "summary.json"), "--quiet"], capture_output=True, text=True,
        timeout=300)
    assert run.returncode == 0, run.stderr
    summary = json.loads((out.parent / "summary.json").read_text())
    assert summary["background_sources"] == {"C1": "bag", "C2": "bag"}
    with BagReader(out) as result:
        joints = {}
        for topic, _t, msg in result.messages([JOINTS, rep155.joint_states_topic(BODY_ID)]):
            entry = joints.setdefault(stamp_ns(msg), {})
            if topic == JOINTS:
                entry["joints"] = np.array([[p.position.x, p.position.y, p.position.z]
                                            for p in msg.poses])
            else:
                entry["names"] = list(msg.name)
                entry["positions"] = np.asarray(msg.position, float)
    return joints


def test_installed_player_and_node_track_every_frame_set(prefix, run_env, bag,  # noqa: F811
                                                          params_file, offline, tmp_path):
    exes = {p.name: p for p in ros2run_executables(prefix, "hppf_ros")}
    assert {"tracker_node", "bag_player"} <= set(exes)
    probe = Probe("integration_probe")
    states_topic = rep155.joint_states_topic(BODY_ID)
    for msg_type, topic in ((PoseArray, JOINTS), (JointState, states_topic),
                            (MarkerArray, "/hppf_tracker/markers"),
                            (DiagnosticArray, "/diagnostics")):
        probe.subscribe(msg_type, topic)
    node = Process([str(exes["tracker_node"]), "--ros-args", "--params-file", str(params_file),
                    "-p", "diagnostics_period_s:=0.2"], tmp_path / "node.log", env=run_env)
    # every set waits for its answer, however long: the installed package's first frame set
    # loads (or compiles) its numba loops, which at load 5-6 on the 2 cores once took the
    # player past its default 30 s wait (one lockstep timeout in a CI run)
    player = Process([str(exes["bag_player"]), str(bag), "--lockstep", "--lockstep-timeout",
                      "180"], tmp_path / "player.log",
                     env=run_env)
    try:
        assert player.wait(timeout=300) == 0, player.output()
        n = len(offline)
        assert n == 6
        assert probe.wait_for(lambda m: len(m[JOINTS]) >= n and len(m[states_topic]) >= n,
                              timeout=30), node.output()
        assert probe.wait_for(
            lambda m: any(diagnostic_values(d).get("frame_sets.processed") == str(n)
                          for d in m["/diagnostics"]), timeout=10), node.output()
    finally:
        assert node.stop() == 0, node.output()
        probe.close()
    assert "lockstep timeout" in player.output() and "0 lockstep timeout(s)" in player.output()

    joints = {stamp_ns(m): m for m in probe.got(JOINTS)}
    states = {stamp_ns(m): m for m in probe.got(states_topic)}
    assert sorted(joints) == sorted(offline) == sorted(states)
    for stamp, expected in offline.items():
        got = np.array([[p.position.x, p.position.y, p.position.z]
                        for p in joints[stamp].poses])
        np.testing.assert_allclose(got, expected["joints"], rtol=0, atol=1e-9)
        assert list(states[stamp].name) == expected["names"] == rep155.joint_names(BODY_ID)
        np.testing.assert_allclose(states[stamp].position, expected["positions"], rtol=0,
                                   atol=1e-9)
        assert joints[stamp].header.frame_id == "world"

    marker_arrays = probe.got("/hppf_tracker/markers")
    assert sorted(stamp_ns(a.markers[-1]) for a in marker_arrays) == sorted(offline)
    assert marker_arrays[0].markers[0].action == Marker.DELETEALL  # a new track starts clean
    keys = [{(m.ns, m.id) for m in a.markers if m.action == Marker.ADD} for a in marker_arrays]
    assert all(k == keys[0] for k in keys)
    assert keys[0] == {(f"{BODY_ID}/joints", 0), (f"{BODY_ID}/bones", 0)} | {
        (f"{BODY_ID}/parts", k) for k in range(10)}
    last = diagnostic_values(probe.got("/diagnostics")[-1])
    assert last["frame_sets.dropped"] == "0" and last["frame_sets.skipped"] == "0"
    assert last["cameras"] == "C1,C2" and last["body_id"] == BODY_ID
    assert last["sync.complete_sets"] == str(n)
    assert (last["background.C1"], last["background.C2"]) == ("gaussian (10 frames)",) * 2
