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

"""The node's REP-155 body over real DDS, as a REP-155 consumer reads it.

Real processes: the node from the source tree and ``bag_player --lockstep`` on a 6-frame-set
synthetic bag, played twice (the second pass goes back in time: a restart, so a new body
id), and this test's probe. The received URDF is walked by the test's own forward
kinematics (``urdf_fk``: xml.etree + numpy, not the package's kinematics) with the received
joint values, placed at the received ``world -> body_<id>`` transform, and must draw the
node's ``~/joints``. Names, types and QoS are read from the ROS graph; the URDF must reach
a subscriber that joins after it was published (latched). The per-body topics follow the
body: the first id's publishers are gone after the restart.
"""

import re

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TransformStamped
from rclpy.qos import DurabilityPolicy, ReliabilityPolicy
from ros_testing import (
    Probe,
    Process,
    diagnostic_values,
    node_command,
    player_command,
    shared_synthetic_bag,
    stamp_ns,
)
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from urdf_fk import Urdf, quat_to_matrix

from hppf_ros.joints import JOINT_NAMES
from hppf_ros.ros import qos, rep155_outputs

BODY = "hppf0"
JOINTS = "/hppf_tracker/joints"
BODY_POSE = "/hppf_tracker/body_pose"
TRACKED = "/humans/bodies/tracked"
SETS = 6
#: human_description's revolute joints (ros4hri human-tpl.xacro), written out here.
REVOLUTE = ("waist", "r_head", "y_head", "p_head", "l_y_shoulder", "l_p_shoulder",
            "l_r_shoulder", "l_elbow", "r_y_shoulder", "r_p_shoulder", "r_r_shoulder",
            "r_elbow", "l_y_hip", "l_p_hip", "l_r_hip", "l_knee", "r_y_hip", "r_p_hip",
            "r_r_hip", "r_knee")


def urdf_topic(body):
    return f"/humans/bodies/{body}/urdf"


def states_topic(body):
    return f"/humans/bodies/{body}/joint_states"


def skeleton_topic(body):
    return f"/humans/bodies/{body}/skeleton2d"


def xyz(v):
    return np.array([v.x, v.y, v.z])


