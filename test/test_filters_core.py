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

"""The filters' schedules on a likelihood with a known answer (see filter_fixtures)."""

from __future__ import annotations

import numpy as np
import pytest
from filter_fixtures import JointLikelihood

from hppf_ros.config import FilterConfig, MotionConfig
from hppf_ros.filters import (
    APF,
    HPPF,
    SIR,
    anneal_beta,
    estimate_near_mode,
    evaluations_per_frame,
    make_filter,
    particles_for_budget,
    survival_rate,
)
from hppf_ros.filters.base import Evaluations, StageTimer
from hppf_ros.filters.counting import CountingLikelihood
from hppf_ros.filters.refine import refine_evaluations
from hppf_ros.filters.resampling import survivors_mask
from hppf_ros.model.kinematics import joint_positions
from hppf_ros.model.params import LEVEL_PARTITIONS, PARAM_INDEX, PARTITION_INDEX, PARTITIONS
from hppf_ros.model.shape import BodyShape
from hppf_ros.motion import MotionModel

SHAPE = BodyShape.default()


def standing() -> np.ndarray:
    p = np.zeros(24)
    p[PARAM_INDEX["root_z"]] = 0.95
    for side in ("left", "right"):
        p[PARAM_INDEX[f"{side}_shoulder_abduction"]] = 0.2
        p[PARAM_INDEX[f"{side}_elbow_flexion"]] = 0.3
        p[PARAM_INDEX[f"{side}_knee_flexion"]] = 0.1
    return p


def still_motion() -> MotionModel:
    zero = {k: 0.0 for k in ("diffusion_position_m", "diffusion_yaw_rad", "diffusion_spine_rad",
                             "diffusion_head_rad", "diffusion_arm_rad", "diffusion_leg_rad")}
    return MotionModel(None, MotionConfig(**zero))


def mean_joint_error(params: np.ndarray, target: np.ndarray) -> float:
    j = joint_positions(np.stack([params, target]), SHAPE)
    return float(np.linalg.norm(j[0] - j[1], axis=-1).mean())


def test_hppf_partition_resampling_keeps_only_the_best_80_percent():
    target = standing()
    lik = JointLikelihood(SHAPE, target)
    f = HPPF(FilterConfig(), lik, MotionModel(None, MotionConfig()), SHAPE, 200)
    f.initialise(target)
    f.step(None, np.random.default_rng(1))
    assert set(f.last_indices) == set(PARTITIONS)
    for x in PARTITIONS:
        lw = f.last_log_weights[x]
        keep = survivors_mask(np.exp(lw - lw.max()), 0.8)
        worst = np.flatnonzero(~keep)
        assert len(worst) == 40
        assert not np.isin(f.last_indices[x], worst).any(), x
        # The weights really discriminate: the survivors are not all the particles.
        assert len(np.unique(f.last_indices[x])) < 200


def test_partitions_resample_independently_crossover_mixes_limbs():
    target = standing()
    lik = JointLikelihood(SHAPE, target, s=0.03)
    f = HPPF(FilterConfig(nudge_scale=0.0), lik, still_motion(), SHAPE, 100)
    cloud = np.repeat(target[None], 100, axis=0)
    la, ra = PARTITION_INDEX["left_arm"], PARTITION_INDEX["right_arm"]
    # Half the particles have a good left arm and a bad right arm, half the opposite.
    cloud[:50, ra[0]] += 1.2
    cloud[50:, la[0]] += 1.2
    carried = np.zeros((100, len(PARTITIONS)))
    out = f.run_level(cloud, 2, None, np.random.default_rng(0), carried, StageTimer())
    good_left = np.isclose(out[:, la[0]], target[la[0]])
    good_right = np.isclose(out[:, ra[0]], target[ra[0]])
    # No input particle had both arms right; after the level almost every particle does.
    assert not (np.isclose(cloud[:, la[0]], target[la[0]])
                & np.isclose(cloud[:, ra[0]], target[ra[0]])).any()
    assert (good_left & good_right).mean() > 0.95
    # Left and right arms came from different source particles.
    assert (f.last_indices["left_arm"] != f.last_indices["right_arm"]).all()


