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

"""What ``tracker.launch.py`` starts: ``launch_args.plan`` everywhere, the launch file itself
where ``launch`` imports (it has no pip wheel), and the planned bag-mode nodes run with
``use_sim_time:=true`` as real processes over real DDS."""

import importlib.util
import subprocess
import sys
from pathlib import Path

import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from ros_testing import Probe, Process, make_synthetic_bag, stamp_ns
from rosgraph_msgs.msg import Clock

from hppf_ros.data.bag.reader import BagReader
from hppf_ros.ros import launch_args, qos
from hppf_ros.ros.launch_args import LaunchArgError, plan

ROOT = Path(__file__).resolve().parents[1]
LAUNCH_FILE = ROOT / "launch" / "tracker.launch.py"
SHARE = str(ROOT)
LIVE = {"cameras": "[/rig/c1/color/image_raw, /rig/c2/color/image_raw]",
        "transport": "{rig_c2_color: compressed}"}


def by_executable(nodes):
    return {n.executable: n for n in nodes}


def test_live_cameras_start_the_tracker_alone_with_their_parameters():
    nodes = plan({**LIVE, "namespace": "lab", "remappings": "/diagnostics:=/lab/diagnostics",
                  "rviz": "true"}, SHARE)
    assert [n.executable for n in nodes] == ["tracker_node", "rviz2"]  # no player
    tracker, rviz = nodes
    assert tracker.namespace == "/lab" and tracker.name == "hppf_tracker"
    params_file, values = tracker.parameters
    assert params_file == f"{SHARE}/config/tracker.yaml"
    assert values == {"use_sim_time": False,
                      "cameras": ["/rig/c1/color/image_raw", "/rig/c2/color/image_raw"],
                      "transport.rig_c2_color": "compressed"}
    assert tracker.remappings == (("/diagnostics", "/lab/diagnostics"),)
    # RViz's displays follow the tracker into its namespace, one remapping per topic.
    assert ("/hppf_tracker/markers", "/lab/hppf_tracker/markers") in rviz.remappings
    assert len(rviz.remappings) == 5  # markers + the four overlays of config/hppf.rviz
    assert rviz.arguments == ("-d", f"{SHARE}/config/hppf.rviz")
    assert tracker.command()[:5] == ["ros2", "run", "hppf_ros", "tracker_node", "--ros-args"]
    assert "cameras:=[/rig/c1/color/image_raw, /rig/c2/color/image_raw]" in tracker.command()


def test_use_sim_time_reaches_every_node_and_the_bag_player_publishes_clock():
    nodes = by_executable(plan({"bag": "/data/walk", "use_sim_time": "true", "rviz": "true",
                                "rate": "0.5", "loop": "true"}, SHARE))
    assert set(nodes) == {"tracker_node", "bag_player", "rviz2"}
    for node in nodes.values():
        assert {"use_sim_time": True}.items() <= node.parameters[-1].items(), node
    assert nodes["bag_player"].arguments == (
        "/data/walk", "--rate", "0.5", "--clock", "--lockstep", "--lockstep-topic",
        "/hppf_tracker/joints", "--loop")
    wall = by_executable(plan({"bag": "/data/walk", "lockstep": "false"}, SHARE))
    assert wall["bag_player"].arguments == ("/data/walk", "--rate", "1.0")
    assert wall["tracker_node"].parameters[-1] == {"use_sim_time": False}


def test_a_namespaced_tracker_is_waited_for_on_its_own_joints():
    nodes = by_executable(plan({"bag": "b", "namespace": "/lab/", "cameras":
                                "[/C1/image_raw, /C2/image_raw]"}, SHARE))
    assert nodes["tracker_node"].namespace == "/lab"
    assert "/lab/hppf_tracker/joints" in nodes["bag_player"].arguments


@pytest.mark.parametrize(("given", "line"), [
    ({"use_sim_time": "maybe"}, "use_sim_time: 'maybe' is not true or false"),
    ({"rate": "2"}, "rate: only with a bag"),
    ({"bag": "b", "rate": "0"}, "rate: '0' is not a number > 0"),
    ({"cameras": "[foo/bar/baz]"}, "cameras: 'foo/bar/baz' is neither a camera namespace"),
    ({"cameras": "[/a/image_raw, /a/image_raw]"}, "cameras: '/a/image_raw' and another entry "
                                                  "both name camera 'a'"),
    ({"cameras": "{a: 1}"}, "cameras: '{a: 1}' is not a YAML list"),
    ({"transport": "{a: jpeg}"}, "transport: camera 'a': 'jpeg' is not one of"),
    ({"remappings": "/a:/b"}, "remappings: '/a:/b' is not 'from:=to'"),
    ({"namespace": "1lab"}, "namespace: '1lab' is not a ROS namespace"),
    ({"bag": "b", "namespace": "lab"}, "namespace: with a bag"),
    ({"bags": "b"}, "bags: no such launch argument"),
])
def test_bad_arguments_are_refused_naming_the_argument(given, line):
    with pytest.raises(LaunchArgError) as err:
        plan(given, SHARE)
    assert str(err.value).startswith(line) and "\n" not in str(err.value)


