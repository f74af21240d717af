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

"""BodyLikelihood on rendered views of the model: peaks, paths, relevance, batching, dtypes."""

import dataclasses

import numpy as np
import pytest
from likelihood_scene import SHAPE, render_scene, ring_cameras, true_pose

from hppf_ros.camera import Camera
from hppf_ros.config import LikelihoodConfig
from hppf_ros.likelihood import PARTITION_PARTS, BodyLikelihood, LikelihoodError, interior
from hppf_ros.likelihood.parts import colour_match
from hppf_ros.model.params import PARAM_INDEX, PARTITION_INDEX, PARTITIONS, UNITS
from hppf_ros.model.shape import PART_INDEX, PART_NAMES
from hppf_ros.observe import bhattacharyya_distance, histograms

UNIT_SD = {"m": 0.04, "rad": 0.2}
#: All three of the paper's cues: the machinery under test (the tracker's default leaves
#: the edge cue off for textured rooms, a tuning choice measured in the tracker's runs).
ALL_CUES = LikelihoodConfig(edges=True)


@pytest.fixture(scope="module")
def scene():
    return render_scene(true_pose(), ring_cameras(), seed=7)


@pytest.fixture(scope="module")
def likelihood(scene):
    L = BodyLikelihood(SHAPE, scene.cameras, ALL_CUES)
    L.set_observations(scene.observations)
    L.set_reference_colours(scene.pose)
    return L


def partition_perturbations(rng, partition, n, low=0.5, high=1.5):
    """Truth + perturbations of one partition's parameters (the rest at the truth)."""
    cols = PARTITION_INDEX[partition]
    sd = np.array([UNIT_SD[UNITS[i]] for i in cols])
    p = np.tile(true_pose(), (n, 1))
    direction = rng.normal(0, 1, (n - 1, len(cols)))
    direction /= np.linalg.norm(direction, axis=1, keepdims=True)
    p[1:, cols] += direction * sd * np.sqrt(len(cols)) * rng.uniform(low, high, (n - 1, 1))
    return p


def test_partition_parts_come_from_the_model():
    assert {PART_NAMES[k] for k in PARTITION_PARTS["left_arm"]} == {"left_upper_arm",
                                                                      "left_lower_arm"}
    assert [PART_NAMES[k] for k in PARTITION_PARTS["torso"]] == ["torso"]
    assert [PART_NAMES[k] for k in PARTITION_PARTS["head"]] == ["head"]
    assert set(PARTITION_PARTS) == set(PARTITIONS)


@pytest.mark.parametrize("partition", PARTITIONS)
def test_each_partition_likelihood_peaks_at_the_true_pose(likelihood, partition):
    rng = np.random.default_rng(PARTITIONS.index(partition))
    params = partition_perturbations(rng, partition, 40)
    ll = likelihood.log_partition(params, partition)
    assert np.argmax(ll) == 0, (partition, ll[0], np.sort(ll)[-3:])
    assert ll[0] > np.median(ll) + 1.0
    lam = likelihood.partition(params, partition)
    np.testing.assert_allclose(np.log(lam), ll, rtol=1e-12)
    assert lam.dtype == np.float64 and lam.shape == (40,)


PATHS = [  # (parameter, partition, sign, total change)
    ("root_x", "torso", 1, 0.15), ("root_y", "torso", -1, 0.15),
    ("body_yaw", "torso", 1, 0.3), ("spine_tilt", "torso", -1, 0.3),
    ("neck_flexion", "head", 1, 0.6),   # the head, a short part, needs longer steps
    ("left_elbow_flexion", "left_arm", 1, 0.45), ("left_elbow_flexion", "left_arm", -1, 0.45),
    ("right_shoulder_abduction", "right_arm", 1, 0.45),
    ("right_hip_flexion", "right_leg", 1, 0.45), ("left_knee_flexion", "left_leg", 1, 0.45),
]


