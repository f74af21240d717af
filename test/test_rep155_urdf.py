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

"""The REP-155 URDF and joint values: the URDF's own forward kinematics draws our joints.

The URDF is walked here with xml.etree and a few lines of numpy (origin xyz/rpy, then the
joint's axis-angle rotation, as robot_state_publisher does), independently of
``hppf_ros.model.kinematics``, from the published joint values and the ``world -> body_<id>``
transform, and compared with our 15 HumanEva joints on the shipped CMU clips fitted into our
model and on random poses.
"""

import numpy as np
import pytest
from urdf_fk import Urdf, floats, quat_to_matrix

from hppf_ros import rep155
from hppf_ros.data.clips import shipped_clips
from hppf_ros.joints import JOINT_NAMES
from hppf_ros.model.kinematics import joint_positions
from hppf_ros.model.params import HIGH, LOW, N_PARAMS, PARAM_INDEX
from hppf_ros.model.shape import BodyShape
from hppf_ros.motion.training import fit_clip
from hppf_ros.rep155_urdf import body_urdf

BODY = "b7x"

# ros4hri human_description urdf/human-tpl.xacro (ROS 2 branch), written out by hand:
# joint -> (parent, axis, lower, upper); None axis = fixed.
HUMAN_DESCRIPTION = {
    "waist": ("body", (0, 1, 0), -0.2, 1.0),
    "torso": ("waist", None, None, None),
    "r_head": ("torso", (1, 0, 0), -1.0, 1.0),
    "y_head": ("r_head", (0, 0, 1), -1.4, 1.4),
    "p_head": ("y_head", (0, -1, 0), -1.5, 1.5),
    "head": ("p_head", None, None, None),
    **{k: v for s, m in (("l", 1), ("r", -1)) for k, v in {
        f"{s}_y_shoulder": ("torso", (0, 0, -m), -1.1, 1.9),
        f"{s}_p_shoulder": (f"{s}_y_shoulder", (m, 0, 0), -0.4, 3.3),
        f"{s}_r_shoulder": (f"{s}_p_shoulder", (0, 0, m), -1.7, 1.5),
        f"{s}_elbow": (f"{s}_shoulder", (0, -1, 0), 0.0, 2.5),
        f"{s}_wrist": (f"{s}_elbow", None, None, None),
        f"{s}_y_hip": ("body", (0, 0, -1), -0.1, 0.6),
        f"{s}_p_hip": (f"{s}_y_hip", (m, 0, 0), -0.4, 3.3),
        f"{s}_r_hip": (f"{s}_p_hip", (0, -1, 0), -0.4, 0.7),
        f"{s}_knee": (f"{s}_hip", (0, -1, 0), -2.5, 0.0),
        f"{s}_ankle": (f"{s}_knee", None, None, None),
    }.items()},
}
# The child link of a joint is the joint's name, except the limb segments' revolute joints.
CHILD = {f"{s}_r_shoulder": f"{s}_shoulder" for s in "lr"} | {
    f"{s}_r_hip": f"{s}_hip" for s in "lr"}


def urdf_joints(params, shape):
    """Our 15 joints ``(N, 15, 3)`` as the URDF draws them from the published values."""
    urdf = Urdf(body_urdf(shape, BODY))
    values = rep155.joint_state_values(params)
    names = rep155.joint_names(BODY)
    positions = {n: values[:, k] for k, n in enumerate(names)}
    t, q = rep155.body_root_transform(params)
    return urdf.joints15(positions, quat_to_matrix(q), t, BODY, JOINT_NAMES)


def errors_mm(params, shape):
    """Per-joint distance ``(N, 15)`` in mm, URDF against our kinematics."""
    ours = joint_positions(params, shape)
    return 1000 * np.linalg.norm(urdf_joints(params, shape) - ours, axis=-1)


@pytest.fixture(scope="module")
def fits():
    return [fit_clip(p.stem, 2.0) for p in shipped_clips()]


def test_the_urdf_has_human_descriptions_links_joints_axes_and_limits():
    urdf = Urdf(body_urdf(BodyShape.default(), BODY))
    assert urdf.base_link() == f"body_{BODY}"
    assert set(urdf.joints) == {f"{n}_{BODY}" for n in HUMAN_DESCRIPTION}
    expected_links = {"body"} | {CHILD.get(n, n) for n in HUMAN_DESCRIPTION}
    assert set(urdf.links) == {f"{n}_{BODY}" for n in expected_links}
    assert len(urdf.links) == 27 and len(urdf.joints) == 26
    for name, (parent, axis, lower, upper) in HUMAN_DESCRIPTION.items():
        j = urdf.joints[f"{name}_{BODY}"]
        assert j.find("parent").get("link") == f"{parent}_{BODY}", name
        assert j.find("child").get("link") == f"{CHILD.get(name, name)}_{BODY}", name
        assert floats(j.find("origin").get("rpy")).tolist() == [0, 0, 0], name
        if axis is None:
            assert j.get("type") == "fixed" and j.find("axis") is None, name
            continue
        assert j.get("type") == "revolute", name
        assert floats(j.find("axis").get("xyz")).tolist() == list(axis), name
        limit = j.find("limit")
        assert (float(limit.get("lower")), float(limit.get("upper"))) == (lower, upper), name


