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

"""The launch file describes the player and the tracker (only where ``launch`` imports).

The ``launch`` / ``launch_ros`` packages have no pip wheel, so on the pip-only set-up this
module is skipped; on a ROS 2 install it loads the file the way ``ros2 launch`` does.
"""

import importlib.util
from pathlib import Path

import pytest

launch = pytest.importorskip("launch")
launch_ros = pytest.importorskip("launch_ros")

LAUNCH_FILE = Path(__file__).resolve().parents[1] / "launch" / "tracker.launch.py"


def test_launch_file_starts_the_tracker_and_the_player(monkeypatch):
    import ament_index_python.packages as index

    monkeypatch.setattr(index, "get_package_share_directory",
                        lambda name: str(LAUNCH_FILE.parents[1]))
    spec = importlib.util.spec_from_file_location("tracker_launch", LAUNCH_FILE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    description = module.generate_launch_description()
    arguments = {a.name for a in description.entities
                 if isinstance(a, launch.actions.DeclareLaunchArgument)}
    assert {"bag", "params_file", "rate", "lockstep", "use_sim_time", "rviz"} <= arguments
    nodes = [e for e in description.entities if isinstance(e, launch_ros.actions.Node)]
    assert "tracker_node" in [n.node_executable for n in nodes]
    context = launch.LaunchContext()
    for name, value in (("bag", "/tmp/some_bag"), ("rate", "0.5"), ("use_sim_time", "true"),
                        ("lockstep", "true"), ("loop", "false")):
        context.launch_configurations[name] = value
    (opaque,) = [e for e in description.entities
                 if isinstance(e, launch.actions.OpaqueFunction)]
    (player,) = opaque.execute(context)
    assert player.node_executable == "bag_player"
