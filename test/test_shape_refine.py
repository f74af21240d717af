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

"""Size refinement from silhouettes (detect.shape_refine), scaled shapes, bone errors.

The scenes are rendered by the package's own reference rasteriser and observed by the real
observer (test/likelihood_scene.py): a body 4 % larger than the refiner's starting shape
is found again from its silhouettes.
"""

from __future__ import annotations

import numpy as np
import pytest
from likelihood_scene import _noisy, background, compose, ring_cameras, true_pose

from hppf_ros.config import ObserveConfig
from hppf_ros.detect.shape_refine import (
    ShapeRefiner,
    ShapeRefineSettings,
    parabola_vertex,
    silhouette_counts,
)
from hppf_ros.likelihood import rasterise_parts
from hppf_ros.model.fit import fit_shape, shape_error_mm
from hppf_ros.model.kinematics import forward_kinematics, joint_positions
from hppf_ros.model.params import PARAM_INDEX
from hppf_ros.model.shape import PART_NAMES, BodyShape, ShapeError
from hppf_ros.observe import Observer

SHAPE = BodyShape.default()


def _observe(pose: np.ndarray, shape: BodyShape, cameras, seed: int = 0):
    rng = np.random.default_rng(seed)
    body = forward_kinematics(pose[None], shape)
    out = []
    for cam in cameras:
        bg = background(rng)
        frames = [_noisy(rng, bg) for _ in range(6)]
        image = _noisy(rng, compose(bg, rasterise_parts(body, shape, cam)[0]))
        out.append(Observer(cam.name, ObserveConfig(), frames).observe(image))
    return out


def test_scaled_shape_and_bone_errors():
    big = SHAPE.scaled(1.1)
    assert np.allclose(big.lengths, 1.1 * SHAPE.lengths)
    assert np.allclose(big.radii, 1.1 * SHAPE.radii) and np.allclose(big.aspect, SHAPE.aspect)
    assert big.head_top_distance == pytest.approx(1.1 * SHAPE.head_top_distance)
    # the head bone is thorax to head joint (0.27 m for the nominal adult), not the frustum
    assert SHAPE.bone_lengths()[1] == pytest.approx(0.27)
    assert SHAPE.bone_lengths()[0] == pytest.approx(0.46)
    errors = shape_error_mm(big, SHAPE)
    assert list(errors) == list(PART_NAMES)
    assert errors["torso"] == pytest.approx(46.0) and errors["head"] == pytest.approx(27.0)
    # fit_shape of the model's own joints gives the model's bones back
    joints = joint_positions(true_pose()[None], SHAPE)
    assert max(abs(v) for v in shape_error_mm(fit_shape(joints), SHAPE).values()) < 1e-6
    with pytest.raises(ShapeError, match="factor must be finite and > 0"):
        SHAPE.scaled(0.0)


def test_parabola_vertex():
    x = np.array([0.96, 0.98, 1.0, 1.02, 1.04])
    assert parabola_vertex(x, -(x - 1.013) ** 2) == pytest.approx(1.013)
    assert parabola_vertex(x, x) == pytest.approx(1.04)          # best at the end
    assert parabola_vertex(x, np.ones(5)) == pytest.approx(0.96)   # flat: the first best


def test_silhouette_counts_of_the_rendered_body():
    cameras = ring_cameras()
    pose = true_pose()
    obs = _observe(pose, SHAPE, cameras)
    inter, model, fg = silhouette_counts(pose, SHAPE, cameras, obs)
    # the drawn outlines are the rendered ones: measured 94 % of the drawn pixels on the
    # foreground (a filled outline takes every pixel its border touches), 99.9 % of the
    # foreground drawn
    assert model > 4000 and inter / model > 0.9 and inter / fg > 0.9
    # a camera's observation missing: that camera is left out
    inter3, model3, _ = silhouette_counts(pose, SHAPE, cameras, obs[:3])
    assert 0 < model3 < model and inter3 < inter


def test_refiner_finds_a_larger_body_from_its_silhouettes():
    cameras = ring_cameras()
    pose = true_pose()
    truth = SHAPE.scaled(1.04)
    grown = pose.copy()
    grown[PARAM_INDEX["root_z"]] *= 1.04
    # two frame sets of the same body in two poses; the estimates are the poses the
    # starting shape would have (the pelvis 4 % lower), off by 2 cm sideways
    other = pose.copy()
    other[PARAM_INDEX["body_yaw"]] += 0.8
    other[PARAM_INDEX["left_knee_flexion"]] = 0.9
    grown_other = other.copy()
    grown_other[PARAM_INDEX["root_z"]] *= 1.04
    settings = ShapeRefineSettings(frame_sets=2)
    refiner = ShapeRefiner(SHAPE, cameras, settings=settings)
    for seed, (seen, estimate) in enumerate(((grown, pose), (grown_other, other))):
        estimate = estimate.copy()
        estimate[PARAM_INDEX["root_x"]] += 0.02
        assert not refiner.done
        refiner.add(estimate, _observe(seen, truth, cameras, seed))
    assert refiner.done
    result = refiner.result()
    print(result.scales, result.overlap, result.scale)
    assert result.frame_sets == 2 and len(result.overlap) == 7
    assert int(np.argmax(result.overlap)) == 5          # 1.04 of 0.94 ... 1.06
    assert result.scale == pytest.approx(1.04, abs=0.01)
    assert np.allclose(result.shape.lengths, result.scale * SHAPE.lengths)
    # the same frame sets again give the same scale: no random draws
    again = ShapeRefiner(SHAPE, cameras, settings=settings)
    again.add(pose, _observe(grown, truth, cameras, 0))
    again.add(other, _observe(grown_other, truth, cameras, 1))
    first = ShapeRefiner(SHAPE, cameras, settings=settings)
    first.add(pose, _observe(grown, truth, cameras, 0))
    first.add(other, _observe(grown_other, truth, cameras, 1))
    assert again.result().scale == first.result().scale


def test_bad_settings_name_the_field():
    with pytest.raises(ValueError, match="scale_steps >= 1"):
        ShapeRefineSettings(scale_steps=0)
    with pytest.raises(ValueError, match="scale_step x scale_steps < 0.5"):
        ShapeRefineSettings(scale_step=0.2, scale_steps=3)
