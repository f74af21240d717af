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

"""Observing a region: the full-frame maps inside it, background outside (real OpenCV)."""

import numpy as np
import pytest
from likelihood_scene import SHAPE, _noisy, background, compose, ring_cameras, true_pose

from hppf_ros.config import ObserveConfig
from hppf_ros.likelihood import rasterise_parts
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.observe import NO_LABEL, Observer, region_around

#: How far inside the region the maps must be the full-frame ones: the blur's reach
#: (4 sigma at the default 2 px) plus the 10-pixel blobs that the border can cut.
INNER_PX = 12


@pytest.fixture(scope="module")
def frames():
    rng = np.random.default_rng(2)
    cam = ring_cameras()[0]
    body = forward_kinematics(true_pose()[None], SHAPE)
    bg = background(rng)
    labels = rasterise_parts(body, SHAPE, cam)[0]
    empty = [_noisy(rng, bg) for _ in range(6)]
    image = _noisy(rng, compose(bg, labels))
    return empty, image, labels


def _body_box(labels):
    rows, cols = np.nonzero(labels)
    return cols.min(), rows.min(), cols.max(), rows.max()


@pytest.mark.parametrize(("model", "sigma_px"), [("gaussian", 2.0), ("adaptive", 2.0),
                                                 ("gaussian", 0.0)])
def test_region_maps_are_the_full_frame_maps_inside_and_background_outside(frames, model,
                                                                            sigma_px):
    empty, image, labels = frames
    cfg = ObserveConfig(adaptive_warmup_frames=3, foreground_blur_sigma_px=sigma_px)

    def observer():
        obs = Observer("C1", cfg, empty if model == "gaussian" else None)
        if model == "adaptive":          # the same history for both observers
            for f in empty:
                obs.observe(f)
        return obs

    full = observer().observe(image)
    region = region_around(_body_box(labels), 0.2, 8, image.shape[:2])
    part = observer().observe(image, region)
    c0, r0, c1, r1 = region
    assert 0.02 < (c1 - c0) * (r1 - r0) / labels.size < 0.5      # a real crop of the image
    assert full.foreground[labels > 0].mean() > 0.8                 # the body is foreground
    inner = (slice(r0 + INNER_PX, r1 - INNER_PX), slice(c0 + INNER_PX, c1 - INNER_PX))
    for name in ("foreground", "foreground_map", "colour"):
        a, b = getattr(full, name), getattr(part, name)
        assert a.shape == b.shape and a.dtype == b.dtype
        np.testing.assert_array_equal(b[inner], a[inner], err_msg=name)
    np.testing.assert_array_equal(part.colour[r0:r1, c0:c1], full.colour[r0:r1, c0:c1])
    outside = np.ones(labels.shape, bool)
    outside[r0:r1, c0:c1] = False
    assert not part.foreground[outside].any() and not part.foreground_map[outside].any()
    assert (part.colour[outside] == NO_LABEL).all()
    # the integral image counts the region's mask: any box's foreground count
    assert part.foreground_integral[-1, -1] == int(part.foreground.sum())
    assert part.foreground_integral[-1, -1] == pytest.approx(full.foreground.sum(), rel=0.02)


def test_region_around_grows_rounds_outwards_and_clips():
    assert region_around((100.2, 50.0, 200.0, 150.0), 0.1, 5, (490, 656)) == (85, 35, 216, 166)
    assert region_around((-40, -10, 700, 500), 0.0, 0, (490, 656)) == (0, 0, 656, 490)
    # a whole-image region is the plain full-frame observation
    rng = np.random.default_rng(0)
    image = rng.integers(0, 255, (40, 60, 3), dtype=np.uint8)
    obs = Observer("C1", ObserveConfig(), [image])
    a, b = obs.observe(image), obs.observe(image, (0, 0, 60, 40))
    np.testing.assert_array_equal(a.foreground_map, b.foreground_map)
    np.testing.assert_array_equal(a.colour, b.colour)


@pytest.mark.parametrize("region", [(656, 0, 656, 490), (0, 490, 656, 490), (700, 10, 800, 20)])
def test_empty_region_gives_background_maps(region):
    # The body's extent projected off one side of a camera's image: region_around clips
    # it to an empty box, whose maps are all background.
    rng = np.random.default_rng(5)
    empty = [rng.integers(0, 256, (490, 656, 3), dtype=np.uint8) for _ in range(3)]
    obs = Observer("C1", ObserveConfig(), empty).observe(empty[0], region)
    assert obs.shape == (490, 656)
    assert not obs.foreground.any() and not obs.foreground_map.any()
    assert (obs.colour == NO_LABEL).all() and not obs.foreground_integral.any()
