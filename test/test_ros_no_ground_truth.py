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

"""The node tracks a bag with no ground truth at all, from the images alone, over real DDS.

A synthetic 4-camera walk whose first 0.25 s show the empty room (``hppf synth --absent``),
converted by ``hppf humaneva2bag`` and then stripped of ``/ground_truth/joints`` (the
truth is kept aside, read from the unstripped bag, for scoring only). ``bag_player
--lockstep`` replays it into the node started with its default parameters: the node must
search (no body, an empty ``~/joints`` for each frame set, ``searching`` on
``/diagnostics``), detect the subject once it walks in, and track it.
"""

import numpy as np
import pytest
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from ros_testing import (
    VENV_BIN,
    Probe,
    Process,
    diagnostic_values,
    node_command,
    player_command,
    stamp_ns,
)
from rosbags.rosbag2 import Reader, StoragePlugin, Writer

from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.bag.topics import GROUND_TRUTH_JOINTS

JOINTS = "/hppf_tracker/joints"
#: The subject is out of view over [0, ABSENT_S) of sequence time.
ABSENT_S = 0.25
#: Frame sets after the subject's return within which the node must have locked.
LOCK_WITHIN = 5
#: Mean joint error over the tracked frame sets, mm (measured 45.9 mean, 56.1 max over the
#: 18 tracked sets since the body length leaves out the ankles' height; 55.8 and 75.8
#: before; the detection-started tracker is ~2x the ground-truth-started one).
ERROR_BOUND_MM = 70.0


def strip_ground_truth(src, dst) -> None:
    """Copy the bag ``src`` to ``dst`` without ``/ground_truth/joints`` (recorded bytes)."""
    with Reader(src) as reader:
        writer = Writer(dst, version=9, storage_plugin=StoragePlugin.MCAP)
        writer.open()
        try:
            kept = {c.id: writer.add_connection(
                c.topic, c.msgtype, msgdef=c.msgdef.data, rihs01=c.digest,
                offered_qos_profiles=c.ext.offered_qos_profiles)
                for c in reader.connections if c.topic != GROUND_TRUTH_JOINTS}
            for c, t, raw in reader.messages(
                    connections=[c for c in reader.connections if c.id in kept]):
                writer.write(kept[c.id], t, raw)
        finally:
            writer.close()


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """(the bag without ground truth, {stamp: true joints (15, 3)}, stamps without the subject)."""
    import subprocess

    root = tmp_path_factory.mktemp("ros_no_ground_truth")
    for cmd in (
        ["synth", "--clip", "cmu_07_01_walk", "--out", str(root / "synth"), "--seconds",
         "1.2", "--cameras", "4", "--width", "328", "--height", "245", "--absent",
         f"0:{ABSENT_S}"],
        ["humaneva2bag", str(root / "synth"), "--subject", "S2", "--action", "Combo",
         "--trial", "1", "--out", str(root / "full"), "--no-progress"],
    ):
        out = subprocess.run([str(VENV_BIN / "hppf"), *cmd], capture_output=True, text=True,
                             timeout=180)
        assert out.returncode == 0, f"hppf {cmd[0]}:\n{out.stdout}\n{out.stderr}"
    with BagReader(root / "full") as full:
        truth = full.ground_truth()
        stamps = sorted(stamp_ns(m) for _, _, m in full.messages(["/C1/image_raw"]))
    strip_ground_truth(root / "full", root / "bare")
    with BagReader(root / "bare") as bare:
        assert not bare.has_ground_truth
    absent = [s for s in stamps if s not in truth]
    assert len(stamps) == 24 and len(absent) == 5 and absent == stamps[:5]
    return root / "bare", truth, stamps


def test_the_node_searches_then_locks_and_tracks_without_ground_truth(bags, tmp_path):
    bag, truth, stamps = bags
    probe = Probe("no_ground_truth_probe")
    probe.subscribe(PoseArray, JOINTS)
    probe.subscribe(DiagnosticArray, "/diagnostics")
    node = Process(node_command(), tmp_path / "node.log")       # default parameters
    assert probe.wait_matched(JOINTS, 60), node.output()
    player = Process(player_command(str(bag), "--lockstep"), tmp_path / "player.log")
    try:
        assert player.wait(timeout=240) == 0, player.output() + node.output()
        assert probe.wait_for(lambda m: len(m[JOINTS]) >= len(stamps), timeout=30), \
            node.output()
        assert probe.wait_for(lambda m: diagnostic_values(m["/diagnostics"][-1]).get(
            "frame_sets.processed", "0") != "0", timeout=10), node.output()
    finally:
        assert node.stop() == 0, node.output()
        probe.close()
    assert "0 lockstep timeout(s)" in player.output(), player.output()

    answers = {stamp_ns(m): m for m in probe.got(JOINTS)}
    assert sorted(answers) == stamps                         # every frame set answered
    empty = [s for s in stamps if not answers[s].poses]
    tracked = [s for s in stamps if answers[s].poses]
    # nobody while the room is empty; locked within LOCK_WITHIN sets of the return
    assert set(stamps[:5]) <= set(empty)
    assert tracked and tracked[0] in stamps[5:5 + LOCK_WITHIN]
    assert tracked == stamps[stamps.index(tracked[0]):]      # and tracked from then on
    diags = [diagnostic_values(d) for d in probe.got("/diagnostics")]
    # /diagnostics comes once a second and the searching sets can pass between two reports:
    # the counters below show the search (5+ attempts that found nobody) either way
    last = diags[-1]
    assert last["state"] == "tracking" and last["track_losses"] == "0"
    assert int(last["skipped.detection.none"]) >= 5
    assert int(last["detections"]) >= 6
    assert 0.0 < float(last["detection_s.mean"]) < 30.0
    errors = np.array([1000 * np.linalg.norm(
        np.array([[p.position.x, p.position.y, p.position.z] for p in answers[s].poses])
        - truth[s], axis=-1).mean() for s in tracked])
    print(f"\nno ground truth: searching {len(empty)} set(s), locked at set "
          f"{stamps.index(tracked[0])} (subject from set 5), {len(tracked)} tracked: mean "
          f"{errors.mean():.1f} mm, first {errors[0]:.1f}, max {errors.max():.1f}; "
          f"detections {last['detections']}, detection_s.mean {last['detection_s.mean']}, "
          f"skipped.detection.none {last['skipped.detection.none']}, "
          f"skipped.detection.busy {last['skipped.detection.busy']}, "
          f"skipped.detection.heading {last['skipped.detection.heading']}")
    assert errors.mean() < ERROR_BOUND_MM