def test_last_partition_of_a_level_nudges_level_one_columns():
    target = standing()
    lik = JointLikelihood(SHAPE, target)
    f = HPPF(FilterConfig(nudge_scale=0.5), lik, still_motion(), SHAPE, 50)
    # still_motion has zero diffusion, so a nudge would move nothing: use a real sigma.
    f.motion = MotionModel(None, MotionConfig(diffusion_arm_rad=0.0, diffusion_leg_rad=0.0,
                                              diffusion_head_rad=0.0))
    cloud = np.repeat(target[None], 50, axis=0)
    carried = np.zeros((50, len(PARTITIONS)))
    out = f.run_level(cloud, 2, None, np.random.default_rng(0), carried, StageTimer())
    torso = PARTITION_INDEX["torso"]
    assert np.abs(out[:, torso] - target[torso]).max() > 1e-3       # level-1 columns moved
    assert np.abs(out[:, torso] - target[torso]).max() < 0.1        # ... slightly
    for x in LEVEL_PARTITIONS[3]:
        cols = PARTITION_INDEX[x]
        assert np.array_equal(out[:, cols], cloud[:, cols])         # level 3 untouched


def test_level_one_weighs_its_extra_parts_and_keeps_particles_whole():
    """Level 1 judges the torso by the carried head and thighs too, so it resamples rows."""
    target = standing()
    lik = JointLikelihood(SHAPE, target, s=0.03)
    config = FilterConfig(level1_parts=["head", "left_thigh", "right_thigh"])
    f = HPPF(config, lik, still_motion(), SHAPE, 100)
    cloud = np.repeat(target[None], 100, axis=0)
    hip = PARAM_INDEX["left_hip_flexion"]
    cloud[:, hip] += np.linspace(-0.6, 0.6, 100)        # the torso alone cannot tell these
    carried = np.zeros((100, len(PARTITIONS)))
    out = f.run_level(cloud, 1, None, np.random.default_rng(0), carried, StageTimer())
    assert f.likelihood.evaluations == Evaluations(part=100 * 4)  # torso + head + two thighs
    # every output row is a whole input row (no torso of one with the thigh of another)
    rows = [np.flatnonzero((cloud == r).all(axis=1)) for r in out]
    assert all(len(r) == 1 for r in rows)
    assert np.abs(out[:, hip] - target[hip]).mean() < 0.5 * np.abs(cloud[:, hip]
                                                                   - target[hip]).mean()


def test_level_nudge_resamples_level_one_columns_by_all_partitions_of_the_level():
    target = standing()
    lik = JointLikelihood(SHAPE, target, s=0.03)
    f = HPPF(FilterConfig(nudge_scale=1e-4), lik, still_motion(), SHAPE, 100)
    f.motion = MotionModel(None, MotionConfig(diffusion_arm_rad=0.0, diffusion_leg_rad=0.0,
                                              diffusion_head_rad=0.0))
    assert f.config.nudge_by == "level"
    cloud = np.repeat(target[None], 100, axis=0)
    rx = PARAM_INDEX["root_x"]
    cloud[:, rx] += np.linspace(-0.1, 0.1, 100)
    carried = np.zeros((100, len(PARTITIONS)))
    out = f.run_level(cloud, 3, None, np.random.default_rng(0), carried, StageTimer())
    both = f.last_log_weights["left_leg"] + f.last_log_weights["right_leg"]
    keep = survivors_mask(np.exp(both - both.max()), 0.8)
    source = np.abs(out[:, rx, None] - cloud[None, :, rx]).argmin(axis=1)
    assert np.abs(out[:, rx] - cloud[source, rx]).max() < 1e-4     # the nudge is tiny here
    assert keep[source].all()                   # only the best 80 % by both legs' weights
    assert np.abs(out[:, rx] - target[rx]).mean() < 0.6 * np.abs(cloud[:, rx]
                                                                 - target[rx]).mean()


@pytest.mark.parametrize("field, value", [("nudge_by", "first"), ("level1_parts", ["torso"]),
                                          ("level1_parts", ["tail"]),
                                          ("level1_parts", ["head", "head"])])
def test_bad_hppf_schedule_settings_are_named(field, value):
    lik = JointLikelihood(SHAPE, standing())
    with pytest.raises(ValueError, match=f"filter.{field}"):
        HPPF(FilterConfig(**{field: value}), lik, still_motion(), SHAPE, 10)