def transform_of(tf):
    r = tf.transform.rotation
    return quat_to_matrix(np.array([r.x, r.y, r.z, r.w])), xyz(tf.transform.translation)


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    """Two lock-step plays of one bag through the node; what the probe and the graph saw."""
    tmp = tmp_path_factory.mktemp("ros_rep155")
    bag = shared_synthetic_bag(tmp_path_factory)
    params = tmp / "params.yaml"
    params.write_text(yaml.safe_dump({"hppf_tracker": {"ros__parameters": {
        "particles": 40, "diagnostics_period_s": 0.2, "body_id": BODY,
        "skeleton2d_camera": "C2",
        "qos_overrides": {f"/{c}/{t}": {"subscription": {"reliability": "reliable"}}
                          for c in ("C1", "C2") for t in ("image_raw", "camera_info")}}}}))
    probe = Probe("rep155_probe")
    probe.subscribe(PoseArray, JOINTS)
    probe.subscribe(TransformStamped, BODY_POSE)
    probe.subscribe(DiagnosticArray, "/diagnostics")
    probe.subscribe(JointState, states_topic(BODY))
    if rep155_outputs.HAVE_TF2_MSGS:
        probe.subscribe(rep155_outputs.TFMessage, "/tf", qos.TF_LISTENER_QOS)
    if rep155_outputs.HAVE_HRI_MSGS:
        probe.subscribe(rep155_outputs.IdsList, TRACKED)
        probe.subscribe(rep155_outputs.Skeleton2D, skeleton_topic(BODY))
    node = Process(node_command("--ros-args", "--params-file", str(params)), tmp / "node.log")
    out = {"probe": probe, "node": node}
    try:
        assert probe.wait_matched(JOINTS, 60), node.output()
        player = Process(player_command(str(bag), "--lockstep"), tmp / "player1.log")
        assert player.wait(timeout=120) == 0, player.output() + node.output()
        assert probe.wait_for(lambda m: len(m[JOINTS]) >= SETS, timeout=20), node.output()
        node_name = probe.node.get_fully_qualified_name()
        graph = {name: types for name, types in probe.node.get_topic_names_and_types()}
        out["graph"] = graph
        out["urdf_publishers"] = probe.node.get_publishers_info_by_topic(urdf_topic(BODY))
        out["tf_publishers"] = probe.node.get_publishers_info_by_topic("/tf")
        # a subscriber joining now, after the URDF went out, still gets it (latched)
        probe.subscribe(String, urdf_topic(BODY), qos.LATCHED_QOS)
        assert probe.wait_for(lambda m: m[urdf_topic(BODY)], timeout=10), node_name
        first = {k: probe.got(k) for k in (JOINTS, BODY_POSE, states_topic(BODY), "/tf",
                                            TRACKED, skeleton_topic(BODY), urdf_topic(BODY))}
        out["first"] = first
        # the same stamps again: a restart, a new body
        player = Process(player_command(str(bag), "--lockstep"), tmp / "player2.log")
        assert player.wait(timeout=120) == 0, player.output() + node.output()
        assert probe.wait_for(lambda m: len(m[JOINTS]) >= 2 * SETS, timeout=20), node.output()
        assert probe.wait_for(lambda m: diagnostic_values(m["/diagnostics"][-1])
                              .get("frame_sets.processed") == str(2 * SETS), timeout=10)
        last = diagnostic_values(probe.got("/diagnostics")[-1])
        out["last"] = last
        new = last["body_id"]
        probe.subscribe(String, urdf_topic(new), qos.LATCHED_QOS)
        assert probe.wait_for(lambda m: m[urdf_topic(new)], timeout=10), node.output()
        out["old_publishers"] = {t: probe.node.count_publishers(t) for t in (
            urdf_topic(BODY), states_topic(BODY), skeleton_topic(BODY))}
        out["new_publishers"] = {t: probe.node.count_publishers(t) for t in (
            urdf_topic(new), states_topic(new))}
        yield out
    finally:
        assert node.stop() == 0, node.output()
        probe.close()


def test_the_received_urdf_draws_the_nodes_joints(run):
    first = run["first"]
    (urdf_msg,) = first[urdf_topic(BODY)]
    urdf = Urdf(urdf_msg.data)
    joints = {stamp_ns(m): np.array([xyz(p.position) for p in m.poses]) for m in first[JOINTS]}
    states = {stamp_ns(m): m for m in first[states_topic(BODY)]}
    poses = {stamp_ns(m): m for m in first[BODY_POSE]}
    assert len(joints) == SETS and sorted(joints) == sorted(states) == sorted(poses)
    errors = []
    for stamp, m in states.items():
        R, t = transform_of(poses[stamp])
        positions = {n: np.array([v]) for n, v in zip(m.name, m.position, strict=True)}
        drawn = urdf.joints15(positions, R[None], t[None], BODY, JOINT_NAMES)[0]
        errors.append(1000 * np.linalg.norm(drawn - joints[stamp], axis=-1))
    errors = np.array(errors)
    print(f"\nreceived URDF + joint_states vs ~/joints over {len(errors)} frame sets: mean "
          f"{errors.mean():.2f} mm, max {errors.max():.1f} mm")
    assert errors.mean() <= 20.0
    # the pelvis is the body frame's origin: exact
    assert errors[:, JOINT_NAMES.index("pelvis")].max() < 1e-6


