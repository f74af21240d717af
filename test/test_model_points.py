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

from hppf_ros.config import ModelConfig
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.model.params import HIGH, LOW
from hppf_ros.model.points import (
    PartPoints,
    contour_points,
    directions_to_world,
    interior_points,
    ring_layout,
    surface_rings,
    to_world,
)
from hppf_ros.model.shape import N_PARTS, BodyShape

SHAPE = BodyShape.default()


def frustum_coords(shape, local):
    """Normalised radius (1 on the surface) and fractional height of part-frame points."""
    t = local[..., 2] / shape.lengths[:, None]
    r = shape.radii[:, :1] + (shape.radii[:, 1:] - shape.radii[:, :1]) * t
    rho = np.hypot(local[..., 0] / r, local[..., 1] / (r * shape.aspect[:, None]))
    return rho, t


def test_interior_points_strictly_inside_and_spread():
    pts = interior_points(SHAPE, 24)
    assert pts.shape == (N_PARTS, 24, 3)
    rho, t = frustum_coords(SHAPE, pts)
    assert rho.max() < 1 and t.min() > 0 and t.max() < 1
    assert np.allclose(np.diff(np.sort(t[0])), 1 / 24)          # equally spaced along the axis
    # the cross-section is covered: every quadrant and both radial halves get points
    ang = np.arctan2(pts[0, :, 1], pts[0, :, 0])
    assert len(np.unique(np.floor(ang / (np.pi / 2)) % 4)) == 4
    assert (rho[0] < 0.5).sum() >= 4 and (rho[0] > 0.7).sum() >= 8
    assert np.array_equal(pts, interior_points(SHAPE, 24))


def test_surface_rings_on_the_surface_with_outward_normals():
    assert ring_layout(16) == (2, 8) and ring_layout(24) == (3, 8) and ring_layout(7) == (1, 7)
    pts, nrm = surface_rings(SHAPE, 16)
    rho, t = frustum_coords(SHAPE, pts)
    assert np.allclose(rho, 1) and np.allclose(np.unique(t.round(9)), [0.25, 0.75])
    assert np.allclose(np.linalg.norm(nrm, axis=-1), 1)
    # a point pushed along its normal leaves the frustum, pulled back enters it
    rho_out, _ = frustum_coords(SHAPE, pts + 1e-3 * nrm)
    rho_in, _ = frustum_coords(SHAPE, pts - 1e-3 * nrm)
    assert np.all(rho_out > 1) and np.all(rho_in < 1)
    # the normal is perpendicular to the surface along the generator line (tapering torso)
    k = 0
    gen = np.array([SHAPE.radii[k, 1] - SHAPE.radii[k, 0], 0, SHAPE.lengths[k]])
    i = np.argmin(np.abs(pts[k, :, 1]) + (pts[k, :, 0] < 0))    # a point at theta ~ 0
    assert abs(nrm[k, i] @ gen) < 1e-3 * np.linalg.norm(gen)


def test_part_points_from_config_and_to_world():
    pp = PartPoints.build(SHAPE, ModelConfig(interior_points=10, outline_points=12))
    assert pp.interior.shape == (10, 10, 3) and pp.outline.shape == (10, 12, 3)
    rng = np.random.default_rng(0)
    params = LOW + (HIGH - LOW) * rng.uniform(size=(7, 24))
    pose = forward_kinematics(params.astype(np.float32), SHAPE)
    w = to_world(pp.interior, pose.rotations, pose.origins)
    assert w.shape == (7, 10, 10, 3) and w.dtype == np.float32
    # back to part frames gives the local points again
    back = np.einsum("pkji,pknj->pkni", pose.rotations, w - pose.origins[:, :, None])
    assert np.abs(back - pp.interior).max() < 1e-5
    n = directions_to_world(pp.outline_normals, pose.rotations)
    assert np.allclose(np.linalg.norm(n, axis=-1), 1, atol=1e-5)


def test_contour_points_are_where_the_view_ray_grazes_the_surface():
    rng = np.random.default_rng(1)
    params = (LOW + HIGH) / 2 + 0.5 * (HIGH - LOW) / 2 * rng.uniform(-1, 1, size=(5, 24))
    params[:, :3] = [0.0, 0.0, 0.9]
    pose = forward_kinematics(params, SHAPE)
    cams = np.array([[4.0, 0.0, 1.5], [0.0, -4.0, 2.0], [-3.0, 3.0, 1.0]])
    pts, valid = contour_points(SHAPE, pose.rotations, pose.origins, cams, 8)
    assert pts.shape == (5, 3, 10, 8, 3) and valid.all()
    # in part frames: on the surface, and the normal is perpendicular to the ray
    local = np.einsum("pkji,pcknj->pckni", pose.rotations,
                      pts - pose.origins[:, None, :, None, :])
    rho, _ = frustum_coords(SHAPE, local.reshape(-1, 10, 8, 3).transpose(1, 0, 2, 3)
                            .reshape(10, -1, 3))
    assert np.allclose(rho, 1)
    theta = np.arctan2(local[..., 1] / SHAPE.aspect[:, None], local[..., 0])
    t = local[..., 2] / SHAPE.lengths[:, None]
    k = SHAPE.aspect[:, None]
    slope = ((SHAPE.radii[:, 1] - SHAPE.radii[:, 0]) / SHAPE.lengths)[:, None]
    normal = np.stack(np.broadcast_arrays(k * np.cos(theta), np.sin(theta), -k * slope), -1)
    normal_w = np.einsum("pkij,pcknj->pckni", pose.rotations, normal)
    ray = pts - cams[None, :, None, None, :]
    cosang = (normal_w * ray).sum(-1) / np.linalg.norm(normal_w, axis=-1) / \
        np.linalg.norm(ray, axis=-1)
    assert np.abs(cosang).max() < 1e-9
    assert np.allclose(np.unique(t.round(9)), [0.125, 0.375, 0.625, 0.875])
    # the two points of a ring are on opposite sides of the axis as seen from the camera
    assert np.all(np.linalg.norm(pts[..., 0, :] - pts[..., 1, :], axis=-1) > 0.02)


def test_contour_from_inside_the_cone_is_flagged():
    pose = forward_kinematics(np.r_[0, 0, 0.9, np.zeros(21)][None], SHAPE)
    cam = np.array([[0.02, 0.01, 1.1]])       # inside the torso
    _, valid = contour_points(SHAPE, pose.rotations, pose.origins, cam, 4)
    assert not valid[0, 0, 0].any() and valid[0, 0, 2:6].all()  # arms still seen
    with pytest.raises(ValueError, match="even"):
        contour_points(SHAPE, pose.rotations, pose.origins, cam, 3)
