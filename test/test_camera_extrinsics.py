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

"""TF world -> <cam>_optical_frame from a Camera and back (ros-conventions.md 4.3)."""

import dataclasses
import math

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from hppf_ros.camera import CalibrationError, Camera
from hppf_ros.camera.extrinsics import (
    camera_pose_from_transform,
    camera_to_transform,
    optical_frame_id,
)


def cameras():
    for az in (45.0, 135.0, 225.0, 315.0):
        a = math.radians(az)
        yield Camera.look_at(
            f"C{int(az)}", [4.0 * math.cos(a), 4.0 * math.sin(a), 1.5], [0.2, -0.1, 1.0],
            656, 490, fx=765.0, fy=764.0, cx=327.5, cy=244.5, dist=[-0.2, 0.1, 0.0, 0.0, 0.0],
        )


@pytest.mark.parametrize("cam", list(cameras()), ids=lambda c: c.name)
def test_transform_is_the_camera_pose_in_the_world(cam):
    trans, quat = camera_to_transform(cam)
    assert trans.shape == (3,) and quat.shape == (4,)
    np.testing.assert_allclose(np.linalg.norm(quat), 1.0, atol=1e-15)
    rot = Rotation.from_quat(quat)  # scalar-last (x, y, z, w), as ROS
    # the transform maps optical-frame coordinates into the world: the origin is the centre,
    # the optical z axis looks at the target and the optical y axis points down
    np.testing.assert_allclose(trans, cam.centre, atol=1e-15)
    look = rot.apply([0.0, 0.0, 1.0])
    to_target = np.array([0.2, -0.1, 1.0]) - trans
    np.testing.assert_allclose(look, to_target / np.linalg.norm(to_target), atol=1e-12)
    assert rot.apply([0.0, 1.0, 0.0])[2] < -0.9
    # a world point expressed in the optical frame through the transform == world_to_camera
    X = np.random.default_rng(0).uniform([-1, -1, 0], [1, 1, 2], size=(500, 3))
    x_opt = rot.inv().apply(X - trans)
    np.testing.assert_allclose(x_opt, cam.world_to_camera(X), rtol=0, atol=1e-12)


@pytest.mark.parametrize("cam", list(cameras()), ids=lambda c: c.name)
def test_round_trip_projects_the_same(cam):
    R, t = camera_pose_from_transform(*camera_to_transform(cam))
    np.testing.assert_allclose(R, cam.R, rtol=0, atol=1e-14)
    np.testing.assert_allclose(t, cam.t, rtol=0, atol=1e-14)
    back = dataclasses.replace(cam, R=R, t=t)
    X = np.random.default_rng(1).uniform([-1, -1, 0], [1, 1, 2], size=(500, 3))
    np.testing.assert_allclose(back.project(X)[0], cam.project(X)[0], rtol=0, atol=1e-10)
    # the classic bug, using the transform itself as world->camera, is far off (or behind)
    trans, quat = camera_to_transform(cam)
    bug = dataclasses.replace(cam, R=Rotation.from_quat(quat).as_matrix(), t=trans)
    uv_bug, ok_bug = bug.project(X)
    uv, _ = cam.project(X)
    assert np.all(~ok_bug | (np.linalg.norm(uv_bug - uv, axis=-1) > 50.0))


def test_known_point_through_a_hand_built_transform():
    # a camera 3 m along +x at 1 m height looking back at the world origin's axis (-x)
    trans = np.array([3.0, 0.0, 1.0])
    # optical axes in world coordinates: z = -x_w, x = +y_w (right when facing -x), y = -z_w
    R_opt_in_world = np.column_stack([[0, 1, 0], [0, 0, -1], [-1, 0, 0]]).astype(float)
    quat = Rotation.from_matrix(R_opt_in_world).as_quat()
    R, t = camera_pose_from_transform(trans, quat)
    cam = Camera("C1", 640, 480, 500.0, 500.0, 319.5, 239.5, 0.0, None, R, t)
    uv, valid = cam.project(np.array([[0.0, 0.0, 1.0], [0.0, 0.3, 1.0], [0.0, 0.0, 1.6],
                                      [6.0, 0.0, 1.0]]))
    np.testing.assert_array_equal(valid, [True, True, True, False])  # last one is behind
    np.testing.assert_allclose(uv[0], [319.5, 239.5], atol=1e-12)
    np.testing.assert_allclose(uv[1], [319.5 + 500 * 0.3 / 3, 239.5], atol=1e-12)
    np.testing.assert_allclose(uv[2], [319.5, 239.5 - 500 * 0.6 / 3], atol=1e-12)
    assert optical_frame_id("C1") == "C1_optical_frame"


def test_bad_transforms_are_rejected():
    with pytest.raises(CalibrationError, match="not normalised"):
        camera_pose_from_transform([0, 0, 0], [0, 0, 0, 2.0])
    with pytest.raises(CalibrationError, match="rotation must be 4 finite"):
        camera_pose_from_transform([0, 0, 0], [0, 0, math.nan, 1.0])
    with pytest.raises(CalibrationError, match="translation must be 3 finite"):
        camera_pose_from_transform([0, 0], [0, 0, 0, 1.0])
    # slightly denormalised (as after float32 storage) is normalised, not rejected
    R, _ = camera_pose_from_transform([0, 0, 0], [0, 0, 0.05, 1.0])
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-15)