def test_rep155_names_types_and_qos(run):
    graph, first = run["graph"], run["first"]
    (urdf_msg,) = first[urdf_topic(BODY)]
    urdf = Urdf(urdf_msg.data)
    assert urdf.base_link() == f"body_{BODY}"
    names = list(first[states_topic(BODY)][0].name)
    assert names == [f"{n}_{BODY}" for n in REVOLUTE]
    revolute = {n for n, j in urdf.joints.items() if j.get("type") == "revolute"}
    assert set(names) == revolute
    assert graph[urdf_topic(BODY)] == ["std_msgs/msg/String"]
    assert graph[states_topic(BODY)] == ["sensor_msgs/msg/JointState"]
    assert all(p.child_frame_id == f"body_{BODY}" and p.header.frame_id == "world"
               for p in first[BODY_POSE])
    (info,) = run["urdf_publishers"]
    assert info.qos_profile.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE


def test_tf_carries_the_body_transform(run):
    graph, first = run["graph"], run["first"]
    if not rep155_outputs.HAVE_TF2_MSGS:
        assert not [p for p in run["tf_publishers"] if p.node_name == "hppf_tracker"]
        pytest.skip("tf2_msgs does not import here: the node publishes no /tf (checked absent)")
    assert "tf2_msgs/msg/TFMessage" in graph["/tf"]
    (info,) = [p for p in run["tf_publishers"] if p.node_name == "hppf_tracker"]
    assert info.qos_profile.reliability == ReliabilityPolicy.RELIABLE
    assert info.qos_profile.durability == DurabilityPolicy.VOLATILE
    poses = {stamp_ns(m): m for m in first[BODY_POSE]}
    tfs = {stamp_ns(t): t for m in first["/tf"] for t in m.transforms
           if t.child_frame_id == f"body_{BODY}"}
    assert sorted(tfs) == sorted(poses)
    for stamp, tf in tfs.items():
        assert tf.header.frame_id == "world"
        for a, b in zip(transform_of(tf), transform_of(poses[stamp]), strict=True):
            np.testing.assert_allclose(a, b, atol=1e-12)


def test_a_new_body_gets_its_topics_and_the_old_ones_go(run):
    last, old = run["last"], run["old_publishers"]
    new = last["body_id"]
    assert re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", new) and new != BODY
    assert (last["restarts"], last["initialisations"]) == ("1", "2")
    assert old == {t: 0 for t in old}, old
    assert run["new_publishers"] == {t: 1 for t in run["new_publishers"]}
    (urdf_msg,) = run["probe"].got(urdf_topic(new))
    assert Urdf(urdf_msg.data).base_link() == f"body_{new}"


def test_tracked_ids_and_skeleton2d(run):
    graph, first = run["graph"], run["first"]
    if not rep155_outputs.HAVE_HRI_MSGS:
        assert TRACKED not in graph and skeleton_topic(BODY) not in graph, graph
        assert "REP-155 outputs off" in run["node"].output()
        pytest.skip("hri_msgs does not import here: no /humans/bodies/tracked or skeleton2d "
                    "(checked absent from the graph)")
    assert graph[TRACKED] == ["hri_msgs/msg/IdsList"]
    assert graph[skeleton_topic(BODY)] == ["hri_msgs/msg/Skeleton2D"]
    stamps = sorted(stamp_ns(m) for m in first[JOINTS])
    tracked = {stamp_ns(m): list(m.ids) for m in first[TRACKED]}
    assert sorted(tracked) == stamps and all(ids == [BODY] for ids in tracked.values())
    after = [list(m.ids) for m in run["probe"].got(TRACKED)[len(first[TRACKED]):]]
    assert after and all(ids == [run["last"]["body_id"]] for ids in after)
    skeletons = first[skeleton_topic(BODY)]
    assert sorted(stamp_ns(m) for m in skeletons) == stamps
    for m in skeletons:
        assert m.header.frame_id == "C2_optical_frame" and len(m.skeleton) == 18
        seen = [k for k in m.skeleton if k.c > 0]
        assert len(seen) >= 12 and all(0 <= k.x <= 1 and 0 <= k.y <= 1 for k in seen)
