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

"""``tracker_node`` and ``bag_player`` end cleanly on SIGINT and SIGTERM, and refuse bad input.

Real console scripts over real DDS: a looping player replays a synthetic bag into a tracking
node; the node is signalled once it has published ``~/joints`` (its worker is stepping), then
the player, still replaying. Both must exit 0 with nothing of what rclpy's own signal handling
printed (tracebacks, dead-context publish errors, a tracker failure logged at shutdown).
"""

import signal

import pytest
from geometry_msgs.msg import PoseArray
from ros_testing import Probe, Process, console_script, shared_synthetic_bag

JOINTS = "/hppf_tracker/joints"
#: What the node and the player printed when rclpy's handler shut the context down under them.
SHUTDOWN_FAILURES = ("Traceback", "context is invalid", "Failed to publish", "tracker failed")


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    return shared_synthetic_bag(tmp_path_factory)


def failures(output: str) -> list[str]:
    return [text for text in SHUTDOWN_FAILURES if text in output]


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=lambda s: s.name)
def test_tracking_node_and_replaying_player_exit_0_on_signal(bag, signum, tmp_path):
    probe = Probe(f"shutdown_probe_{signum.name.lower()}")
    probe.subscribe(PoseArray, JOINTS)
    node = Process(console_script("tracker_node", "--ros-args", "-p", "particles:=40"),
                   tmp_path / "node.log")
    player = Process(console_script("bag_player", str(bag), "--loop", "--linger", "0"),
                     tmp_path / "player.log")
    try:
        # (a node that died at start-up ends the wait at once, with its output)
        assert probe.wait_for(lambda m: len(m[JOINTS]) >= 1 or node.proc.poll() is not None,
                              timeout=90) and probe.got(JOINTS), node.output() + player.output()
        assert node.send(signum) == 0, node.output()
        assert player.proc.poll() is None, player.output()  # --loop: still replaying
        assert player.send(signum) == 0, player.output()
    finally:
        node.stop()
        player.stop()
        probe.close()
    node_log, player_log = node.output(), player.output()
    assert failures(node_log) == [], node_log
    assert failures(player_log) == [], player_log
    assert "initialised from" in node_log
    assert f"; stopped by {signum.name}" in player_log


@pytest.mark.parametrize("argument, message", [
    ("body_id:=9bad", "tracker_node: error: body_id: '9bad' is not a ROS name token"),
    ("particles:=abc", "tracker_node: error: parameter 'particles': "),
])
def test_node_refuses_a_bad_parameter_with_one_line(argument, message, tmp_path):
    node = Process(console_script("tracker_node", "--ros-args", "-p", argument),
                   tmp_path / "node.log")
    assert node.wait(timeout=60) == 2, node.output()
    lines = node.output().strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(message), lines
