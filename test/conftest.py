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

"""Test-session set-up shared by every test.

Each pytest session talks DDS on a domain of its own and only on loopback, so parallel
runs (two developers, CI next to a session) never see each other's topics. Under
pytest-xdist (``make test`` runs two workers) every worker takes a domain of its own, offset
from the session's, so that two ROS tests running at once never see each other's nodes.
"""

import os
import random
import sys

import pytest

#: Domains handed out here: 1..DOMAINS (ROS 2 recommends 0..101 on Linux; 0 is the default
#: a developer's own nodes use).
DOMAINS = 100

_session_domain = int(os.environ.setdefault(
    "ROS_DOMAIN_ID", str(random.SystemRandom().randint(1, DOMAINS))))
_worker = os.environ.get("PYTEST_XDIST_WORKER", "")
if _worker.startswith("gw"):
    _count = max(1, int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1")))
    _offset = int(_worker[2:]) * (DOMAINS // _count)
    os.environ["ROS_DOMAIN_ID"] = str(1 + (_session_domain - 1 + _offset) % DOMAINS)
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
os.environ.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")


@pytest.fixture(autouse=True, scope="module")
def _stop_leftover_processes():
    """After each module, stop the ROS processes its tests started and did not stop.

    Module scope: module fixtures keep a node running across their module's tests. Only
    modules that imported ``ros_testing`` can have started any.
    """
    yield
    ros_testing = sys.modules.get("ros_testing")
    if ros_testing is not None:
        ros_testing.Process.stop_leftovers()


#: Test files that take tens of seconds each (real ROS processes over DDS, benchmarks'
#: subprocesses, linters over the tree), by name prefix: collected first, so that the two
#: xdist workers (``--dist loadfile`` hands out files in collection order) start on them
#: and end on the short files instead of one worker finishing a long file alone.
LONG_FILES = ("test_ros_", "test_bench_", "test_demo", "test_flake8", "test_cli_refusals")


def pytest_collection_modifyitems(items):
    """Long files first, every file's tests kept together and in their order."""
    def long_first(item):
        return 0 if os.path.basename(str(item.fspath)).startswith(LONG_FILES) else 1

    items.sort(key=long_first)
