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

"""BodyLikelihood on a subset of its cameras (a camera that stopped or lags)."""

import numpy as np
import pytest
from likelihood_scene import SHAPE, render_scene, ring_cameras, true_pose

from hppf_ros.config import LikelihoodConfig
from hppf_ros.likelihood import BodyLikelihood, LikelihoodError
from hppf_ros.model.shape import PART_NAMES

ALL_CUES = LikelihoodConfig(edges=True)


@pytest.fixture(scope="module")
def scene():
    return render_scene(true_pose(), ring_cameras(), seed=7)


def particles(n=12, seed=0):
    rng = np.random.default_rng(seed)
    p = np.tile(true_pose(), (n, 1))
    p[1:, :3] += rng.normal(0, 0.05, (n - 1, 3))
    p[1:, 6:] += rng.normal(0, 0.1, (n - 1, p.shape[1] - 6))
    return p


def values(L, p):
    return L.log_parts(p, PART_NAMES), L.log_global(p), L.miss_ratios(p)


@pytest.mark.parametrize("keep", [(0, 2, 3), (1, 3), (0, 1, 2)])
def test_a_subset_weighs_exactly_those_cameras(scene, keep):
    p = particles()
    full = BodyLikelihood(SHAPE, scene.cameras, ALL_CUES)
    full.set_observations(scene.observations)
    full.set_reference_colours(scene.pose)
    before = values(full, p)
    # the same cameras on their own, references taken from the same initial frame
    alone = BodyLikelihood(SHAPE, [scene.cameras[i] for i in keep], ALL_CUES)
    alone.set_observations([scene.observations[i] for i in keep])
    alone.set_reference_colours(scene.pose)
    full.set_observations([scene.observations[i] for i in keep])
    assert full.active == tuple(scene.cameras[i].name for i in keep)
    for got, want in zip(values(full, p), values(alone, p), strict=True):
        np.testing.assert_array_equal(got, want)
    # fewer cameras: a smaller sum, but the same per-camera scale
    assert np.all(full.log_global(p) >= before[1]) and np.any(full.log_global(p) > before[1])
    # the camera comes back: every number as before it left
    full.set_observations(scene.observations)
    assert full.active == tuple(c.name for c in scene.cameras)
    for got, want in zip(values(full, p), before, strict=True):
        np.testing.assert_array_equal(got, want)


def test_observations_out_of_order_or_unknown_are_refused(scene):
    L = BodyLikelihood(SHAPE, scene.cameras, ALL_CUES)
    obs = scene.observations
    with pytest.raises(LikelihoodError, match="out of order"):
        L.set_observations([obs[2], obs[0]])
    with pytest.raises(LikelihoodError, match="no observations"):
        L.set_observations([])
    other = BodyLikelihood(SHAPE, scene.cameras[:2], ALL_CUES)
    with pytest.raises(LikelihoodError, match=f"camera '{obs[3].camera}', which is not one"):
        other.set_observations([obs[0], obs[3]])