@pytest.mark.parametrize("name, partition, sign, total", PATHS)
def test_likelihood_decreases_along_a_perturbation_path(likelihood, name, partition, sign,
                                                         total):
    steps = np.linspace(0, total, 7)
    params = np.tile(true_pose(), (len(steps), 1))
    params[:, PARAM_INDEX[name]] += sign * steps
    ll = likelihood.log_partition(params, partition)
    # monotone up to the sampling noise of a few pixel-rounded points: never up by more
    # than a penalty of 0.05 (0.25 nats at sharpness 0.2; nats scale with 1 / sharpness),
    # always down over two steps, and clearly down overall
    assert np.all(np.diff(ll) < 0.05 / likelihood.config.sharpness), (name, ll)
    assert np.all(ll[2:] < ll[:-2]), (name, ll)
    assert ll[-1] < ll[0] - 1.5, (name, ll)


@pytest.fixture(scope="module")
def side_scene():
    """Arms hanging, a camera exactly at the subject's left (the right upper arm hidden)."""
    p = np.zeros(24)
    p[PARAM_INDEX["root_z"]] = 0.95
    side = Camera.look_at("C1", np.array([0.0, 4.0, 1.1]), np.array([0.0, 0.0, 1.1]),
                          656, 490, 765.0, 765.0, 328.0, 245.0)
    return render_scene(p, [side] + ring_cameras()[1:], seed=8)


def test_relevance_of_a_part_hidden_behind_the_torso_is_zero(side_scene):
    """Arms hanging, a camera exactly at the subject's left: the right upper arm is hidden."""
    p, cams, scene = side_scene.pose, side_scene.cameras, side_scene
    L = BodyLikelihood(SHAPE, cams, ALL_CUES)
    L.set_observations(scene.observations)
    L.set_reference_colours(p)
    terms = L.cue_terms(p[None], ["right_upper_arm", "left_upper_arm"])
    for cue in ("silhouette", "edge", "colour"):
        r = terms.relevance[cue]
        assert r[0, 0, 0] < 0.05, (cue, r[:, 0, 0])       # hidden in the side view
        assert r[0, 0, 1] > 0.95, (cue, r[:, 0, 1])       # the near arm is fully visible
        assert np.all(r[1:, 0, 1] > 0.3)
    # no reference colour where the part was hidden at initialisation
    assert not L._reference_ok[0, PART_INDEX["right_upper_arm"]]
    # a hidden part costs nothing in that camera: moving it changes nothing there
    moved = np.tile(p, (2, 1))
    moved[1, PARAM_INDEX["right_elbow_flexion"]] += 0.05
    M, R = L.cue_terms(moved, "right_upper_arm").combined()
    assert R[0, 0, 0] < 0.05 and R[0, 1, 0] < 0.05
    # the visible near arm matches well
    M, R = L.cue_terms(p[None], "left_upper_arm").combined()
    assert M[0, 0, 0] > 0.8


def test_hidden_points_cost_the_occluded_penalty(side_scene):
    """Hidden is free with ``occluded_penalty = 0`` (the paper); else each hidden share costs q."""
    p, cams, scene = side_scene.pose, side_scene.cameras, side_scene
    logs = {}
    for q in (0.0, 0.5):
        L = BodyLikelihood(SHAPE, cams, dataclasses.replace(ALL_CUES, occluded_penalty=q))
        L.set_observations(scene.observations)
        L.set_reference_colours(p)
        logs[q] = L.log_parts(p[None], ["right_upper_arm", "left_upper_arm"])[0]
    terms = L.cue_terms(p[None], ["right_upper_arm", "left_upper_arm"])
    ok = L._reference_ok[:, [PART_INDEX["right_upper_arm"], PART_INDEX["left_upper_arm"]]]
    hidden = ((1 - terms.relevance["silhouette"][:, 0]) + (1 - terms.relevance["edge"][:, 0])
              + ok * (1 - terms.relevance["silhouette"][:, 0])) / 3          # (C, 2)
    expected = -0.5 * hidden.sum(0) / L.config.sharpness
    np.testing.assert_allclose(logs[0.5] - logs[0.0], expected, rtol=1e-4, atol=1e-4)
    # the arm hidden in the side view now pays there, the visible one hardly at all
    assert hidden[0, 0] > 0.6 and hidden[0, 1] < 0.05
    assert logs[0.5][0] < logs[0.0][0] - 0.3 / L.config.sharpness