def test_every_published_joint_is_a_revolute_joint_of_the_urdf():
    urdf = Urdf(body_urdf(BodyShape.default(), BODY))
    revolute = {n for n, j in urdf.joints.items() if j.get("type") == "revolute"}
    assert rep155.joint_names(BODY) == [f"{n}_{BODY}" for n in rep155.JOINT_BASE_NAMES]
    assert set(rep155.joint_names(BODY)) == revolute and len(revolute) == 20


def test_the_urdf_is_sized_from_the_subjects_shape(fits):
    shape = fits[0].shape
    urdf = Urdf(body_urdf(shape, BODY))
    xyz = {n[:-len(BODY) - 1]: floats(j.find("origin").get("xyz"))
           for n, j in urdf.joints.items()}
    lengths = dict(zip(("torso", "head", "lua", "lla", "rua", "rla", "lt", "ls", "rt", "rs"),
                       shape.lengths, strict=True))
    np.testing.assert_allclose(xyz["l_elbow"], [0, 0, -lengths["lua"]], atol=1e-9)
    np.testing.assert_allclose(xyz["r_wrist"], [0, 0, -lengths["rla"]], atol=1e-9)
    np.testing.assert_allclose(xyz["r_knee"], [0, 0, -lengths["rt"]], atol=1e-9)
    np.testing.assert_allclose(xyz["l_ankle"], [0, 0, -lengths["ls"]], atol=1e-9)
    np.testing.assert_allclose(xyz["l_y_hip"], [0, shape.hip_half_width, 0], atol=1e-9)
    np.testing.assert_allclose(xyz["r_y_shoulder"], shape.shoulder_offset * [1, -1, 0],
                               atol=1e-9)
    # the head pivot is the thorax: torso plus neck is our torso length
    assert xyz["torso"][2] + xyz["r_head"][2] == pytest.approx(lengths["torso"], abs=1e-9)


def test_the_zero_pose_publishes_zeros_and_an_upright_root():
    params = np.zeros((1, N_PARAMS))
    params[0, PARAM_INDEX["root_z"]] = 1.0
    values = rep155.joint_state_values(params)
    np.testing.assert_allclose(values, 0.0, atol=1e-12)
    t, q = rep155.body_root_transform(params[0])
    np.testing.assert_allclose(t, [0, 0, 1.0])
    np.testing.assert_allclose(q, [0, 0, 0, 1], atol=1e-12)


def test_an_upright_body_has_a_pure_yaw_root_at_the_pelvis():
    rng = np.random.default_rng(3)
    params = rng.uniform(LOW, HIGH, (50, N_PARAMS))
    params[:, PARAM_INDEX["spine_tilt"]] = 0.0
    t, q = rep155.body_root_transform(params)
    np.testing.assert_allclose(t, params[:, :3])
    R = quat_to_matrix(q)
    yaw = params[:, PARAM_INDEX["body_yaw"]]
    np.testing.assert_allclose(R[:, :, 0], np.stack([np.cos(yaw), np.sin(yaw), 0 * yaw], -1),
                               atol=1e-12)
    np.testing.assert_allclose(R[:, :, 2], [[0, 0, 1]] * 50, atol=1e-12)
    assert np.allclose(np.linalg.norm(q, axis=-1), 1)


