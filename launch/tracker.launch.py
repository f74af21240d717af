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

"""Replay a bag into the tracker: ``ros2 launch hppf_ros tracker.launch.py bag:=BAG``.

Starts ``bag_player`` (with ``--clock`` when ``use_sim_time`` is true, ``--lockstep`` when
``lockstep`` is true) and ``tracker_node`` (node ``hppf_tracker``) with ``params_file``
(default: the installed ``config/tracker.yaml``), and RViz with ``config/hppf.rviz`` when
``rviz:=true``. Needs a full ROS 2 install (the ``launch`` packages have no pip wheel).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription

SHARE = get_package_share_directory("hppf_ros")


def _player(context, *args, **kwargs):
    """The bag_player node with the flags the launch arguments ask for."""
    def value(name):
        return LaunchConfiguration(name).perform(context)

    argv = [value("bag"), "--rate", value("rate")]
    if value("use_sim_time").lower() == "true":
        argv.append("--clock")
    if value("lockstep").lower() == "true":
        argv.append("--lockstep")
    if value("loop").lower() == "true":
        argv.append("--loop")
    return [Node(package="hppf_ros", executable="bag_player", name="hppf_bag_player",
                 arguments=argv, output="screen")]


def generate_launch_description():
    """Player + tracker (+ RViz)."""
    return LaunchDescription([
        DeclareLaunchArgument("bag", description="bag directory (from hppf humaneva2bag)"),
        DeclareLaunchArgument("params_file",
                              default_value=os.path.join(SHARE, "config", "tracker.yaml")),
        DeclareLaunchArgument("rate", default_value="1.0"),
        DeclareLaunchArgument("lockstep", default_value="true",
                              description="wait for the tracker after each frame set"),
        DeclareLaunchArgument("loop", default_value="false"),
        DeclareLaunchArgument("use_sim_time", default_value="false"),
        DeclareLaunchArgument("rviz", default_value="false"),
        Node(package="hppf_ros", executable="tracker_node", name="hppf_tracker",
             parameters=[LaunchConfiguration("params_file"),
                         {"use_sim_time": LaunchConfiguration("use_sim_time")}],
             output="screen"),
        OpaqueFunction(function=_player),
        Node(package="rviz2", executable="rviz2", name="rviz2",
             arguments=["-d", os.path.join(SHARE, "config", "hppf.rviz")],
             condition=IfCondition(LaunchConfiguration("rviz"))),
    ])
