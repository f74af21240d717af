"""The compiled occlusion kernel against the NumPy path: the same booleans, both layouts."""

import cv2
import numpy as np
import pytest
from likelihood_scene import SHAPE, ring_cameras, true_pose

from hppf_ros.likelihood import alignment
from hppf_ros.likelihood.footprint import footprints
from hppf_ros.likelihood.occlusion import HAVE_NUMBA, covered, covered_points_last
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
    for f, s in zip(fast, slow, strict=True):
        assert np.array_equal(np.isnan(f), np.isnan(s))
        np.testing.assert_allclose(f, s, rtol=2e-6 if dtype == np.float32 else 1e-12,
                                   atol=1e-3)
    area, on_fg = slow[1], slow[2]
    ok = ~np.isnan(area)
    assert ok.sum() == area.size - len(cams)
    assert (area[ok] > 100).all() and (on_fg[ok] < area[ok]).all()