def test_evaluation_counts_match_the_budget_helpers():
    target = standing()
    for name, layers in (("hppf", 5), ("apf", 3), ("sir", 5)):
        lik = JointLikelihood(SHAPE, target)
        f = make_filter(name, FilterConfig(apf_layers=layers), lik,
                        MotionModel(None, MotionConfig()), SHAPE, 60)
        f.initialise(target)
        res = f.step(None, np.random.default_rng(0))
        expected = evaluations_per_frame(name, 60, layers) + refine_evaluations(f.config)
        assert res.evaluations == expected, name
        assert lik.calls["parts"] == expected.part and lik.calls["global"] == expected.body
        f.step(None, np.random.default_rng(1))
        assert f.total.part == 2 * expected.part
    # 10 parts + the 2 default level-1 parts (the thighs) weighed a second time
    assert evaluations_per_frame("hppf", 200) == Evaluations(part=2400, body=200)
    # default refinement: 2 rounds x (1 + 8 columns x 2 offsets) = 34 poses, every filter
    assert refine_evaluations(FilterConfig()) == Evaluations(part=340, body=34)
    assert refine_evaluations(FilterConfig(refine_columns=[])) == Evaluations()
    assert evaluations_per_frame("hppf", 200, level1_parts=0).part == 2000
    assert evaluations_per_frame("apf", 200, level1_parts=3).part == 10000
    assert particles_for_budget("apf", evaluations_per_frame("hppf", 200), layers=5) == 40
    assert particles_for_budget("sir", evaluations_per_frame("hppf", 200)) == 200
    assert particles_for_budget("sir", 2000) == 200
    with pytest.raises(ValueError, match="algorithm"):
        evaluations_per_frame("kalman", 10)


def test_apf_bisection_hits_the_survival_target():
    rng = np.random.default_rng(3)
    log_l = -rng.gamma(2.0, 30.0, size=300)
    for target in (0.2, 0.5, 0.8):
        beta = anneal_beta(log_l, target, 64.0)
        assert 0 < beta < 64
        assert survival_rate(log_l, beta) == pytest.approx(target, abs=1e-6)
    # A flat likelihood cannot reach the target: beta_max is used.
    assert anneal_beta(np.zeros(50), 0.5, 8.0) == 8.0
    lik = JointLikelihood(SHAPE, standing())
    f = APF(FilterConfig(apf_layers=4, apf_survival_target=0.4), lik,
            MotionModel(None, MotionConfig()), SHAPE, 120)
    f.initialise(standing())
    res = f.step(None, np.random.default_rng(0))
    assert len(res.diagnostics["beta"]) == 4
    assert np.allclose(res.diagnostics["survival_rate"], 0.4, atol=1e-4)


def test_estimate_is_near_the_mode_not_the_mean_of_two_modes():
    a = standing()
    b = standing()
    b[PARAM_INDEX["left_shoulder_flexion"]] = 1.5       # arms raised forward, turned:
    b[PARAM_INDEX["right_shoulder_flexion"]] = 1.5      # the other mode
    b[PARAM_INDEX["body_yaw"]] = 1.0
    rng = np.random.default_rng(0)
    cloud = np.concatenate([a + rng.normal(0, 0.01, (60, 24)), b + rng.normal(0, 0.01, (40, 24))])
    w = np.concatenate([np.full(60, 1.0), np.full(40, 0.8)])
    w[3] = 2.0                                           # the mode is in cluster a
    est, close = estimate_near_mode(cloud, w, SHAPE, radius_m=0.05)
    assert close[:60].all() and not close[60:].any()
    assert mean_joint_error(est, a) < 0.01
    naive = (w[:, None] * cloud).sum(0) / w.sum()
    assert mean_joint_error(naive, a) > 0.05            # the plain mean is in neither mode


def test_estimate_averages_yaw_across_the_wrap():
    a = standing()
    cloud = np.repeat(a[None], 4, axis=0)
    cloud[:, PARAM_INDEX["body_yaw"]] = [np.pi - 0.01, -np.pi + 0.01, np.pi - 0.01,
                                         -np.pi + 0.01]
    est, close = estimate_near_mode(cloud, np.array([2.0, 1, 1, 1]), SHAPE, 0.05)
    assert close.all()
    assert abs(abs(est[PARAM_INDEX["body_yaw"]]) - np.pi) < 0.006


