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

"""Full-size images reach the node over DDS with no set-up; the user's DDS settings win.

The real console scripts, started as a user starts them in two shells: an environment
without any Fast DDS variable, four 656x490 cameras (964 KB per image, more than Fast DDS's
default 512 KB shared-memory segment). With the user's own choice of Fast DDS's default
transports the images do not arrive, and the node's warning says why.
"""

import os
import re
import time

import pytest
from ros_testing import Process, console_script

from hppf_ros.data.synth.cache import default_sequence
from hppf_ros.demo import convert
from hppf_ros.ros import dds

PROFILE = dds.shipped_profile()


def clean_env(**extra: str) -> dict[str, str]:
    """This session's environment without any Fast DDS / hppf DDS setting (ROS_DOMAIN_ID kept)."""
    env = {k: v for k, v in os.environ.items()
           if not k.startswith(("FASTDDS_", "FASTRTPS_", "RMW_FASTRTPS_", "HPPF_DDS_"))}
    env.update(extra)
    return env


def wait_for_line(process: Process, pattern: str, timeout_s: float) -> str | None:
    """The first output line of ``process`` matching ``pattern``; None at its exit or timeout."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        found = re.search(pattern, process.output())
        if found or process.proc.poll() is not None:
            return found[0] if found else None
        time.sleep(0.5)
    return None


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """The default sequence's first 10 frame sets (0.5 s; four 656x490 cameras), as a bag.

    The sequence is rendered once per checkout and shared with the other tests; a sequence
    of its own took ~30 s to render.
    """
    bag = tmp_path_factory.mktemp("dds") / "bag"
    convert(default_sequence(), bag, 9)
    return bag


def test_every_frame_set_is_tracked_with_no_dds_setup(bag, tmp_path):
    env = clean_env()
    node = Process(console_script("tracker_node", "--ros-args", "-p", "particles:=40"),
                   tmp_path / "node.log", env=env, cwd=tmp_path)
    player = Process(console_script("bag_player", str(bag), "--lockstep", "--linger", "0"),
                     tmp_path / "player.log", env=env, cwd=tmp_path)
    try:
        assert player.wait(timeout=120) == 0, player.output() + node.output()
    finally:
        player.stop()
        node.stop()
    tracker = dds.shipped_profile("tracker")
    assert f"DDS: shipped profile {tracker} (no user profile set)" in node.output()
    assert f"DDS: shipped profile {PROFILE} (no user profile set)" in player.output()
    report = re.search(r"(\d+) frame set\(s\) replayed, (\d+) lockstep timeout", player.output())
    assert report is not None, player.output()
    # 0.5 s at 20 frame sets per second; every one answered by the node's ~/joints
    assert (int(report[1]), int(report[2])) == (10, 0), player.output() + node.output()


def test_node_names_dds_when_only_small_messages_arrive(bag, tmp_path):
    # the user's own choice: Fast DDS's builtin transports (512 KB shared-memory segment)
    env = clean_env(FASTDDS_BUILTIN_TRANSPORTS="DEFAULT")
    node = Process(console_script("tracker_node"), tmp_path / "node.log", env=env)
    player = Process(console_script("bag_player", str(bag), "--loop"), tmp_path / "player.log",
                     env=env)
    warning = (r"C\d/image_raw: no image for 2 s while its camera_info arrives: large "
               r"messages are not getting through DDS \(DDS config in force: user setting "
               r"from FASTDDS_BUILTIN_TRANSPORTS=DEFAULT\); see README 'DDS'")
    try:
        assert wait_for_line(node, warning, timeout_s=60), node.output() + player.output()
    finally:
        player.stop()
        node.stop()
    assert "DDS: user setting from FASTDDS_BUILTIN_TRANSPORTS=DEFAULT" in node.output()


@pytest.mark.parametrize("env, files, applied, line", [
    ({}, (), True, f"DDS: shipped profile {PROFILE} (no user profile set)"),
    ({"RMW_IMPLEMENTATION": "rmw_fastrtps_cpp"}, (), True,
     f"DDS: shipped profile {PROFILE} (no user profile set)"),
    ({"FASTDDS_DEFAULT_PROFILES_FILE": "/etc/mine.xml"}, (), False,
     "DDS: user profile from FASTDDS_DEFAULT_PROFILES_FILE=/etc/mine.xml"),
    ({"FASTRTPS_DEFAULT_PROFILES_FILE": "/etc/old.xml"}, (), False,
     "DDS: user profile from FASTRTPS_DEFAULT_PROFILES_FILE=/etc/old.xml"),
    ({"FASTDDS_BUILTIN_TRANSPORTS": "LARGE_DATA"}, (), False,
     "DDS: user setting from FASTDDS_BUILTIN_TRANSPORTS=LARGE_DATA"),
    ({}, ("DEFAULT_FASTDDS_PROFILES.xml",), False, "DDS: user profile {cwd}"
     "/DEFAULT_FASTDDS_PROFILES.xml (working directory)"),
    ({"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"}, (), False,
     "DDS: RMW_IMPLEMENTATION=rmw_cyclonedds_cpp, profile not applied"),
    # a child of a process that applied it (hppf demo's node) reports the shipped profile
    ({"FASTDDS_DEFAULT_PROFILES_FILE": "/p.xml", "HPPF_DDS_SHIPPED_PROFILE": "/p.xml"}, (),
     False, "DDS: shipped profile /p.xml (no user profile set)"),
    # ... unless the user replaced the variable since
    ({"FASTDDS_DEFAULT_PROFILES_FILE": "/mine.xml", "HPPF_DDS_SHIPPED_PROFILE": "/p.xml"}, (),
     False, "DDS: user profile from FASTDDS_DEFAULT_PROFILES_FILE=/mine.xml"),
])
def test_the_users_configuration_wins(env, files, applied, line, tmp_path, monkeypatch):
    for name in files:
        (tmp_path / name).write_text("<profiles/>")
    monkeypatch.chdir(tmp_path)
    before = dict(env)
    assert dds.configure_dds(env) == line.format(cwd=tmp_path)
    if applied:
        assert env == {**before, "FASTDDS_DEFAULT_PROFILES_FILE": str(PROFILE),
                       "HPPF_DDS_SHIPPED_PROFILE": str(PROFILE)}
        assert dds.in_force(env) == line.removeprefix("DDS: ")
    else:
        assert env == before


def test_the_tracker_takes_its_own_profile_over_one_a_parent_shipped(monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)
    tracker = dds.shipped_profile("tracker")
    # hppf demo's own recorder applied the image publishers' profile; its child node
    env = {"FASTDDS_DEFAULT_PROFILES_FILE": str(PROFILE), "HPPF_DDS_SHIPPED_PROFILE": str(PROFILE)}
    assert dds.configure_dds(env, role="tracker") == (f"DDS: shipped profile {tracker} "
                                                      f"(no user profile set)")
    assert env == {"FASTDDS_DEFAULT_PROFILES_FILE": str(tracker),
                   "HPPF_DDS_SHIPPED_PROFILE": str(tracker),
                   "RMW_FASTRTPS_USE_QOS_FROM_XML": "1"}
    # a process started by the node gets the image profile, without the node's XML QoS
    assert dds.configure_dds(env) == f"DDS: shipped profile {PROFILE} (no user profile set)"
    assert env == {"FASTDDS_DEFAULT_PROFILES_FILE": str(PROFILE),
                   "HPPF_DDS_SHIPPED_PROFILE": str(PROFILE)}
    # the segments: 32 MB for image publishers, 8 MB for the tracker's own writers
    sizes = [int(re.search(r"<segment_size>(\d+)</segment_size>", p.read_text())[1])
             for p in (PROFILE, tracker)]
    assert sizes == [32 * 2**20, 8 * 2**20]
    # the tracker's readers free each message once taken; its writers keep rmw's defaults
    text = tracker.read_text()
    reader = re.search(r"<data_reader .*?</data_reader>", text, re.S)[0]
    writer = re.search(r"<data_writer .*?</data_writer>", text, re.S)[0]
    assert "<historyMemoryPolicy>DYNAMIC</historyMemoryPolicy>" in reader
    assert "<historyMemoryPolicy>PREALLOCATED_WITH_REALLOC</historyMemoryPolicy>" in writer
    assert "<kind>SYNCHRONOUS</kind>" in writer
    assert 'is_default_profile="true"' in reader and 'is_default_profile="true"' in writer
