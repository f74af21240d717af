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

"""ament_python build of hppf_ros.

colcon runs ``setup.py install --prefix <install>``; ``setup.cfg`` sends the console scripts
to ``<prefix>/lib/hppf_ros`` where ``ros2 run hppf_ros <exe>`` looks for them. The pip ROS
wheels are deliberately *not* in ``install_requires``: on a real ROS 2 install they would
shadow the system rclpy. The Makefile installs them for the Python-only path.
"""

import os
from glob import glob

from setuptools import find_packages, setup

PACKAGE = "hppf_ros"


def _package_data_files() -> list[str]:
    """Shipped data inside the Python package (mocap clips, trained motion model)."""
    root = os.path.join(PACKAGE, "resources")
    files = []
    for dirpath, _dirnames, filenames in os.walk(root):
        for name in filenames:
            files.append(os.path.relpath(os.path.join(dirpath, name), PACKAGE))
    return files


setup(
    name=PACKAGE,
    version="0.1.0",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: _package_data_files()},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", glob("config/*.yaml") + glob("config/*.rviz")
         + [f"{PACKAGE}/resources/fastdds_profile.xml"]),
        (f"share/{PACKAGE}/launch", glob("launch/*.launch.py")),
    ],
    # Dependencies come from package.xml (rosdep) on a ROS install and from the Makefile's
    # requirements.txt on the Python-only path; pip metadata here would fight apt's cv2.
    install_requires=["setuptools"],
    zip_safe=False,
    maintainer="hppf_ros developers",
    maintainer_email="hppf_ros@example.org",
    description="HPPF markerless multi-camera body tracking for ROS 2",
    license="Apache-2.0",
    entry_points={
        "console_scripts": [
            "hppf = hppf_ros.cli:main",
            "tracker_node = hppf_ros.ros.tracker_node:main",
            "bag_player = hppf_ros.ros.bag_player:main",
            "fake_rig = hppf_ros.ros.fake_rig:main",
        ],
    },
)
