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

from hppf_ros.observe.errors import ObserveError
from hppf_ros.observe.sampling import box_sums, pixel_index, sample, take


def _direct(map_, uv, valid):
    height, width = map_.shape
    out = np.zeros(uv.shape[:-1], np.float32)
    for idx in np.ndindex(*uv.shape[:-1]):
        u, v = uv[idx]
        if valid is not None and not valid[idx]:
            continue
        if not (np.isfinite(u) and np.isfinite(v)):
            continue
        col, row = int(np.floor(u + 0.5)), int(np.floor(v + 0.5))
        if 0 <= col < width and 0 <= row < height:
            out[idx] = map_[row, col]
    return out


def test_sample_matches_direct_loop_including_outside_points():
    rng = np.random.default_rng(3)
    height, width = 37, 53
    map_ = rng.random((height, width), dtype=np.float32) + 0.5  # no zeros: 0 means "outside"
    uv = np.stack(
        [rng.uniform(-5, width + 5, (7, 4, 30)), rng.uniform(-5, height + 5, (7, 4, 30))], -1
    )
    uv[0, 0, :6] = [[-0.5, 0], [-0.5001, 0], [width - 0.5, 0], [width - 0.5001, 3],
                    [2, height - 0.5], [2, -0.5]]
    uv[1, 1, 0] = [np.nan, 3]
    uv[1, 1, 1] = [4, np.inf]
    valid = rng.random((7, 4, 30)) > 0.2
    got = sample(map_, uv, valid)
    want = _direct(map_, uv, valid)
    assert got.dtype == np.float32 and got.shape == (7, 4, 30)
    np.testing.assert_array_equal(got, want)
    # The boundary cases: -0.5 is in column 0, width - 0.5 is outside, height - 0.5 too.
    assert got[0, 0, 0] == map_[0, 0] or not valid[0, 0, 0]
    assert got[0, 0, 1] == 0 and got[0, 0, 2] == 0 and got[0, 0, 4] == 0
    assert got[1, 1, 0] == 0 and got[1, 1, 1] == 0
    outside = ~pixel_index(uv, map_.shape, valid)[1]
    assert outside.sum() > 100  # the random points really exercise the outside branch
    np.testing.assert_array_equal(sample(map_, uv), _direct(map_, uv, None))


def test_take_reuses_indices_for_labels_with_fill():
    rng = np.random.default_rng(4)
    labels = rng.integers(0, 128, (20, 30)).astype(np.int16)
    uv = np.stack([rng.uniform(-3, 33, 500), rng.uniform(-3, 23, 500)], -1)
    flat, inside = pixel_index(uv, labels.shape)
    got = take(labels, flat, inside, fill=-1)
    assert got.dtype == np.int16
    for (u, v), g, ok in zip(uv, got, inside, strict=True):
        col, row = int(np.floor(u + 0.5)), int(np.floor(v + 0.5))
        if 0 <= col < 30 and 0 <= row < 20:
            assert ok and g == labels[row, col]
        else:
            assert not ok and g == -1


def test_sample_rejects_bad_shapes():
    with pytest.raises(ObserveError, match=r"\(\.\.\., 2\)"):
        sample(np.zeros((4, 4), np.float32), np.zeros((5, 3)))
    with pytest.raises(ObserveError, match="valid"):
        sample(np.zeros((4, 4), np.float32), np.zeros((5, 2)), np.ones(4, bool))


def test_box_sums_match_direct_sums():
    rng = np.random.default_rng(5)
    mask = (rng.random((40, 60)) > 0.6).astype(np.uint8)
    integral = cv2.integral(mask, sdepth=cv2.CV_32S)
    boxes = np.stack(
        [rng.integers(-10, 70, 200), rng.integers(-10, 50, 200),
         rng.integers(-10, 70, 200), rng.integers(-10, 50, 200)], -1
    ).reshape(20, 10, 4)
    got = box_sums(integral, boxes)
    for idx in np.ndindex(20, 10):
        c0, r0, c1, r1 = (int(x) for x in boxes[idx])
        c0, c1 = np.clip([c0, c1], 0, 60)
        r0, r1 = np.clip([r0, r1], 0, 40)
        want = mask[r0:r1, c0:c1].sum() if (c1 > c0 and r1 > r0) else 0
        assert got[idx] == want
