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

from hppf_ros.filters import resampling as rs


def test_systematic_counts_are_floor_or_ceil_of_expected():
    rng = np.random.default_rng(3)
    w = rng.random(50) ** 3
    for _ in range(200):
        idx = rs.systematic(w, rng)
        counts = np.bincount(idx, minlength=w.size)
        expected = w.size * w / w.sum()
        assert np.all(counts >= np.floor(expected) - 1e-9)
        assert np.all(counts <= np.ceil(expected) + 1e-9)
        assert idx.size == w.size


def test_systematic_is_unbiased():
    rng = np.random.default_rng(7)
    w = np.array([0.5, 0.25, 0.125, 0.0625, 0.0625])
    counts = np.zeros(w.size)
    trials = 4000
    for _ in range(trials):
        counts += np.bincount(rs.systematic(w, rng, n=7), minlength=w.size)
    mean = counts / (trials * 7)
    np.testing.assert_allclose(mean, w, atol=0.01)


def test_same_seed_same_indices():
    w = np.random.default_rng(0).random(100)
    a = rs.truncated_systematic(w, np.random.default_rng(42))
    b = rs.truncated_systematic(w, np.random.default_rng(42))
    np.testing.assert_array_equal(a, b)


def test_truncation_keeps_only_best_80_percent():
    rng = np.random.default_rng(1)
    # nearly flat weights: plain systematic would copy almost everyone once
    w = 1.0 + 0.01 * rng.random(200)
    idx = rs.truncated_systematic(w, rng, survival=0.8)
    best = set(np.argsort(-w)[:160])
    assert set(idx) <= best
    plain = rs.systematic(w, rng)
    assert len(set(plain) - best) > 20


def test_survivors_mask_size_and_ties():
    w = np.array([1.0, 1.0, 1.0, 1.0, 0.5])
    m = rs.survivors_mask(w, 0.8)
    assert m.sum() == 4 and not m[4]
    assert rs.survivors_mask(np.ones(3), 0.01).sum() == 1
    with pytest.raises(ValueError):
        rs.survivors_mask(w, 0.0)


def test_zero_weights_become_uniform_and_bad_weights_raise():
    np.testing.assert_allclose(rs.normalise(np.zeros(4)), 0.25)
    with pytest.raises(ValueError):
        rs.normalise(np.array([1.0, np.nan]))
    with pytest.raises(ValueError):
        rs.normalise(np.array([1.0, -1.0]))


def test_effective_sample_size():
    assert rs.effective_sample_size(np.ones(10)) == pytest.approx(10.0)
    assert rs.effective_sample_size(np.array([1.0, 0, 0, 0])) == pytest.approx(1.0)
