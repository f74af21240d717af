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

"""tf2_msgs and hri_msgs as ``make setup`` builds them (msgs/build.py), used for real.

The messages must import with the documented fields, travel between two processes of the
venv's python over Fast DDS in an environment nobody sourced anything into, and carry the
released TFMessage's RIHS01 type hash (rosbags computes it from the Kilted definition), so
they interoperate with the real packages. msgs/build.py must leave packages that the
environment already provides alone.
"""

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from ros_testing import Process

REPO = Path(__file__).resolve().parents[1]
BUILD = REPO / "msgs" / "build.py"

SKELETON_NAMES = [
    "NOSE", "NECK", "RIGHT_SHOULDER", "RIGHT_ELBOW", "RIGHT_WRIST", "LEFT_SHOULDER",
    "LEFT_ELBOW", "LEFT_WRIST", "RIGHT_HIP", "RIGHT_KNEE", "RIGHT_ANKLE", "LEFT_HIP",
    "LEFT_KNEE", "LEFT_ANKLE", "LEFT_EYE", "RIGHT_EYE", "LEFT_EAR", "RIGHT_EAR",
]

# Both processes: publish/receive a TFMessage, an IdsList and a Skeleton2D on test topics.
# Values are exact in float32/float64 so the comparison can be exact.
COMMON = """
import json, sys, time
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy, DurabilityPolicy
from tf2_msgs.msg import TFMessage
from hri_msgs.msg import IdsList, Skeleton2D, NormalizedPointOfInterest2D
from geometry_msgs.msg import TransformStamped
QOS = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                 durability=DurabilityPolicy.TRANSIENT_LOCAL)
TOPICS = {"/hppf_msgs_test/tf": TFMessage, "/hppf_msgs_test/tracked": IdsList,
          "/hppf_msgs_test/skeleton2d": Skeleton2D}
"""

PUBLISHER = COMMON + """
rclpy.init()
node = rclpy.create_node("hppf_msgs_test_pub")
tf = TFMessage()
for i, child in enumerate(["C1_optical_frame", "body_a1b2c"]):
    t = TransformStamped()
    t.header.stamp.sec, t.header.stamp.nanosec = 1234, 567890123
    t.header.frame_id = "world"
    t.child_frame_id = child
    t.transform.translation.x, t.transform.translation.y = 1.25 + i, -0.5
    t.transform.translation.z = 3.0
    t.transform.rotation.x, t.transform.rotation.w = 0.6, 0.8
    tf.transforms.append(t)
ids = IdsList(ids=["a1b2c", "x9y8z"])
ids.header.stamp.sec, ids.header.frame_id = 42, "world"
skeleton = Skeleton2D(skeleton=[NormalizedPointOfInterest2D(x=i / 32, y=1 - i / 64, c=0.5)
                                for i in range(18)])
skeleton.header.frame_id = "C1_optical_frame"
pubs = {topic: node.create_publisher(kind, topic, QOS) for topic, kind in TOPICS.items()}
for topic, msg in zip(TOPICS, (tf, ids, skeleton)):
    pubs[topic].publish(msg)
print("published", flush=True)
from rclpy.executors import ExternalShutdownException
try:
    rclpy.spin(node)  # until the test stops it (SIGINT)
except (KeyboardInterrupt, ExternalShutdownException):
    pass
"""

SUBSCRIBER = COMMON + """
def plain(value):
    if hasattr(value, "get_fields_and_field_types"):
        return {name: plain(getattr(value, name)) for name in value.get_fields_and_field_types()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    return value
rclpy.init()
node = rclpy.create_node("hppf_msgs_test_sub")
got = {}
subs = [node.create_subscription(kind, topic, lambda m, t=topic: got.setdefault(t, m), QOS)
        for topic, kind in TOPICS.items()]
deadline = time.monotonic() + float(sys.argv[1])
while len(got) < len(TOPICS) and time.monotonic() < deadline:
    rclpy.spin_once(node, timeout_sec=0.2)
hashes = {}
for topic in TOPICS:
    infos = node.get_publishers_info_by_topic(topic)
    hashes[topic] = str(infos[0].topic_type_hash) if infos else None
print(json.dumps({"messages": {t: plain(m) for t, m in got.items()},
                  "types": {t: type(m).__module__ + "." + type(m).__name__
                            for t, m in got.items()},
                  "hashes": hashes}), flush=True)
"""


def clean_env() -> dict[str, str]:
    """What a user's fresh shell has: no sourced ROS, no library or Python paths.

    The session's DDS isolation (domain, loopback) is kept so parallel runs stay apart.
    """
    env = {"PATH": "/usr/bin:/bin", "HOME": os.environ.get("HOME", "/root")}
    for var in ("ROS_DOMAIN_ID", "ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION"):
        if var in os.environ:
            env[var] = os.environ[var]
    return env


