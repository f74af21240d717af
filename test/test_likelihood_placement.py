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
from likelihood_scene import SHAPE, ring_cameras, true_pose

from hppf_ros.camera import Camera
from hppf_ros.camera.model import project_all
from hppf_ros.likelihood import placement
from hppf_ros.likelihood.body import BodyLikelihood, rigid_points
from hppf_ros.likelihood.jit import HAVE_NUMBA
from hppf_ros.model.kinematics import forward_kinematics

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")


def _numpy_points(pose, local, ids, n_points, cameras):
    """The NumPy path of ``BodyLikelihood._points``: world points, then ``project_all``."""
    local = local[ids][..., :n_points]
    world = rigid_points(pose.rotations[:, ids], pose.origins[:, ids], local)
    return project_all(cameras, world)


def _poses(n, dtype):
    rng = np.random.default_rng(n)
    params = true_pose()[None] + rng.normal(0, 0.3, (n, 24))
    params[0, :3] = [3.3, 3.3, 1.2]     # around the first camera: points behind it
    if n > 2:
        params[2, 5] = np.nan           # a broken particle
    return forward_kinematics(params.astype(dtype), SHAPE)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("n", [1, 33, 257])
@pytest.mark.parametrize("undistorted", [False, True])
def test_placement_is_the_numpy_projection_bit_for_bit(dtype, n, undistorted):
    cams = ring_cameras()
    if undistorted:
        cams = [Camera.look_at(c.name, c.centre, np.array([0.0, 0.0, 1.0]), c.width, c.height,
                               c.fx, c.fy, c.cx, c.cy) for c in cams]
    lik = BodyLikelihood(SHAPE, cams)
    local = lik._local.astype(dtype)
    pose = _poses(n, dtype)
    for ids in (np.arange(10), np.array([6, 8, 0])):
        uv, valid = placement.place_and_project(pose.rotations, pose.origins, local, ids,
                                                lik.n_interior, cams)
        want_uv, want_valid = _numpy_points(pose, local, ids, lik.n_interior, cams)
        assert uv.dtype == dtype and uv.shape == want_uv.shape
        np.testing.assert_array_equal(uv, want_uv)
        np.testing.assert_array_equal(valid, want_valid)
    assert not valid[0, 0].all()        # some points were behind the first camera


def test_uncovered_cameras_are_left_to_the_numpy_path():
    cams = ring_cameras()
    pose = _poses(4, np.float32)
    lik = BodyLikelihood(SHAPE, cams)
    assert placement.covers(cams)
    assert placement.place_and_project(pose.rotations, pose.origins, lik._local,
                                       np.arange(10), lik.n_interior, cams[:1]) is None
    skewed = Camera.look_at("S", cams[1].centre, np.array([0.0, 0.0, 1.0]), 656, 490,
                            700.0, 700.0, 320.0, 240.0, skew=0.01)
    assert not placement.covers([cams[0], skewed])
