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

"""The compiled (numba) loops against their NumPy paths: occlusion, global counts, colour."""

import cv2
import numpy as np
import pytest
from likelihood_scene import SHAPE, ring_cameras, true_pose

from hppf_ros.likelihood import alignment
from hppf_ros.likelihood.footprint import footprints
from hppf_ros.likelihood.occlusion import HAVE_NUMBA, covered, covered_points_last
from hppf_ros.likelihood.parts import colour_match
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.model.shape import N_PARTS


def _scene(dtype):
    """60 perturbed poses in 4 cameras, with points spread over and around the footprints."""
    rng = np.random.default_rng(11)
    params = true_pose()[None] + rng.normal(0, 0.25, (60, 24)) * (np.arange(24) >= 3)
    params[7, 3:] = np.nan  # a broken particle: NaN footprints never cover anything
    fp = footprints(forward_kinematics(params.astype(dtype), SHAPE), SHAPE, ring_cameras())
    u, v, _area = alignment.samples(fp, 6, 3)                      # (S, C, P, 10)
    u = u + rng.normal(0, 4, u.shape).astype(dtype)
    u[0, 1, 3, 2] = np.nan                                        # a NaN point
    return fp, u, v


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_numba_kernel_and_numpy_path_agree(dtype):
    if not HAVE_NUMBA:
        pytest.skip("numba is not installed: only the NumPy path exists here")
    fp, u, v = _scene(dtype)
    parts_sets = [np.arange(N_PARTS), np.array([2, 3]), np.array([0]), np.array([9, 4, 1])]
    for parts in parts_sets:
        uu, vv = u[..., parts], v[..., parts]
        fast = covered(fp, parts, uu, vv, use_numba=True)
        slow = covered(fp, parts, uu, vv, use_numba=False)
        assert fast.shape == uu.shape
        np.testing.assert_array_equal(fast, slow)
        assert 0.02 < slow.mean() < 0.9        # a real mix of covered and visible points
        assert not slow[:, :, 7].any()          # the NaN particle
        last_u, last_v = np.moveaxis(uu, 0, -1), np.moveaxis(vv, 0, -1)
        np.testing.assert_array_equal(
            covered_points_last(fp, parts, last_u, last_v, use_numba=True),
            np.moveaxis(slow, 0, -1))
        np.testing.assert_array_equal(
            covered_points_last(fp, parts, last_u, last_v, use_numba=False),
            np.moveaxis(slow, 0, -1))


def test_numpy_path_points_last_is_the_transpose():
    fp, u, v = _scene(np.float32)
    parts = np.array([1, 5])
    first = covered(fp, parts, u[..., parts], v[..., parts], use_numba=False)
    last = covered_points_last(fp, parts, np.moveaxis(u[..., parts], 0, -1),
                               np.moveaxis(v[..., parts], 0, -1), use_numba=False)
    np.testing.assert_array_equal(last, np.moveaxis(first, 0, -1))
    assert first.any() and not first.all()


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_global_counts_numba_and_numpy_agree(dtype):
    """A and I of the global term: the fused loop sums in float64, NumPy in float32."""
    if not HAVE_NUMBA:
        pytest.skip("numba is not installed: only the NumPy path exists here")
    rng = np.random.default_rng(4)
    params = true_pose()[None] + rng.normal(0, 0.25, (40, 24)) * (np.arange(24) >= 3)
    params[5, 3:] = np.nan                                       # NaN areas spread (both)
    cams = ring_cameras()
    fp = footprints(forward_kinematics(params.astype(dtype), SHAPE), SHAPE, cams)
    masks = [(rng.random((cam.height, cam.width)) < 0.5).astype(np.uint8) for cam in cams]
    masks[1][:, : cams[1].width // 2] = 0                         # a half-empty view
    integrals = [cv2.integral(m, sdepth=cv2.CV_32S) for m in masks]
    fast = alignment.counts(fp, masks, integrals, 8, 4, 0.25, use_numba=True)
    slow = alignment.counts(fp, masks, integrals, 8, 4, 0.25, use_numba=False)
    np.testing.assert_array_equal(fast[0], slow[0])              # F: integer box sums, exact
    for f, s in zip(fast, slow, strict=True):
        assert np.array_equal(np.isnan(f), np.isnan(s))
        np.testing.assert_allclose(f, s, rtol=2e-6 if dtype == np.float32 else 1e-12,
                                   atol=1e-3)
    area, on_fg = slow[1], slow[2]
    ok = ~np.isnan(area)
    assert ok.sum() == area.size - len(cams)
    assert (area[ok] > 100).all() and (on_fg[ok] < area[ok]).all()


@pytest.mark.parametrize("n_pts", [5, 24, 37, 130])
def test_colour_match_numba_is_bit_identical(n_pts):
    """Rows with no counted point, NO_LABEL points, short rows (plain sum), long rows."""
    if not HAVE_NUMBA:
        pytest.skip("numba is not installed: only the NumPy path exists here")
    rng = np.random.default_rng(n_pts)
    n_bins = 128
    labels = rng.integers(-1, 12, (4, 50, 3, n_pts)).astype(np.int16)  # few bins: repeats
    counted = rng.random(labels.shape) < 0.8
    counted[0, 0] = False
    reference = rng.random((4, 1, 3, n_bins)) ** 4
    reference /= reference.sum(-1, keepdims=True)
    fast = colour_match(labels, counted, reference, n_bins, use_numba=True)
    slow = colour_match(labels, counted, reference, n_bins, use_numba=False)
    np.testing.assert_array_equal(fast, slow)
    assert (fast[0, 0] == 0).all() and 0.05 < fast[1:].mean() < 0.95
