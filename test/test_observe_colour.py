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

import cv2
import numpy as np
import pytest

from hppf_ros.likelihood.jit import HAVE_NUMBA
from hppf_ros.observe.colour import (
    NO_LABEL,
    ColourQuantiser,
    bhattacharyya_coefficient,
    bhattacharyya_distance,
    histograms,
)
from hppf_ros.observe.errors import ObserveError


def test_hsv_and_rgb_labels_match_the_formula():
    rng = np.random.default_rng(1)
    img = rng.integers(0, 256, (49, 65, 3), dtype=np.uint8)
    hsv = cv2.cvtColor(img, cv2.COLOR_RGB2HSV).astype(int)
    q = ColourQuantiser("hsv", [6, 3, 2])
    hue_bin = ((hsv[..., 0] + 15) % 180) * 6 // 180  # bins of 30 hue units, red centred
    want = (hue_bin * 3 + hsv[..., 1] * 3 // 256) * 2 + hsv[..., 2] * 2 // 256
    got = q.labels(img)
    assert got.dtype == np.int16 and got.shape == (49, 65) and q.n_bins == 36
    np.testing.assert_array_equal(got, want)
    rgb = img.astype(int)
    q = ColourQuantiser("rgb", [4, 4, 4])
    want = ((rgb[..., 0] // 64) * 4 + rgb[..., 1] // 64) * 4 + rgb[..., 2] // 64
    np.testing.assert_array_equal(q.labels(img), want)


@pytest.mark.parametrize("space", ["hsv", "rgb"])
@pytest.mark.parametrize("use_numba", [False, True])
def test_region_labels_are_the_frame_labels_there_and_no_label_elsewhere(space, use_numba):
    if use_numba and not HAVE_NUMBA:
        pytest.skip("numba is not available (or HPPF_NO_NUMBA is set)")
    rng = np.random.default_rng(14)
    img = rng.integers(0, 256, (49, 65, 3), dtype=np.uint8)
    q = ColourQuantiser(space, [8, 4, 4])
    want = q.labels(img, use_numba=False)
    np.testing.assert_array_equal(q.labels(img, use_numba=use_numba), want)
    for r0, r1, c0, c1 in [(3, 40, 7, 50), (0, 49, 0, 1), (48, 49, 64, 65), (5, 5, 9, 30)]:
        crop = img[r0:r1, c0:c1]  # a strided view, as an observation's region is
        got = q.labels(crop, (49, 65), (r0, c0), use_numba=use_numba)
        assert got.dtype == np.int16 and got.shape == (49, 65)
        np.testing.assert_array_equal(got[r0:r1, c0:c1], want[r0:r1, c0:c1])
        inside = np.zeros(got.shape, bool)
        inside[r0:r1, c0:c1] = True
        assert (got[~inside] == NO_LABEL).all()


def test_red_does_not_straddle_the_hue_wrap():
    rng = np.random.default_rng(5)
    red = np.clip(np.array([200, 40, 40]) + rng.normal(0, 4, (50, 50, 3)), 0, 255)
    labels = ColourQuantiser("hsv", [8, 4, 4]).labels(red.round().astype(np.uint8))
    hue = cv2.cvtColor(red.round().astype(np.uint8), cv2.COLOR_RGB2HSV)[..., 0]
    assert (hue > 170).any() and (hue < 10).any()  # the noise does cross the wrap
    assert np.bincount(labels.ravel() // 16).argmax() == 0
    assert (labels // 16 == 0).mean() == 1.0


def test_quantiser_rejects_bad_settings():
    with pytest.raises(ObserveError, match="colour_space"):
        ColourQuantiser("lab")
    with pytest.raises(ObserveError, match="colour_bins"):
        ColourQuantiser("hsv", [8, 4])


def test_histograms_match_a_direct_count():
    rng = np.random.default_rng(2)
    n_bins = 12
    labels = rng.integers(0, n_bins, (6, 3, 25))
    labels[0, 0, :5] = NO_LABEL
    valid = rng.random((6, 3, 25)) > 0.3
    valid[2, 1] = False  # a part with no visible point
    got = histograms(labels, n_bins, valid)
    assert got.shape == (6, 3, n_bins) and got.dtype == np.float64
    for p in range(6):
        for k in range(3):
            use = labels[p, k][valid[p, k] & (labels[p, k] >= 0)]
            want = np.zeros(n_bins)
            for b in use:
                want[b] += 1
            if len(use):
                want /= len(use)
            np.testing.assert_allclose(got[p, k], want, rtol=1e-6, atol=1e-7)
    assert not got[2, 1].any()
    np.testing.assert_allclose(got.sum(-1)[valid.any(-1)], 1.0, rtol=1e-6)


def test_bhattacharyya_identical_disjoint_and_direct():
    rng = np.random.default_rng(3)
    ref = histograms(rng.integers(0, 8, (4, 50)), 8)  # (parts, bins)
    same = np.broadcast_to(ref, (5, 4, 8))
    np.testing.assert_allclose(bhattacharyya_coefficient(same, ref), 1.0, rtol=1e-6)
    np.testing.assert_allclose(bhattacharyya_distance(same, ref), 0.0, atol=1e-6)
    a = histograms(np.array([[0, 1, 1, 2]]), 8)
    b = histograms(np.array([[5, 6, 7, 7]]), 8)
    np.testing.assert_allclose(bhattacharyya_distance(a, b), 1.0)
    hist = histograms(rng.integers(0, 8, (5, 4, 30)), 8)
    got = bhattacharyya_distance(hist, ref)
    for p in range(5):
        for k in range(4):
            bc = sum(np.sqrt(hist[p, k, i] * ref[k, i]) for i in range(8))
            assert got[p, k] == pytest.approx(np.sqrt(1 - bc), abs=1e-5)
    assert 0.0 < got.min() and got.max() < 1.0
