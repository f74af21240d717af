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

"""The tracker on live cameras or on a bag: ``ros2 launch hppf_ros tracker.launch.py``.

Live cameras (no ``bag``): ``cameras:='[/camera1/color/image_raw, /camera2/color/image_raw]'``
starts ``tracker_node`` (node ``hppf_tracker``) on those topics, with ``transport``,
``namespace``, ``remappings`` and ``params_file`` (default: the installed
``config/tracker.yaml``). With ``bag:=BAG`` it also starts ``bag_player`` (``--lockstep``
unless ``lockstep:=false``, ``--clock`` with ``use_sim_time:=true``). ``use_sim_time``
reaches every node, RViz (``rviz:=true``, ``rviz_config``) included.

Which nodes and with what is decided by ``hppf_ros.ros.launch_args.plan`` (plain Python,
tested without ``launch``, which has no pip wheel); this file only declares the arguments
and turns each planned node into a ``launch_ros`` ``Node``. A bad argument stops the
launch with one line naming it.
"""

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from hppf_ros.ros import launch_args
from launch import LaunchDescription


def _nodes(context, *args, **kwargs):
    """The planned nodes for the arguments as given (evaluated when the launch runs)."""
    given = {name: LaunchConfiguration(name).perform(context) for name in launch_args.ARGUMENTS}
    share = get_package_share_directory(launch_args.PACKAGE)
    return [Node(package=n.package, executable=n.executable, name=n.name,
                 namespace=n.namespace or None, arguments=list(n.arguments),
                 parameters=list(n.parameters), remappings=list(n.remappings),
                 output="screen")
            for n in launch_args.plan(given, share)]


def generate_launch_description():
    """The arguments of ``launch_args.ARGUMENTS`` and the nodes they plan."""
    return LaunchDescription([
        *(DeclareLaunchArgument(name, default_value=default, description=text)
          for name, (default, text) in launch_args.ARGUMENTS.items()),
        OpaqueFunction(function=_nodes),
    ])
