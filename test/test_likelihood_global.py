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

"""The global likelihood's pixel counts against a full-resolution rasterisation."""

import time

import numpy as np
import pytest
from likelihood_scene import SHAPE, render_scene, ring_cameras, true_pose

from hppf_ros.likelihood import BodyLikelihood, footprints, rasterise_parts
from hppf_ros.likelihood.alignment import counts, grid, miss_ratio, samples
from hppf_ros.model.kinematics import forward_kinematics

GROWTH = 0.25


@pytest.fixture(scope="module")
def scene():
    return render_scene(true_pose(), ring_cameras(), seed=4)


def perturbed(rng, n, scale):
    """Whole-body perturbations of the true pose (first row: the truth)."""
    sd = np.r_[[0.06, 0.06, 0.03, 0.15, 0.1, 0.3], np.full(18, 0.25)] * scale
    p = np.tile(true_pose(), (n, 1))
    p[1:] += rng.normal(0, 1, (n - 1, 24)) * sd
    return p


def brute_force(params, cam, mask):
    """(F, A, I) by exact rasterisation of each particle at full resolution."""
    lab = rasterise_parts(forward_kinematics(params, SHAPE), SHAPE, cam) > 0
    out = []
    for m in lab:
        rows, cols = np.nonzero(m)
        (u0, u1), (v0, v1) = (cols.min(), cols.max()), (rows.min(), rows.max())
        gu, gv = GROWTH * (u1 - u0), GROWTH * (v1 - v0)
        c0 = int(max(np.floor(u0 - gu + 0.5), 0))
        c1 = int(min(np.floor(u1 + gu + 0.5) + 1, cam.width))
        r0 = int(max(np.floor(v0 - gv + 0.5), 0))
        r1 = int(min(np.floor(v1 + gv + 0.5) + 1, cam.height))
        fg = mask[r0:r1, c0:c1].astype(bool)
        mm = m[r0:r1, c0:c1]
        out.append((fg.sum(), mm.sum(), (fg & mm).sum()))
    return np.array(out, dtype=float).T


def test_sample_areas_add_up_to_each_quad_area():
    cams = ring_cameras()
    rng = np.random.default_rng(0)
    fp = footprints(forward_kinematics(perturbed(rng, 20, 2.0), SHAPE), SHAPE, cams)
    _, _, area = samples(fp, 5, 3)
    cu, cv = fp.corners
    shoelace = 0.5 * sum(cu[k] * cv[(k + 1) % 4] - cu[(k + 1) % 4] * cv[k] for k in range(4))
    np.testing.assert_allclose(area.sum(0), shoelace, rtol=1e-9)   # samples first
    coef = grid(5, 3)
    np.testing.assert_allclose(coef.sum(1), 1.0)


@pytest.mark.parametrize("n_along, n_across, tol, area_tol",
                         [(12, 6, 0.03, 0.08), (8, 4, 0.04, 0.08), (4, 2, 0.1, 0.15)])
def test_counts_agree_with_full_resolution_rasterisation(scene, n_along, n_across, tol,
                                                         area_tol):
    rng = np.random.default_rng(1)
    params = perturbed(rng, 12, 1.0)
    fp = footprints(forward_kinematics(params, SHAPE), SHAPE, scene.cameras)
    masks = [o.foreground for o in scene.observations]
    F, A, I = counts(fp, masks, [o.foreground_integral for o in scene.observations],  # noqa: E741
                     n_along, n_across, GROWTH)
    ratio = miss_ratio(F, A, I)
    for c, cam in enumerate(scene.cameras):
        Fb, Ab, Ib = brute_force(params, cam, masks[c])
        ratio_b = miss_ratio(Fb, Ab, Ib)
        # model areas within a few percent (quads vs exact outlines, coarse ownership) ...
        assert np.all(np.abs(A[c] / Ab - 1) < area_tol), (cam.name, A[c] / Ab)
        # ... foreground counts in the (slightly differently grown) box within 2 % ...
        assert np.all(np.abs(F[c] / Fb - 1) < 0.02), (cam.name, F[c] / Fb)
        # ... and the ratio that G is made of within the stated tolerance
        assert np.max(np.abs(ratio[c] - ratio_b)) < tol, (cam.name, ratio[c] - ratio_b)
        # no systematic bias, and the ranking of the particles is the brute force's
        assert abs(np.mean(ratio[c] - ratio_b)) < tol / 2
        assert np.corrcoef(ratio[c], ratio_b)[0, 1] > 0.9


def test_global_likelihood_peaks_at_the_true_pose(scene):
    L = BodyLikelihood(SHAPE, scene.cameras)
    L.set_observations(scene.observations)
    rng = np.random.default_rng(2)
    for scale in (0.5, 1.0, 2.0):
        params = perturbed(rng, 40, scale)
        g = L.log_global(params)
        assert np.argmax(g) == 0, (scale, g[0], np.sort(g)[-3:])
    # nearly all of the silhouette is explained at the truth
    assert np.all(L.miss_ratios(true_pose()[None]) < 0.1)


def test_global_monotone_along_translation(scene):
    L = BodyLikelihood(SHAPE, scene.cameras)
    L.set_observations(scene.observations)
    steps = np.array([0, 0.02, 0.04, 0.06, 0.09, 0.12, 0.16, 0.2])
    for col in (0, 1, 2):
        params = np.tile(true_pose(), (len(steps), 1))
        params[:, col] += steps
        g = L.log_global(params)
        assert np.all(np.diff(g) < 1e-9), (col, g)
        assert g[-1] < g[0] - 1.0


def test_global_agrees_between_batch_and_single_particles(scene):
    L = BodyLikelihood(SHAPE, scene.cameras)
    L.set_observations(scene.observations)
    params = perturbed(np.random.default_rng(3), 9, 1.0)
    batch = L.log_global(params)
    single = np.array([L.log_global(p[None])[0] for p in params])
    np.testing.assert_allclose(batch, single, rtol=1e-5, atol=1e-6)
    assert L.counters.body == 18


def test_global_cost_scales_to_200_particles(scene):
    """Smoke bound only (shared CI cores): the measured numbers are in the report."""
    L = BodyLikelihood(SHAPE, scene.cameras)
    L.set_observations(scene.observations)
    params = perturbed(np.random.default_rng(4), 200, 1.0)
    L.log_global(params)
    t0 = time.perf_counter()
    L.log_global(params + 1e-6)
    assert time.perf_counter() - t0 < 0.5