def test_values_are_batched_over_frames(fits):
    params = fits[4].params                       # the punch: arms and torso move
    batch = rep155.joint_state_values(params)
    assert batch.shape == (len(params), 20)
    for k in (0, len(params) // 2, len(params) - 1):
        np.testing.assert_allclose(rep155.joint_state_values(params[k]), batch[k], atol=1e-12)


def test_the_urdf_draws_the_fitted_cmu_clips_within_20_mm(fits):
    per_clip = {f.name: errors_mm(f.params, f.shape) for f in fits}
    everything = np.concatenate(list(per_clip.values()))
    assert len(everything) > 200
    print(f"\nURDF vs model joints on {len(everything)} fitted CMU frames: mean "
          f"{everything.mean():.2f} mm, per joint "
          f"{dict(zip(JOINT_NAMES, np.round(everything.mean(0), 1), strict=True))}, "
          f"max {everything.max():.1f} mm")
    assert everything.mean() <= 20.0
    assert max(e.mean() for e in per_clip.values()) <= 20.0
    # exact (to the URDF's nanometre rounding) wherever the URDF has the degrees of
    # freedom: all but the legs, which a sideways lean of the torso displaces
    legs = [k for k, n in enumerate(JOINT_NAMES) if n.split("_")[-1] in ("hip", "knee",
                                                                         "ankle")]
    assert np.delete(everything, legs, axis=1).max() < 1e-5


def test_the_urdf_draws_random_poses_within_range(fits):
    rng = np.random.default_rng(11)
    params = rng.uniform(LOW, HIGH, (2000, N_PARAMS))
    err = errors_mm(params, fits[8].shape)
    print(f"\nURDF vs model joints on {len(params)} random poses: mean {err.mean():.2f} mm, "
          f"per joint {dict(zip(JOINT_NAMES, np.round(err.mean(0), 1), strict=True))}")
    assert err.mean() <= 20.0


def test_the_only_leg_error_is_the_hip_line_a_sideways_lean_turns(fits):
    # the URDF hips sit on the root's y axis, ours on the yaw frame's: the whole leg is
    # drawn displaced by the hips' displacement, nothing more
    rng = np.random.default_rng(5)
    params = rng.uniform(LOW, HIGH, (500, N_PARAMS))
    shape = fits[8].shape
    err = errors_mm(params, shape)
    _, q = rep155.body_root_transform(params)
    root_y = quat_to_matrix(q)[:, :, 1]
    yaw = params[:, PARAM_INDEX["body_yaw"]]
    body_y = np.stack([-np.sin(yaw), np.cos(yaw), 0 * yaw], -1)
    predicted = 1000 * shape.hip_half_width * np.linalg.norm(root_y - body_y, axis=-1)
    for name in ("left_hip", "left_knee", "left_ankle", "right_hip", "right_ankle"):
        np.testing.assert_allclose(err[:, JOINT_NAMES.index(name)], predicted, atol=1e-5)
    assert predicted.max() > 50                     # the random leans are large


def test_gimbal_locked_limbs_are_still_drawn_exactly():
    shape = BodyShape.default()
    params = np.zeros((4, N_PARAMS))
    params[:, PARAM_INDEX["root_z"]] = 1.0
    # straight-hanging arms with a twist and a bent elbow: Z-X-Z at lock
    params[:, PARAM_INDEX["left_shoulder_twist"]] = [0.0, 0.7, -1.2, 1.5]
    params[:, PARAM_INDEX["right_shoulder_twist"]] = [0.3, -0.7, 1.2, 0.0]
    params[:, [PARAM_INDEX["left_elbow_flexion"], PARAM_INDEX["right_elbow_flexion"]]] = 1.0
    # a thigh abducted 90 degrees, twisted, knee bent: Z-X-Y at lock
    params[:, PARAM_INDEX["left_hip_abduction"]] = np.pi / 2
    params[:, PARAM_INDEX["left_hip_twist"]] = [0.0, 0.5, -0.5, 1.0]
    params[:, PARAM_INDEX["left_hip_flexion"]] = [0.0, 0.0, 0.4, 0.0]
    params[:, PARAM_INDEX["left_knee_flexion"]] = 1.2
    values = rep155.joint_state_values(params)
    assert np.all(np.isfinite(values))
    assert errors_mm(params, shape).max() < 1e-5
    names = list(rep155.JOINT_BASE_NAMES)
    # at the lock the elevation plane is 0 and the twist takes the whole rotation (our
    # internal rotation is about -z on the left, the URDF's r_shoulder about +z)
    np.testing.assert_allclose(values[:, names.index("l_y_shoulder")], 0.0, atol=1e-12)
    np.testing.assert_allclose(values[:, names.index("l_r_shoulder")], [0.0, -0.7, 1.2, -1.5],
                               atol=1e-12)


def test_values_of_the_fitted_clips_mostly_lie_inside_the_urdf_limits(fits):
    values = rep155.joint_state_values(np.concatenate([f.params for f in fits]))
    low = np.array([rep155.JOINT_LIMITS[n][0] for n in rep155.JOINT_BASE_NAMES])
    high = np.array([rep155.JOINT_LIMITS[n][1] for n in rep155.JOINT_BASE_NAMES])
    inside = ((values >= low - 1e-9) & (values <= high + 1e-9)).mean(0)
    print("\nfraction inside human_description's limits:",
          dict(zip(rep155.JOINT_BASE_NAMES, np.round(inside, 3), strict=True)))
    # the elbows and knees always are (the model's small hyperextension aside)
    for name in ("l_elbow", "r_elbow", "l_knee", "r_knee"):
        assert inside[rep155.JOINT_BASE_NAMES.index(name)] > 0.9, name
    assert inside.mean() > 0.8