def test_the_commands_of_a_launch_print_and_a_bad_argument_exits_2():
    run = [sys.executable, "-m", "hppf_ros.ros.launch_args"]
    ok = subprocess.run([*run, "bag:=/data/walk", "use_sim_time:=true"], capture_output=True,
                        text=True, timeout=60)
    assert ok.returncode == 0, ok.stderr
    lines = ok.stdout.splitlines()
    assert len(lines) == 2 and lines[1].startswith("ros2 run hppf_ros bag_player /data/walk")
    assert "-p use_sim_time:=true" in lines[0] and "--clock" in lines[1]
    bad = subprocess.run([*run, "use_sim_time:=maybe"], capture_output=True, text=True,
                         timeout=60)
    assert bad.returncode == 2 and bad.stdout == ""
    assert bad.stderr == "launch_args: error: use_sim_time: 'maybe' is not true or false\n"


def test_launch_file_plans_the_same_nodes():
    launch = pytest.importorskip("launch")
    launch_ros = pytest.importorskip("launch_ros")
    import ament_index_python.packages as index

    original = index.get_package_share_directory
    index.get_package_share_directory = lambda name: SHARE
    try:
        spec = importlib.util.spec_from_file_location("tracker_launch", LAUNCH_FILE)
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
        description = module.generate_launch_description()
        declared = {a.name for a in description.entities
                    if isinstance(a, launch.actions.DeclareLaunchArgument)}
        assert declared == set(launch_args.ARGUMENTS)
        context = launch.LaunchContext()
        for name, (default, _) in launch_args.ARGUMENTS.items():
            context.launch_configurations[name] = default
        context.launch_configurations.update(bag="/tmp/some_bag", use_sim_time="true")
        (opaque,) = [e for e in description.entities
                     if isinstance(e, launch.actions.OpaqueFunction)]
        nodes = opaque.execute(context)
    finally:
        index.get_package_share_directory = original
    assert all(isinstance(n, launch_ros.actions.Node) for n in nodes)
    assert [n.node_executable for n in nodes] == ["tracker_node", "bag_player"]


# ------------------------------------------------------------ the planned nodes, for real

def test_planned_bag_nodes_under_use_sim_time_track_every_set_on_the_bag_clock(tmp_path):
    """Tracker and player as the launch plans them with ``use_sim_time:=true``: lock-step
    does not stall, every frame set is answered, and the node's clock is the bag's."""
    bag = make_synthetic_bag(tmp_path, seconds=0.5)
    with BagReader(bag) as reader:
        stamps = sorted({stamp_ns(m) for _t, _b, m in reader.messages(["/C1/image_raw"])})
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({"hppf_tracker": {"ros__parameters": {
        "particles": 60, "diagnostics_period_s": 0.2}}}))
    nodes = by_executable(plan({"bag": str(bag), "use_sim_time": "true",
                                "params_file": str(params)}, SHARE))
    probe = Probe("launch_probe")
    probe.subscribe(PoseArray, "/hppf_tracker/joints")
    probe.subscribe(DiagnosticArray, "/diagnostics")
    probe.subscribe(Clock, "/clock", qos.CLOCK_QOS)
    tracker = Process(nodes["tracker_node"].command(
        [sys.executable, "-m", "hppf_ros.ros.tracker_node"]), tmp_path / "node.log")
    try:
        player = Process(nodes["bag_player"].command(
            [sys.executable, "-m", "hppf_ros.ros.bag_player"]), tmp_path / "player.log")
        assert player.wait(120) == 0, player.output()
        assert probe.wait_for(lambda m: len(m["/hppf_tracker/joints"]) >= len(stamps), 10)
        probe.wait_for(lambda m: False, 0.5)  # a /diagnostics on the paused clock
    finally:
        code = tracker.stop()
        probe.close()
    assert code == 0, tracker.output()
    assert f"{len(stamps)} frame set(s) replayed, 0 lockstep timeout(s)" in player.output()
    assert sorted(stamp_ns(j) for j in probe.got("/hppf_tracker/joints")) == stamps
    clock = [c.clock.sec * 10**9 + c.clock.nanosec for c in probe.got("/clock")]
    assert clock and stamps[0] - 10**9 < min(clock) and max(clock) <= stamps[-1] + 10**9
    # The node's /diagnostics are stamped on its ROS clock: the bag's time, not the wall's.
    diag = [stamp_ns(d) for d in probe.got("/diagnostics")]
    assert diag and all(stamps[0] - 10**9 < s <= stamps[-1] + 10**9 for s in diag[-3:]), diag
