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

import numpy as np
import pytest

from hppf_ros.joints import BONES, JOINT_INDEX, JOINT_NAMES
from hppf_ros.likelihood.jit import HAVE_NUMBA
from hppf_ros.model.kinematics import canonical_params, forward_kinematics, joint_positions
from hppf_ros.model.params import HIGH, LOW, PARAM_INDEX, fraction_inside
from hppf_ros.model.shape import PART_INDEX, BodyShape

SHAPE = BodyShape.default()


def random_params(rng, n, spread=1.0):
    mid, half = (LOW + HIGH) / 2, (HIGH - LOW) / 2
    p = mid + spread * half * rng.uniform(-1, 1, size=(n, 24))
    p[:, 3] = rng.uniform(-10, 10, size=n)
    return p


def bone_lengths(j):
    return np.stack([np.linalg.norm(j[..., a, :] - j[..., b, :], axis=-1) for a, b in BONES], -1)


def test_bone_lengths_constant_under_random_parameters():
    rng = np.random.default_rng(0)
    j = joint_positions(random_params(rng, 500, spread=1.5), SHAPE)
    lengths = bone_lengths(j)
    assert np.ptp(lengths, axis=0).max() < 1e-12
    names = {(JOINT_NAMES[a], JOINT_NAMES[b]): lengths[0, k] for k, (a, b) in enumerate(BONES)}
    L = SHAPE.lengths
    assert names[("left_shoulder", "left_elbow")] == pytest.approx(L[PART_INDEX["left_upper_arm"]])
    assert names[("right_knee", "right_ankle")] == pytest.approx(L[PART_INDEX["right_shin"]])
    assert names[("thorax", "head")] == pytest.approx(SHAPE.head_top_distance)
    assert names[("pelvis", "left_hip")] == pytest.approx(SHAPE.hip_half_width)


def test_zero_parameters_stand_upright_facing_plus_x_left_is_plus_y():
    p = np.zeros(24)
    p[:3] = [1.0, 2.0, 0.9]
    j = joint_positions(p, SHAPE)
    z = {n: j[i, 2] for n, i in JOINT_INDEX.items()}
    assert z["head"] > z["thorax"] > z["left_shoulder"] > z["left_elbow"] > z["left_wrist"]
    assert z["pelvis"] == z["left_hip"] == 0.9
    assert z["left_ankle"] == pytest.approx(0.9 - 0.84)
    for side, sign in (("left", 1), ("right", -1)):
        for part in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle"):
            assert sign * (j[JOINT_INDEX[f"{side}_{part}"], 1] - 2.0) > 0.05
    # bending the elbow moves the wrist forward (+x), the knee moves the ankle backward
    p[PARAM_INDEX["left_elbow_flexion"]] = np.pi / 2
    p[PARAM_INDEX["left_knee_flexion"]] = np.pi / 2
    p[PARAM_INDEX["right_hip_flexion"]] = np.pi / 2
    p[PARAM_INDEX["right_shoulder_abduction"]] = np.pi / 2
    j2 = joint_positions(p, SHAPE)
    assert j2[JOINT_INDEX["left_wrist"], 0] - j2[JOINT_INDEX["left_elbow"], 0] == \
        pytest.approx(SHAPE.lengths[PART_INDEX["left_lower_arm"]])
    assert j2[JOINT_INDEX["left_ankle"], 0] < j2[JOINT_INDEX["left_knee"], 0] - 0.4
    assert j2[JOINT_INDEX["right_knee"], 0] - j2[JOINT_INDEX["right_hip"], 0] == \
        pytest.approx(SHAPE.lengths[PART_INDEX["right_thigh"]])
    assert j2[JOINT_INDEX["right_elbow"], 1] < j2[JOINT_INDEX["right_shoulder"], 1] - 0.25
    # yaw turns the subject: facing +y, the left side points to -x
    p = np.zeros(24)
    p[2], p[3] = 0.9, np.pi / 2
    j3 = joint_positions(p, SHAPE)
    assert j3[JOINT_INDEX["left_hip"], 0] == pytest.approx(-SHAPE.hip_half_width)


