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

import math

import numpy as np

from hppf_ros.observe.edges import (
    SOBEL_NORMALISER,
    edge_mask,
    gradient_magnitude,
    grey,
    non_edges,
    proximity,
)


def _grey_rgb(values):
    return np.repeat(np.asarray(values, np.uint8)[..., None], 3, axis=2)


def _step(height, width, col, low, step):
    img = np.full((height, width), low, np.uint8)
    img[:, col:] = low + step
    return _grey_rgb(img)


def test_step_edge_marks_the_two_flanking_columns_above_threshold():
    # A step of h grey levels reads (4 h / 255) / 8 = h / 510 on both flanking pixels:
    # 11 levels -> 0.0216 > 0.02 (edge), 10 levels -> 0.0196 (no edge).
    img = _step(30, 40, 17, 100, 11)
    mag = gradient_magnitude(grey(img))
    np.testing.assert_allclose(mag[:, 16], 11 / 510, rtol=1e-5)
    np.testing.assert_allclose(mag[:, 17], 11 / 510, rtol=1e-5)
    assert mag[:, [*range(16), *range(18, 40)]].max() == 0.0
    edges = edge_mask(img, 0.02)
    assert edges.dtype == np.uint8
    assert set(np.flatnonzero(edges.any(axis=0))) == {16, 17}
    assert edges[:, 16:18].all()
    assert not edge_mask(_step(30, 40, 17, 100, 10), 0.02).any()
    # Strict threshold: exactly at the magnitude is not an edge.
    assert not edge_mask(img, float(mag[5, 16])).any()


def test_horizontal_step_and_replicated_borders():
    img = np.full((30, 40), 50, np.uint8)
    img[12:, :] = 90
    edges = edge_mask(_grey_rgb(img), 0.02)
    assert set(np.flatnonzero(edges.any(axis=1))) == {11, 12}
    assert edges[11:13].all()  # no border artefacts at the first and last column
    # A flat image has no edges, even at its border.
    assert not edge_mask(_grey_rgb(np.full((10, 10), 200)), 0.0).any()


def test_normalisation_is_fixed_and_matlab_like():
    # The largest response of the /8 Sobel on [0, 1] is sqrt(20)/8, reached by a corner.
    corner = np.zeros((7, 7), np.uint8)
    corner[:4, 4:] = 255
    corner[4:, 3:] = 255
    mag = gradient_magnitude(corner)
    assert SOBEL_NORMALISER == 8.0
    np.testing.assert_allclose(mag.max(), math.sqrt(20) / 8, rtol=1e-5)
    # The same step means the same magnitude whatever else is in the frame.
    plain = gradient_magnitude(grey(_step(20, 20, 10, 100, 20)))
    busy = _step(20, 40, 10, 100, 20)
    busy[:, 30:] = 255
    np.testing.assert_allclose(gradient_magnitude(grey(busy))[:, 9], plain[:, 9], rtol=1e-6)


def test_sensor_noise_rarely_makes_edges():
    rng = np.random.default_rng(0)
    img = np.clip(128 + rng.normal(0, 5, (300, 300, 3)), 0, 255).round().astype(np.uint8)
    assert edge_mask(img, 0.02).mean() < 0.01
    # Normalising by the largest possible magnitude instead would mark many noise pixels.
    assert edge_mask(img, 0.02 * math.sqrt(20) / 8).mean() > 0.1


def test_proximity_is_exp_of_distance_to_nearest_edge():
    img = _step(20, 60, 20, 100, 40)
    non_edge = non_edges(grey(img), 0.02)
    prox = proximity(non_edge, 3.0)
    assert prox.dtype == np.float32 and prox.flags.c_contiguous and prox.shape == (20, 60)
    np.testing.assert_allclose(prox[:, 19:21], 1.0)
    for col in (25, 30, 40):  # nearest edge column is 20
        np.testing.assert_allclose(prox[:, col], math.exp(-(col - 20) / 3.0), rtol=1e-5)
    for col in (0, 10, 15):  # nearest edge column is 19
        np.testing.assert_allclose(prox[:, col], math.exp(-(19 - col) / 3.0), rtol=1e-5)
    flat = non_edges(grey(_grey_rgb(np.full((8, 8), 9))), 0.02)
    assert not proximity(flat, 3.0).any()