def test_messages_import_with_the_documented_fields():
    from hri_msgs.msg import IdsList, NormalizedPointOfInterest2D, Skeleton2D
    from tf2_msgs.msg import TFMessage

    assert TFMessage.get_fields_and_field_types() == {
        "transforms": "sequence<geometry_msgs/TransformStamped>"}
    assert IdsList.get_fields_and_field_types() == {
        "header": "std_msgs/Header", "ids": "sequence<string>"}
    assert Skeleton2D.get_fields_and_field_types() == {
        "header": "std_msgs/Header",
        "skeleton": "sequence<hri_msgs/NormalizedPointOfInterest2D>"}
    assert NormalizedPointOfInterest2D.get_fields_and_field_types() == {
        "x": "float", "y": "float", "c": "float"}
    assert [getattr(Skeleton2D, name) for name in SKELETON_NAMES] == list(range(18))


def test_round_trip_between_two_processes_in_a_clean_environment(tmp_path):
    from rosbags.typesys import Stores, get_typestore

    env = clean_env()
    publisher = Process([sys.executable, "-c", PUBLISHER], tmp_path / "pub.log", env=env)
    try:
        sub = subprocess.run([sys.executable, "-c", SUBSCRIBER, "60"], env=env,
                             capture_output=True, text=True, timeout=120)
    finally:
        publisher.stop()
    assert sub.returncode == 0, sub.stderr
    assert "Traceback" not in publisher.output(), publisher.output()
    report = json.loads(sub.stdout.strip().splitlines()[-1])
    got = report["messages"]
    assert report["types"] == {
        "/hppf_msgs_test/tf": "tf2_msgs.msg._tf_message.TFMessage",
        "/hppf_msgs_test/tracked": "hri_msgs.msg._ids_list.IdsList",
        "/hppf_msgs_test/skeleton2d": "hri_msgs.msg._skeleton2_d.Skeleton2D",
    }, sub.stderr + publisher.output()

    transforms = got["/hppf_msgs_test/tf"]["transforms"]
    assert [t["child_frame_id"] for t in transforms] == ["C1_optical_frame", "body_a1b2c"]
    for i, t in enumerate(transforms):
        assert t["header"] == {"stamp": {"sec": 1234, "nanosec": 567890123},
                               "frame_id": "world"}
        assert t["transform"] == {
            "translation": {"x": 1.25 + i, "y": -0.5, "z": 3.0},
            "rotation": {"x": 0.6, "y": 0.0, "z": 0.0, "w": 0.8}}
    assert got["/hppf_msgs_test/tracked"] == {
        "header": {"stamp": {"sec": 42, "nanosec": 0}, "frame_id": "world"},
        "ids": ["a1b2c", "x9y8z"]}
    points = got["/hppf_msgs_test/skeleton2d"]["skeleton"]
    assert [(p["x"], p["y"], p["c"]) for p in points] == [
        (i / 32, 1 - i / 64, 0.5) for i in range(18)]

    # The released tf2_msgs/msg/TFMessage (Kilted) as rosbags knows it: same type hash, so a
    # real ROS node's /tf subscription matches what the pip-only path publishes.
    released = get_typestore(Stores.ROS2_KILTED).hash_rihs01("tf2_msgs/msg/TFMessage")
    assert report["hashes"]["/hppf_msgs_test/tf"] == released


def test_build_leaves_packages_the_environment_provides_alone(tmp_path):
    import hri_msgs
    import tf2_msgs

    provided = tmp_path / "site"
    for module in (tf2_msgs, hri_msgs):
        shutil.copytree(Path(module.__file__).parent, provided / module.__name__)
    env = dict(os.environ, PYTHONPATH=str(provided))
    env.pop("_ROS_WHEELS_BOOTSTRAP_COMPLETE", None)
    out = subprocess.run([sys.executable, str(BUILD)], env=env, capture_output=True,
                         text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines() == [
        f"msgs: hri_msgs comes from {provided / 'hri_msgs' / '__init__.py'}; not built",
        f"msgs: tf2_msgs comes from {provided / 'tf2_msgs' / '__init__.py'}; not built",
    ]


def test_build_outside_a_venv_is_one_line_and_exit_status_2():
    system_python = Path(sys.base_prefix) / "bin" / "python3"
    out = subprocess.run([str(system_python), str(BUILD)], capture_output=True, text=True,
                         timeout=60, env=clean_env())
    assert out.returncode == 2
    assert out.stderr.splitlines() == [
        f"msgs/build.py: run it with a virtual environment's python, not {system_python}"]


@pytest.mark.parametrize(("base", "expected"), [("", ["hppf_ros"]), ("msgs", [])])
def test_colcon_of_the_repository_never_builds_the_interface_packages(base, expected):
    # A real ROS user's `colcon build` over this repository must not build (and so shadow)
    # the system's tf2_msgs/hri_msgs: colcon stops at the root package.xml, and
    # msgs/COLCON_IGNORE keeps msgs/ out even when it is crawled itself.
    out = subprocess.run([str(Path(sys.executable).parent / "colcon"), "list", "--names-only",
                          "--base-paths", str(REPO / base)], capture_output=True, text=True,
                         timeout=120, cwd=REPO)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == expected