def test_part_frames_are_rotations_along_the_bones():
    rng = np.random.default_rng(1)
    pose = forward_kinematics(random_params(rng, 200), SHAPE)
    R = pose.rotations
    assert np.abs(R @ np.swapaxes(R, -1, -2) - np.eye(3)).max() < 1e-12
    assert np.allclose(np.linalg.det(R), 1.0)
    j, o = pose.joints, pose.origins
    for part, (a, b) in {"left_upper_arm": ("left_shoulder", "left_elbow"),
                         "right_shin": ("right_knee", "right_ankle"),
                         "torso": ("pelvis", "thorax")}.items():
        k = PART_INDEX[part]
        assert np.allclose(o[:, k], j[:, JOINT_INDEX[a]])
        tip = o[:, k] + SHAPE.lengths[k] * R[:, k, :, 2]
        assert np.allclose(tip, j[:, JOINT_INDEX[b]])
    # the head joint lies the crown beyond the head frustum's top, along its axis
    k = PART_INDEX["head"]
    assert SHAPE.crown_length > 0.04
    tip = o[:, k] + (SHAPE.lengths[k] + SHAPE.crown_length) * R[:, k, :, 2]
    assert np.allclose(tip, j[:, JOINT_INDEX["head"]])
    reach = np.linalg.norm(j[:, JOINT_INDEX["head"]] - j[:, JOINT_INDEX["thorax"]], axis=-1)
    assert np.allclose(reach, SHAPE.head_top_distance)


def test_batching_dtype_and_leading_shape():
    rng = np.random.default_rng(2)
    p = random_params(rng, 12)
    full = forward_kinematics(p, SHAPE)
    p32 = forward_kinematics(p.astype(np.float32), SHAPE)
    assert p32.joints.dtype == np.float32 and p32.rotations.dtype == np.float32
    assert np.abs(p32.joints - full.joints).max() < 1e-5
    grid = forward_kinematics(p.reshape(3, 4, 24), SHAPE)
    assert grid.joints.shape == (3, 4, 15, 3) and grid.rotations.shape == (3, 4, 10, 3, 3)
    assert np.allclose(grid.joints.reshape(12, 15, 3), full.joints)
    single = forward_kinematics(p[5], SHAPE)
    assert single.joints.shape == (15, 3) and np.allclose(single.joints, full.joints[5])


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("n", [1, 17, 300])
def test_compiled_and_numpy_kinematics_are_bit_identical(dtype, n):
    # n matters: NumPy's stacked matrix-vector product (the shoulders) is one BLAS call
    # whose rounding depends on a row's position in the batch.
    rng = np.random.default_rng(n)
    p = random_params(rng, n, spread=1.5).astype(dtype)
    p[0, 5] = np.nan   # a broken particle stays broken, the same way
    fast = forward_kinematics(p, SHAPE, use_numba=True)
    ref = forward_kinematics(p, SHAPE, use_numba=False)
    for got, want in ((fast.rotations, ref.rotations), (fast.origins, ref.origins),
                      (fast.joints, ref.joints)):
        assert got.dtype == want.dtype == dtype
        np.testing.assert_array_equal(got, want)
    assert np.isnan(fast.joints[0]).any() and np.isfinite(fast.joints[1:]).all()


def test_canonical_params_keeps_the_body_and_comes_back_in_range():
    rng = np.random.default_rng(3)
    p = rng.uniform(-4, 4, size=(3000, 24))
    c = canonical_params(p)
    a, b = forward_kinematics(p, SHAPE), forward_kinematics(c, SHAPE)
    assert np.abs(a.joints - b.joints).max() < 1e-12
    # lower-limb frames may turn half a turn about their (round) axis: the axes agree
    assert np.abs(a.rotations[..., 2] - b.rotations[..., 2]).max() < 1e-12
    assert fraction_inside(c).mean() > fraction_inside(p).mean() + 0.15
    inside = random_params(rng, 100, spread=0.99)
    assert np.array_equal(canonical_params(inside), inside)