def test_batched_evaluation_equals_one_particle_at_a_time(likelihood):
    rng = np.random.default_rng(11)
    params = partition_perturbations(rng, "left_leg", 7)
    params[:, PARTITION_INDEX["right_arm"]] += rng.normal(0, 0.2, (7, 4))
    batch = likelihood.log_parts(params, PART_NAMES)
    single = np.concatenate([likelihood.log_parts(q[None], PART_NAMES) for q in params])
    np.testing.assert_allclose(batch, single, rtol=1e-5, atol=1e-5)


def test_float32_agrees_with_float64(scene):
    rng = np.random.default_rng(12)
    out = {}
    for dtype in ("float32", "float64"):
        L = BodyLikelihood(SHAPE, scene.cameras, LikelihoodConfig(dtype=dtype))
        L.set_observations(scene.observations)
        L.set_reference_colours(scene.pose)
        params = partition_perturbations(np.random.default_rng(12), "right_arm", 30)
        out[dtype] = (L.log_partition(params, "right_arm"), L.log_global(params),
                      L._geometry.fp.corners.dtype)
    assert out["float32"][2] == np.float32 and out["float64"][2] == np.float64
    for k in (0, 1):
        a, b = out["float32"][k], out["float64"][k]
        spread = np.ptp(b)
        # a handful of points may round to the other pixel; nothing more
        assert np.max(np.abs(a - b)) < 0.02 * spread + 0.05, (k, np.abs(a - b).max(), spread)
        assert np.corrcoef(a, b)[0, 1] > 0.999
    del rng


def test_partition_is_the_product_of_its_parts(likelihood):
    params = partition_perturbations(np.random.default_rng(13), "right_leg", 5)
    parts = likelihood.log_parts(params, PARTITION_PARTS["right_leg"])
    np.testing.assert_allclose(likelihood.log_partition(params, "right_leg"), parts.sum(1))
    np.testing.assert_allclose(likelihood.parts(params, ["right_thigh", "right_shin"]),
                               np.exp(parts))


def test_counters_count_particles_parts_and_bodies(scene):
    L = BodyLikelihood(SHAPE, scene.cameras)
    L.set_observations(scene.observations)
    L.set_reference_colours(scene.pose)
    params = partition_perturbations(np.random.default_rng(14), "torso", 6)
    L.counters.reset()
    L.log_partition(params, "left_arm")            # 2 parts
    L.partition(params, "head")                    # 1 part
    L.log_parts(params[:2], ["torso", "head", "left_shin"])
    L.global_(params)
    assert (L.counters.partition, L.counters.part, L.counters.body) == (12, 6 * 3 + 2 * 3, 6)
    L.cue_terms(params, "torso")                   # diagnostic: not an evaluation
    assert L.counters.part == 24
    # without the edge cue (the default) the compiled interior pass replaces three stages
    passes = ("interior",) if interior.fits(L.n_interior) else ("occlusion", "sample", "cues")
    for stage in ("geometry", "points", *passes, "global"):
        assert L.timing.calls[stage] > 0 and L.timing.seconds[stage] > 0


def test_geometry_is_shared_between_partitions_of_a_level(likelihood):
    params = partition_perturbations(np.random.default_rng(15), "left_arm", 10)
    likelihood.timing.reset()
    for name in ("left_arm", "right_arm", "head"):
        likelihood.log_partition(params, name)
    assert likelihood.timing.calls["geometry"] == 1
    likelihood.log_partition(params + 1e-9, "left_arm")
    assert likelihood.timing.calls["geometry"] == 2


