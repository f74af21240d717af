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

"""The estimate's refinement: candidates, search, counts, feedback and history."""

import dataclasses

import numpy as np
import pytest
from filter_fixtures import JointLikelihood
from likelihood_scene import SHAPE, render_scene, ring_cameras, true_pose

from hppf_ros.config import FilterConfig, MotionConfig
from hppf_ros.filters import CountingLikelihood, Evaluations, make_filter
from hppf_ros.filters.refine import (
    candidates_around,
    check_refine,
    refine,
    refine_columns,
    refine_evaluations,
    whole_body,
)
from hppf_ros.likelihood import BodyLikelihood
from hppf_ros.model.kinematics import joint_positions
from hppf_ros.model.params import PARAM_INDEX
from hppf_ros.motion import MotionModel

ROOT_LEGS = ["root_x", "root_y", "root_z", "body_yaw", "left_hip_flexion",
             "left_knee_flexion", "right_hip_flexion", "right_knee_flexion"]


@pytest.fixture(scope="module")
def scene_likelihood():
    scene = render_scene(true_pose(), ring_cameras(), seed=11)
    lik = BodyLikelihood(SHAPE, scene.cameras)
    lik.set_observations(scene.observations)
    lik.set_reference_colours(scene.pose)
    return lik


def test_candidates_are_the_pose_then_one_column_offsets():
    x = np.arange(24, dtype=float)
    cols = np.array([0, 19])
    cands = candidates_around(x, cols, np.linspace(-1, 1, 5), np.array([0.04, 0.2]))
    assert cands.shape == (9, 24)
    np.testing.assert_array_equal(cands[0], x)
    np.testing.assert_allclose(cands[1:5, 0] - x[0], [-0.04, -0.02, 0.02, 0.04])
    np.testing.assert_allclose(cands[5:, 19] - x[19], [-0.2, -0.1, 0.1, 0.2])
    changed = (cands != x).sum(axis=1)
    np.testing.assert_array_equal(changed, [0] + [1] * 8)


def test_refinement_recovers_a_displaced_pelvis_and_knee_on_rendered_views(scene_likelihood):
    truth = true_pose()
    start = truth.copy()
    start[PARAM_INDEX["root_x"]] += 0.035
    start[PARAM_INDEX["root_y"]] -= 0.025
    start[PARAM_INDEX["left_knee_flexion"]] += 0.12
    config = FilterConfig(refine_columns=ROOT_LEGS, refine_rounds=3)
    counted = CountingLikelihood(scene_likelihood)
    out = refine(start, counted, config)
    for name, before in (("root_x", 0.035), ("root_y", 0.025), ("left_knee_flexion", 0.12)):
        after = abs(out.params[PARAM_INDEX[name]] - truth[PARAM_INDEX[name]])
        assert after < 0.4 * before, (name, after)
    # untouched columns stay where they were
    others = [i for i in range(24) if i not in refine_columns(config)]
    np.testing.assert_array_equal(out.params[others], start[others])
    # the search never returns a pose scoring below its start, and reports its scores
    score, parts, glob = whole_body(scene_likelihood, np.stack([start, out.params]))
    assert score[1] > score[0]
    np.testing.assert_allclose(out.log_parts, parts[1], rtol=1e-9)
    assert out.log_global == pytest.approx(glob[1])
    # 3 rounds x (1 + 8 columns x 2 nonzero offsets) poses, all ten parts and G each
    assert counted.evaluations == refine_evaluations(config) == Evaluations(part=510, body=51)


def test_refinement_keeps_a_pose_that_is_already_the_best_candidate(scene_likelihood):
    """From the truth every +-4 cm / +-2.4 cm pelvis move scores lower: the pose stays."""
    truth = true_pose()
    out = refine(truth, scene_likelihood, FilterConfig(refine_columns=["root_x", "root_y"]))
    np.testing.assert_array_equal(out.params, truth)


def test_refinement_off_returns_the_pose_unevaluated():
    lik = JointLikelihood(SHAPE, true_pose())
    counted = CountingLikelihood(lik)
    out = refine(true_pose() + 0.01, counted, FilterConfig(refine_columns=[]))
    np.testing.assert_array_equal(out.params, true_pose() + 0.01)
    assert out.log_parts is None and out.log_global is None
    assert counted.evaluations == Evaluations() == refine_evaluations(FilterConfig(refine_rounds=0,
                                                                     refine_columns=[]))
    assert lik.calls == {"parts": 0, "global": 0}


@pytest.mark.parametrize("change, key", [
    ({"refine_columns": ["root_x", "elbow"]}, "filter.refine_columns"),
    ({"refine_rounds": -1}, "filter.refine_rounds"),
    ({"refine_steps": 1}, "filter.refine_steps"),
    ({"refine_shrink": 0.0}, "filter.refine_shrink"),
    ({"refine_feedback": 1.5}, "filter.refine_feedback"),
    ({"refine_position_m": 0.0}, "filter.refine_position_m"),
])
def test_bad_refinement_settings_name_the_key(change, key):
    with pytest.raises(ValueError, match=key.replace(".", r"\.")):
        check_refine(dataclasses.replace(FilterConfig(), **change))


@pytest.mark.parametrize("algorithm", ["hppf", "apf", "sir"])
def test_every_filter_reports_the_refined_pose_and_moves_its_particles_by_the_feedback(
        algorithm):
    target = true_pose()
    results = {}
    for feedback in (0.0, 0.5):
        lik = JointLikelihood(SHAPE, target)
        f = make_filter(algorithm, FilterConfig(apf_layers=2, refine_feedback=feedback), lik,
                        MotionModel(None, MotionConfig()), SHAPE, 40)
        start = target.copy()   # further off than one step's diffusion can bring back
        start[PARAM_INDEX["root_x"]] += 0.3
        start[PARAM_INDEX["left_knee_flexion"]] += 0.6
        f.initialise(start)
        res = f.step(None, np.random.default_rng(3))
        results[feedback] = (res, f.particles.copy())
    (res0, p0), (res5, p5) = results[0.0], results[0.5]
    cols = refine_columns(FilterConfig())
    # same seed, same schedule: the filters' own estimates agree; feedback only moves the
    # refined columns of the particles, by half the refinement's change
    np.testing.assert_allclose(res0.filtered, res5.filtered)
    np.testing.assert_allclose(res0.params, res5.params)
    assert not np.allclose(res5.params, res5.filtered)
    shift = 0.5 * (res5.params - res5.filtered)
    np.testing.assert_allclose(p5[:, cols] - p0[:, cols], np.broadcast_to(shift[cols],
                                                                         (40, cols.size)))
    others = np.setdiff1d(np.arange(24), cols)
    np.testing.assert_array_equal(p5[:, others], p0[:, others])
    # the refined pose scores higher and is nearer the target (JointLikelihood's peak)
    lik = JointLikelihood(SHAPE, target)
    score = whole_body(lik, np.stack([res5.filtered, res5.params]))[0]
    assert score[1] > score[0]
    joints = joint_positions(np.stack([res5.filtered, res5.params, target]), SHAPE)
    error = np.linalg.norm(joints[:2] - joints[2], axis=-1).mean(axis=-1)
    assert error[1] < error[0]
