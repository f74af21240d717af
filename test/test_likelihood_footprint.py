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

"""Part footprint quads and the depth-ordered occlusion test, against exact rasterisation."""

import cv2
import numpy as np
import pytest
from likelihood_scene import SHAPE, ring_cameras, true_pose

from hppf_ros.camera import Camera
from hppf_ros.likelihood import covered, footprints, rasterise_parts
from hppf_ros.likelihood.occlusion import candidate_pairs
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.model.params import PARAM_INDEX
from hppf_ros.model.shape import N_PARTS, PART_INDEX


def _quad_mask(fp, c, p, k, shape):
    """Pixel centres inside footprint quad (c, p, k), by its half-plane lines."""
    vv, uu = np.mgrid[0:shape[0], 0:shape[1]].astype(float)
    lines = fp.lines[:, :, c, p, k]
    inside = np.ones(shape, bool)
    for l0, l1, l2 in lines:
        inside &= l0 * uu + l1 * vv + l2 > 0
    return inside


def test_quads_circumscribe_the_exact_part_outlines():
    cams = ring_cameras()
    pose = forward_kinematics(true_pose()[None], SHAPE)
    fp = footprints(pose, SHAPE, cams)
    for c, cam in enumerate(cams):
        for k in range(N_PARTS):
            exact = rasterise_parts(pose, SHAPE, cam, parts=[k])[0] > 0
            quad = _quad_mask(fp, c, 0, k, exact.shape)
            # the quad holds every pixel of the exact outline, up to a pixel at the border
            # (the sides and caps are tangents at single rim points) ...
            grown = cv2.dilate(quad.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
            assert (exact & ~grown).sum() <= 2, (cam.name, k)
            assert (exact & ~quad).sum() <= 0.05 * exact.sum(), (cam.name, k)
            # ... and is not much larger (corners beyond the end ellipses)
            assert quad.sum() < 1.25 * exact.sum() + 20, (cam.name, k, quad.sum(), exact.sum())
            u0, v0, u1, v1 = fp.box[:, c, 0, k]
            rows, cols = np.nonzero(quad)
            assert u0 <= cols.min() and cols.max() <= u1 and v0 <= rows.min() <= rows.max() <= v1


def test_foreshortened_part_is_covered_by_its_caps():
    """A forearm pointing at the camera projects to a blob, not a thin line."""
    p = true_pose()
    cam = Camera.look_at("front", np.array([3.0, 0.3, 1.3]), np.array([0.0, 0.0, 1.0]),
                         656, 490, 765.0, 765.0, 328.0, 245.0)
    p[PARAM_INDEX["body_yaw"]] = 0.0
    p[PARAM_INDEX["left_shoulder_flexion"]] = np.pi / 2   # upper arm forward, towards +x
    p[PARAM_INDEX["left_elbow_flexion"]] = 0.0
    p[PARAM_INDEX["left_shoulder_abduction"]] = 0.0
    pose = forward_kinematics(p[None], SHAPE)
    fp = footprints(pose, SHAPE, [cam])
    k = PART_INDEX["left_lower_arm"]
    exact = rasterise_parts(pose, SHAPE, cam, parts=[k])[0] > 0
    quad = _quad_mask(fp, 0, 0, k, exact.shape)
    assert exact.sum() > 300
    grown = cv2.dilate(quad.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0
    assert (exact & ~grown).sum() <= 2
    assert quad.sum() < 1.3 * exact.sum()


def _points_first(values, lead=(1, 1, 1)):
    """Pixel coordinates as an (N, C, P, K) array, the same points for every (c, p, k)."""
    values = np.asarray(values, dtype=float)
    return np.ascontiguousarray(np.broadcast_to(values.reshape((-1,) + (1,) * len(lead)),
                                                (len(values),) + lead))


def _side_scene():
    """Upright, arms hanging, facing +x; one camera exactly at the subject's left."""
    p = np.zeros(24)
    p[PARAM_INDEX["root_z"]] = 0.95
    cam = Camera.look_at("left", np.array([0.0, 4.0, 1.1]), np.array([0.0, 0.0, 1.1]),
                         656, 490, 765.0, 765.0, 328.0, 245.0)
    return p, cam


def test_part_fully_behind_the_torso_is_all_covered():
    p, cam = _side_scene()
    pose = forward_kinematics(p[None], SHAPE)
    fp = footprints(pose, SHAPE, [cam])
    far = PART_INDEX["right_upper_arm"]
    near = PART_INDEX["left_upper_arm"]
    torso = PART_INDEX["torso"]
    # measurement points: dense pixels of each part's exact outline
    labels = rasterise_parts(pose, SHAPE, cam, parts=[far])[0]
    rows, cols = np.nonzero(labels)
    # points-first layout (N, C, P, K)
    cov = covered(fp, np.array([far]), _points_first(cols), _points_first(rows))
    assert cov.shape == (len(cols), 1, 1, 1)
    assert cov.mean() > 0.99
    # the arm on the camera's side and the torso itself are not hidden
    for part in (near, torso):
        labels = rasterise_parts(pose, SHAPE, cam, parts=[part])[0]
        rows, cols = np.nonzero(labels)
        cov = covered(fp, np.array([part]), _points_first(cols), _points_first(rows))
        if part == near:
            assert cov.mean() == 0.0
        else:
            # the near arm (and leg) hide strips of the torso: the z-buffer says which
            zbuf = rasterise_parts(pose, SHAPE, cam)[0]
            hidden = zbuf[rows, cols] != torso + 1
            assert 0.1 < hidden.mean() < 0.6
            assert np.mean(cov[:, 0, 0, 0] == hidden) > 0.97


def test_covered_matches_a_dense_rasterised_z_buffer():
    """Every part's points vs the painter's-order label image: hidden = another label."""
    cams = ring_cameras()
    rng = np.random.default_rng(3)
    params = true_pose()[None] + rng.normal(0, 0.15, (3, 24)) * (np.arange(24) >= 3)
    pose = forward_kinematics(params, SHAPE)
    fp = footprints(pose, SHAPE, cams)
    agree, total = 0, 0
    for c, cam in enumerate(cams):
        zbuf = rasterise_parts(pose, SHAPE, cam)
        for p in range(3):
            for k in range(N_PARTS):
                own = rasterise_parts(forward_kinematics(params[p:p + 1], SHAPE), SHAPE, cam,
                                      parts=[k])[0] > 0
                rows, cols = np.nonzero(own)
                lead = (len(cams), 3, 1)
                cov = covered(fp, np.array([k]), _points_first(cols, lead),
                              _points_first(rows, lead))[:, c, p, 0]
                truth = zbuf[p, rows, cols] != k + 1
                agree += np.sum(cov == truth)
                total += len(rows)
    # differences only along footprint borders (quad vs exact outline)
    assert agree / total > 0.97


def test_candidate_pairs_are_nearer_and_overlapping():
    cams = ring_cameras()
    rng = np.random.default_rng(5)
    params = true_pose()[None] + rng.normal(0, 0.2, (50, 24)) * (np.arange(24) >= 3)
    fp = footprints(forward_kinematics(params, SHAPE), SHAPE, cams)
    parts = np.array([2, 3, 6])
    c, p, k, j = candidate_pairs(fp, parts)
    assert c.size > 0
    assert np.all(fp.depth[c, p, j] < fp.depth[c, p, parts[k]])
    assert np.all(j != parts[k])
    key = ((c * 50 + p) * 3 + k) * 10 + j
    assert np.all(np.diff(key) > 0)  # lexicographic, no duplicates
    # brute force over all (c, p, k, j)
    count = 0
    for cc in range(len(cams)):
        for pp in range(50):
            for part in parts:
                for jj in range(N_PARTS):
                    bi, bj = fp.box[:, cc, pp, part], fp.box[:, cc, pp, jj]
                    overlap = (bj[0] < bi[2] and bi[0] < bj[2] and bj[1] < bi[3]
                               and bi[1] < bj[3])
                    count += bool(fp.depth[cc, pp, jj] < fp.depth[cc, pp, part] and overlap)
    assert count == c.size


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_footprints_keep_dtype_and_batch(dtype):
    cams = ring_cameras()
    rng = np.random.default_rng(2)
    params = (true_pose()[None] + rng.normal(0, 0.1, (7, 24))).astype(dtype)
    fp = footprints(forward_kinematics(params, SHAPE), SHAPE, cams)
    assert fp.corners.dtype == dtype and fp.lines.dtype == dtype
    assert fp.corners.shape == (2, 4, 4, 7, 10) and fp.quads().shape == (4, 7, 10, 4, 2)
    one = footprints(forward_kinematics(params[3:4], SHAPE), SHAPE, cams)
    tol = 1e-3 if dtype == np.float32 else 1e-9
    np.testing.assert_allclose(one.corners[..., 0, :], fp.corners[..., 3, :], atol=tol)
    np.testing.assert_allclose(one.depth[:, 0], fp.depth[:, 3], rtol=1e-6)


def test_every_quad_runs_counter_clockwise_so_its_half_planes_hold_its_centre():
    cams = ring_cameras()
    rng = np.random.default_rng(9)
    params = true_pose()[None] + rng.normal(0, 1.0, (300, 24)) * (np.arange(24) >= 3)
    fp = footprints(forward_kinematics(params, SHAPE), SHAPE, cams)
    cu, cv = fp.corners
    area2 = sum(cu[k] * cv[(k + 1) % 4] - cu[(k + 1) % 4] * cv[k] for k in range(4))
    assert np.all(area2 > 0)
    mu, mv = cu.mean(0), cv.mean(0)
    forms = fp.lines[:, 0] * mu + fp.lines[:, 1] * mv + fp.lines[:, 2]
    assert np.all(forms > 0)


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize("n_particles", [17, 200])     # serial build, threaded build
def test_compiled_footprints_are_the_numpy_ones_bit_for_bit(dtype, n_particles):
    from hppf_ros.likelihood.jit import HAVE_NUMBA

    if not HAVE_NUMBA:
        pytest.skip("numba is not installed: only the NumPy path exists here")
    rng = np.random.default_rng(n_particles)
    params = true_pose()[None] + rng.normal(0, 0.3, (n_particles, 24)) * (np.arange(24) >= 3)
    params[1, 3:] = np.nan                  # a broken particle: NaN everywhere
    params[2, :2] += 4.0                    # partly behind some cameras (ring of 4.5 m)
    pose = forward_kinematics(params.astype(dtype), SHAPE)
    cams = ring_cameras()
    fast = footprints(pose, SHAPE, cams, use_numba=True)
    slow = footprints(pose, SHAPE, cams, use_numba=False)
    for name in ("depth", "corners", "lines", "box", "in_front"):
        a, b = getattr(fast, name), getattr(slow, name)
        assert a.dtype == b.dtype and a.shape == b.shape, name
        np.testing.assert_array_equal(a, b, err_msg=name)
    assert not slow.in_front[:, 2].all() and slow.in_front[:, 0].all()
    assert np.isnan(slow.corners[:, :, :, 1]).all()
