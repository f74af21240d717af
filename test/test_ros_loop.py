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

"""A looping lock-step replay into the node: one clean re-initialisation per pass, no loss.

Real processes over real DDS: ``bag_player --lockstep --loop`` on a 6-frame-set synthetic
bag, the node from the source tree with the default loss handling, and this test's probe.
Each pass's stamps jump back to the bag's start; the node must answer every frame set of
every pass, restart once per wrap and never report a track loss.
"""

import re

import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from ros_testing import (
    Probe,
    Process,
    diagnostic_values,
    node_command,
    player_command,
    shared_synthetic_bag,
    stamp_ns,
)

JOINTS = "/hppf_tracker/joints"
PASSES = 3


def passes(stamps: list[int]) -> list[list[int]]:
    """The answered stamps split where they go back in time (one list per pass)."""
    out: list[list[int]] = []
    for s in stamps:
        if not out or s < out[-1][-1]:
            out.append([])
        out[-1].append(s)
    return out


def test_looping_lockstep_replay_restarts_once_per_pass(tmp_path, tmp_path_factory):
    bag = shared_synthetic_bag(tmp_path_factory)
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({"hppf_tracker": {"ros__parameters": {
        "particles": 40, "diagnostics_period_s": 0.2,
        "qos_overrides": {f"/{c}/{t}": {"subscription": {"reliability": "reliable"}}
                          for c in ("C1", "C2") for t in ("image_raw", "camera_info")}}}}))
    probe = Probe("loop_probe")
    probe.subscribe(PoseArray, JOINTS)
    probe.subscribe(DiagnosticArray, "/diagnostics")
    node = Process(node_command("--ros-args", "--params-file", str(params)),
                   tmp_path / "node.log")
    assert probe.wait_matched(JOINTS, 60), node.output()
    player = Process(player_command(str(bag), "--lockstep", "--loop", "--linger", "0"),
                     tmp_path / "player.log")
    try:
        # the first set of pass PASSES + 1 is answered: PASSES passes are complete
        assert probe.wait_for(lambda m: len(passes([stamp_ns(j) for j in m[JOINTS]]))
                              > PASSES, timeout=50), node.output()
        assert player.stop() == 0, player.output()
        replayed = int(re.search(r"(\d+) frame set\(s\) replayed", player.output()).group(1))
        assert probe.wait_for(lambda m: len(m[JOINTS]) >= replayed, timeout=10), node.output()
        assert probe.wait_for(lambda m: diagnostic_values(m["/diagnostics"][-1]).get(
            "frame_sets.processed") == str(replayed), timeout=10), node.output()
        last = diagnostic_values(probe.got("/diagnostics")[-1])
    finally:
        player.stop()
        assert node.stop() == 0, node.output()
        probe.close()

    answered = passes([stamp_ns(j) for j in probe.got(JOINTS)])
    n = len(answered)
    assert n > PASSES and sum(map(len, answered)) == replayed
    bag_stamps = answered[0]
    assert len(bag_stamps) == 6
    assert all(p == bag_stamps for p in answered[:-1])      # every set of every full pass
    assert answered[-1] == bag_stamps[:len(answered[-1])]   # the stopped pass, from its start
    assert (last["restarts"], last["initialisations"], last["track_losses"]) == (
        str(n - 1), str(n), "0")
    assert (last["frame_sets.dropped"], last["frame_sets.skipped"]) == ("0", "0")
    assert last["state"] == "tracking"
