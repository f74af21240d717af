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

"""The real tracker_node console script refuses bad -p overrides with one line, exit 2.

rclpy itself refuses a value outside the declared descriptor range (particles:=1); the
configuration check refuses what ROS ranges cannot say (survival's open end at 0) and
strings outside their choices. Each way must end in one line naming the parameter.
"""

import subprocess

import pytest
from ros_testing import VENV_BIN, env_with


@pytest.mark.parametrize(("override", "expected"), [
    ("particles:=1", "tracker_node: error: parameter 'particles': got 1, expected a value "
                     "in [2, 100000]"),
    ("filter.survival:=0.0", "tracker_node: error: parameters of node hppf_tracker: "
                             "filter.survival: got 0.0, expected a value in (0, 1]"),
    ("algorithm:=foo", "tracker_node: error: parameters of node hppf_tracker: algorithm: "
                       "got 'foo', expected one of hppf, apf, sir"),
    ("filter.lost_frame:=3", "tracker_node: error: parameters of node hppf_tracker: unknown "
                             "configuration key 'filter.lost_frame' (did you mean "
                             "'filter.lost_frames'?)"),
])
def test_bad_override_is_one_line_and_exit_status_2(override, expected):
    out = subprocess.run([str(VENV_BIN / "tracker_node"), "--ros-args", "-p", override],
                         capture_output=True, text=True, timeout=60, env=env_with())
    assert out.returncode == 2, out.stderr
    assert "Traceback" not in out.stderr + out.stdout
    assert out.stderr.strip().splitlines() == [expected]