@pytest.mark.parametrize("cls", [HPPF, APF, SIR])
def test_filters_are_deterministic_and_find_a_displaced_pose(cls):
    target = standing()
    start = target.copy()
    start[PARAM_INDEX["root_x"]] += 0.15
    start[PARAM_INDEX["right_hip_flexion"]] += 0.5
    runs = []
    for _ in range(2):
        lik = JointLikelihood(SHAPE, target)
        f = cls(FilterConfig(apf_layers=3), lik, MotionModel(None, MotionConfig()), SHAPE, 100)
        f.initialise(start)
        rng = np.random.default_rng(7)
        errors = [mean_joint_error(f.step(None, rng).params, target) for _ in range(8)]
        runs.append(errors)
    assert runs[0] == runs[1]
    assert mean_joint_error(start, target) > 0.12
    # Diffusion (0.1 rad per limb angle per frame) keeps the cloud a few cm wide.
    assert np.mean(runs[0][-4:]) < 0.06


def test_drift_moves_root_xy_by_the_mean_velocity_of_the_last_frames():
    from hppf_ros.filters.base import drift
    history = np.zeros((5, 24))
    # a steady 0.06 m/frame walk along y with a 0.03 m jitter on the last estimate
    history[:, PARAM_INDEX["root_y"]] = [0.0, 0.06, 0.12, 0.18, 0.27]
    history[:, PARAM_INDEX["body_yaw"]] = [0.0, 0.1, 0.2, 0.3, 0.4]
    particles = np.zeros((3, 24))
    moved = drift(particles, history, gain=1.0, frames=3)
    assert np.allclose(moved[:, PARAM_INDEX["root_y"]], 0.07)   # (0.27 - 0.06) / 3
    assert np.allclose(drift(particles, history, 1.0, 1)[:, PARAM_INDEX["root_y"]], 0.09)
    assert np.allclose(drift(particles, history[:2], 1.0, 3)[:, PARAM_INDEX["root_y"]], 0.06)
    changed = np.flatnonzero(np.any(moved != particles, axis=0))
    assert list(changed) == [PARAM_INDEX["root_y"]]   # never the yaw
    assert drift(particles, history[:1], 1.0, 3) is particles
    with pytest.raises(ValueError, match="velocity_frames"):
        drift(particles, history, 1.0, 0)


def test_counting_likelihood_counts_each_call_and_passes_the_values_through():
    target = standing()
    inner = JointLikelihood(SHAPE, target)
    counted = CountingLikelihood(inner)
    rng = np.random.default_rng(5)
    particles = target + rng.normal(0.0, 0.05, (7, 24))
    np.testing.assert_array_equal(counted.log_parts(particles, np.array([0, 3, 9])),
                                  inner.log_parts(particles, np.array([0, 3, 9])))
    assert counted.evaluations == Evaluations(part=7 * 3)
    np.testing.assert_array_equal(counted.log_partition(particles, "left_leg"),
                                  inner.log_partition(particles, "left_leg"))
    assert counted.evaluations == Evaluations(part=7 * 3 + 7 * 2)   # thigh and shin
    np.testing.assert_array_equal(counted.log_global(particles), inner.log_global(particles))
    assert counted.evaluations == Evaluations(part=35, body=7)
    # only the counted interface is forwarded: nothing is evaluated behind the count
    with pytest.raises(AttributeError):
        counted._part_distances(particles)


def test_a_replaced_likelihood_is_still_counted():
    """The speed bench swaps the filter's likelihood for a per-particle one."""
    target = standing()
    f = make_filter("sir", FilterConfig(), JointLikelihood(SHAPE, target),
                    MotionModel(None, MotionConfig()), SHAPE, 30)
    f.initialise(target)
    f.step(None, np.random.default_rng(0))
    replacement = JointLikelihood(SHAPE, target)
    f.likelihood = replacement
    res = f.step(None, np.random.default_rng(1))
    expected = evaluations_per_frame("sir", 30) + refine_evaluations(f.config)
    assert res.evaluations == expected
    assert replacement.calls == {"parts": expected.part, "global": expected.body}
    assert f.total == expected + expected