def test_cues_can_be_switched(scene):
    params = partition_perturbations(np.random.default_rng(16), "left_leg", 8)
    only = {}
    for cue in ("silhouette", "edges", "colour"):
        flags = {k: k == cue for k in ("silhouette", "edges", "colour")}
        L = BodyLikelihood(SHAPE, scene.cameras, LikelihoodConfig(**flags))
        L.set_observations(scene.observations)
        L.set_reference_colours(scene.pose)
        only[cue] = L.log_partition(params, "left_leg")
        assert np.argmax(only[cue]) == 0, cue
    L = BodyLikelihood(SHAPE, scene.cameras, ALL_CUES)
    L.set_observations(scene.observations)
    L.set_reference_colours(scene.pose)
    # equal weights: the full penalty is the mean of the single-cue penalties
    np.testing.assert_allclose(L.log_partition(params, "left_leg"),
                               sum(only.values()) / 3, rtol=1e-5)
    sharp = BodyLikelihood(SHAPE, scene.cameras,
                           dataclasses.replace(ALL_CUES, sharpness=ALL_CUES.sharpness / 2))
    sharp.set_observations(scene.observations)
    sharp.set_reference_colours(scene.pose)
    np.testing.assert_allclose(sharp.log_partition(params, "left_leg"),
                               2 * L.log_partition(params, "left_leg"), rtol=1e-6)


def test_sparse_colour_match_equals_dense_histograms():
    rng = np.random.default_rng(17)
    labels = rng.integers(-1, 40, (3, 50, 2, 24)).astype(np.int16)
    counted = rng.random(labels.shape) > 0.3
    counted[0, 0, 0] = False                     # a row with nothing counted
    ref = rng.random((3, 1, 2, 40)) ** 3
    ref /= ref.sum(-1, keepdims=True)
    dense = 1 - bhattacharyya_distance(histograms(labels, 40, counted), ref)
    np.testing.assert_allclose(colour_match(labels, counted, ref, 40), dense, atol=1e-12)
    assert colour_match(labels, counted, ref, 40)[0, 0, 0] == 0.0


def test_bad_input_is_named(scene):
    L = BodyLikelihood(SHAPE, scene.cameras)
    with pytest.raises(LikelihoodError, match="set_observations"):
        L.log_partition(true_pose()[None], "torso")
    L.set_observations(scene.observations[:3])      # a camera that stopped: left out
    assert L.active == ("C1", "C2", "C3")
    with pytest.raises(LikelihoodError, match="camera 'C1' out of order"):
        L.set_observations(scene.observations[1:] + scene.observations[:1])
    L.set_observations(scene.observations)
    with pytest.raises(LikelihoodError, match="set_reference_colours"):
        L.log_partition(true_pose()[None], "torso")
    L.set_reference_colours(true_pose())
    with pytest.raises(KeyError, match="unknown partition 'arms'"):
        L.log_partition(true_pose()[None], "arms")
    with pytest.raises(KeyError, match="unknown body part 'elbow'"):
        L.log_parts(true_pose()[None], ["elbow"])
    with pytest.raises(LikelihoodError, match=r"particles: expected shape \(P, 24\)"):
        L.log_global(true_pose())
    with pytest.raises(ValueError, match="24"):
        L.log_global(np.zeros((3, 23)))
    with pytest.raises(LikelihoodError, match="likelihood.dtype"):
        BodyLikelihood(SHAPE, scene.cameras, LikelihoodConfig(dtype="float16"))
    with pytest.raises(LikelihoodError, match="sharpness"):
        BodyLikelihood(SHAPE, scene.cameras, LikelihoodConfig(sharpness=0.0))
    small = dataclasses.replace(scene.cameras[0], width=320, height=240)
    with pytest.raises(LikelihoodError, match="C1: observation is"):
        BodyLikelihood(SHAPE, [small] + scene.cameras[1:]).set_observations(scene.observations)
