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

"""Copyright and license headers through ament_copyright (ROS package template test).

ament_copyright has no pip wheel, so this runs only on a real ROS install (rosdep installs
it as a test_depend); elsewhere the module is skipped at import.
"""

import pytest

ament_copyright_main = pytest.importorskip("ament_copyright.main")

from lint_style import LINT_PATHS, REPO  # noqa: E402


@pytest.mark.copyright
def test_copyright(monkeypatch):
    monkeypatch.chdir(REPO)
    rc = ament_copyright_main.main(argv=LINT_PATHS)
    assert rc == 0, "Found files without a copyright and license notice (listed above)"
