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

"""The AP matcher's column-wise sums are NumPy's own sums, bit for bit."""

import numpy as np
import pytest

from hppf_ros.motion.predict import last_axis_sum


@pytest.mark.parametrize("n", [1, 2, 7, 8, 9, 10, 15, 16, 17, 36, 64, 127, 128, 129])
def test_last_axis_sum_is_numpys_sum(n):
    rng = np.random.default_rng(n)
    x = rng.random((50, 80, n)) ** 3 * 1e3          # squares of whitened distances
    x[0, 0] = rng.normal(0, 1e8, n)                 # large, mixed-sign terms: order matters
    got = last_axis_sum(x)
    assert got.shape == (50, 80)
    np.testing.assert_array_equal(got, x.sum(axis=-1))
    if n >= 16:   # a plain left-to-right sum would differ somewhere: the test can fail
        plain = x[..., 0].copy()
        for i in range(1, n):
            plain += x[..., i]
        assert not np.array_equal(plain, x.sum(axis=-1))
