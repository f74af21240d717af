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

"""The fused interior pass against the NumPy path it replaces, bit for bit."""

import numpy as np
import pytest
from likelihood_scene import SHAPE, render_scene, ring_cameras, true_pose

from hppf_ros.camera.model import project_all
from hppf_ros.likelihood import interior
from hppf_ros.likelihood.body import BodyLikelihood
from hppf_ros.likelihood.footprint import footprints
from hppf_ros.likelihood.occlusion import covered_points_last
from hppf_ros.likelihood.parts import colour_match, silhouette_terms
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.observe import NO_LABEL, histograms, pixel_index, take

pytestmark = pytest.mark.skipif(not interior.fits(24), reason="numba is not installed")


@pytest.fixture(scope="module")
def scene():
    return render_scene(true_pose(), ring_cameras(), seed=4)


def _points(particles, ids, cams):
    """Interior measurement points of parts ``ids`` (the likelihood's own point set)."""
    L = BodyLikelihood(SHAPE, cams)
    pose = forward_kinematics(particles.astype(np.float32), SHAPE)
    local = L._local[ids][:, :, : L.n_interior]                   # (K, 3, N)
    world = np.einsum("pkij,kjn->pkni", pose.rotations[:, ids], local) \
        + pose.origins[:, ids, None, :]
    uv, valid = project_all(cams, world.astype(np.float32))
    return footprints(pose, SHAPE, cams), uv, valid, L.n_interior


def _numpy_terms(fp, ids, uv, valid, maps, colours, reference, n_bins):
    visible = ~covered_points_last(fp, ids, uv[..., 0], uv[..., 1], use_numba=False)
    fg, labels = [], []
    for c, (m, col) in enumerate(zip(maps, colours, strict=True)):
        flat, inside = pixel_index(uv[c], m.shape, valid[c])
        fg.append(take(m, flat, inside))
        labels.append(take(col, flat, inside, fill=NO_LABEL))
    r, miss = silhouette_terms(np.stack(fg), visible)
    match = colour_match(np.stack(labels), visible, reference[:, None], n_bins, use_numba=False)
    return r, miss, match


@pytest.mark.parametrize("n_particles", [20, 300])   # serial build, threaded build
def test_fused_interior_terms_equal_the_numpy_path(scene, n_particles):
    rng = np.random.default_rng(n_particles)
    particles = true_pose()[None] + rng.normal(0, 0.15, (n_particles, 24)) * (np.arange(24) >= 3)
    particles[3, :2] += 30.0                       # a pose far off: outside every image
    particles[5, 3:] = np.nan                      # a broken pose: NaN points
    particles[0] = true_pose()                     # the rendered pose
    cams = scene.cameras
    ids = np.array([0, 2, 3, 7, 9])
    fp, uv, valid, n_int = _points(particles, ids, cams)
    maps = [np.ascontiguousarray(o.foreground_map) for o in scene.observations]
    colours = [o.colour for o in scene.observations]
    n_bins = scene.observations[0].colour_bins
    reference = histograms(np.stack(colours)[:, None, 200:260, 300], n_bins)  # (C, 1, bins)
    reference = np.repeat(reference, len(ids), axis=1)                          # (C, K, bins)
    r, miss, match = interior.interior_terms(fp, ids, uv, valid, n_int, maps, colours,
                                             reference, n_bins)
    r0, miss0, match0 = _numpy_terms(fp, ids, uv, valid, maps, colours, reference, n_bins)
    assert r.dtype == r0.dtype == np.float32 and match.dtype == np.float64
    np.testing.assert_array_equal(r, r0)
    np.testing.assert_array_equal(miss, miss0)
    np.testing.assert_array_equal(match, match0)
    # the scene is a real mix: hidden points, misses, matches; the far pose misses
    assert 0.3 < np.nanmean(r) < 0.99 and np.nanmax(miss) > 0.2 and 0 < np.nanmean(match) < 1
    np.testing.assert_allclose(miss[:, 3], r[:, 3], atol=0.01)       # visible = missed
    assert miss[:, 0].sum() < 0.1 * r[:, 0].sum()                      # the true pose fits
    _r, _m, none = interior.interior_terms(fp, ids, uv, valid, n_int, maps, colours, None,
                                           n_bins)
    assert none is None
    np.testing.assert_array_equal(_r, r)
