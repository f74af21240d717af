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

import json

import numpy as np
import pytest

from hppf_ros.cli import main
from hppf_ros.data.clips import load_clip, shipped_clips
from hppf_ros.model.fit import (
    FitError,
    FittedSequence,
    fit_pose,
    fit_sequence,
    fit_shape,
    inverse_kinematics,
)
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.model.params import HIGH, LOW, PARAM_INDEX, fraction_inside
from hppf_ros.model.shape import BodyShape
from hppf_ros.motion.training import fit_clip

WALKS = [p.stem for p in shipped_clips("walk")]


@pytest.fixture(scope="module")
def walk_fits():
    return {name: fit_clip(name, 20.0) for name in WALKS}


def test_all_walking_clips_fit_within_25_mm(walk_fits):
    assert len(walk_fits) == 11
    errors = np.concatenate([f.errors for f in walk_fits.values()])
    assert 1000 * errors.mean() <= 25.0
    # a per-clip ceiling too, so one bad clip cannot hide behind the others
    assert max(f.mean_error_mm for f in walk_fits.values()) <= 25.0
    for f in walk_fits.values():
        assert f.fps == 20.0 and f.source_fps == 120.0
        assert np.all(np.diff(f.sample_indices) > 0)


def test_fitted_walks_lie_inside_the_nominal_ranges(walk_fits):
    for name, f in walk_fits.items():
        assert fraction_inside(f.params).min() > 0.99, name


@pytest.mark.parametrize("clip,rate", [("cmu_02_05_punch", 4.0), ("cmu_13_26_gesture", 2.0),
                                       ("cmu_02_03_jog", 20.0), ("cmu_09_06_run", 20.0)])
def test_other_activities_fit_and_stay_in_range(clip, rate):
    f = fit_clip(clip, rate)
    assert f.mean_error_mm < 15.0
    assert fraction_inside(f.params).min() > 0.99


def test_fit_is_deterministic():
    a, b = fit_clip("cmu_02_01_walk", 20.0), fit_clip("cmu_02_01_walk", 20.0)
    assert np.array_equal(a.params, b.params) and np.array_equal(a.errors, b.errors)


def test_fitted_sequence_round_trip(tmp_path, walk_fits):
    f = walk_fits["cmu_07_01_walk"]
    f.save(tmp_path / "fit.npz")
    g = FittedSequence.load(tmp_path / "fit.npz")
    assert g.name == f.name and g.fps == f.fps and g.source_fps == f.source_fps
    assert np.array_equal(g.params, f.params) and np.array_equal(g.errors, f.errors)
    assert np.array_equal(g.sample_indices, f.sample_indices)
    assert np.array_equal(g.shape.lengths, f.shape.lengths)
    assert np.allclose(g.joints(), f.joints())
    np.savez(tmp_path / "bad.npz", params=f.params)
    with pytest.raises(FitError, match=r"bad\.npz: not a fitted sequence, missing keys"):
        FittedSequence.load(tmp_path / "bad.npz")


def model_sequence(shape, n=60, seed=0):
    """A model-generated sequence: the subject turns 1.5 times while moving its limbs."""
    rng = np.random.default_rng(seed)
    t = np.linspace(0, 1, n)[:, None]
    mid, half = (LOW + HIGH) / 2, (HIGH - LOW) / 2
    phase = rng.uniform(0, 2 * np.pi, 24)
    p = mid + 0.5 * half * np.sin(2 * np.pi * t + phase)
    p[:, :3] = [0.5, -1.0, 0.95] + 0.1 * np.sin(2 * np.pi * t + phase[:3])
    p[:, PARAM_INDEX["body_yaw"]] = 3 * np.pi * t[:, 0]
    return p


def test_fit_recovers_a_model_generated_sequence_with_continuous_yaw():
    shape = BodyShape.default()
    truth = model_sequence(shape)
    joints = forward_kinematics(truth, shape).joints
    fitted_shape = fit_shape(joints)
    assert np.allclose(fitted_shape.lengths, shape.lengths)
    assert fitted_shape.hip_half_width == pytest.approx(shape.hip_half_width)
    assert np.allclose(fitted_shape.shoulder_offset, shape.shoulder_offset)
    f = fit_sequence(joints, source_fps=60.0, sample_indices=np.arange(0, 60, 3))
    assert f.fps == 20.0 and f.errors.max() < 5e-4
    yaw = f.params[:, PARAM_INDEX["body_yaw"]]
    assert np.abs(np.diff(yaw)).max() < 0.5 and yaw[-1] > 2.5 * np.pi
    # the weak pull toward the previous frame biases the fit by well under a milliradian
    assert np.allclose(yaw, truth[::3, PARAM_INDEX["body_yaw"]], atol=2e-3)


def test_inverse_kinematics_and_single_pose_fit():
    shape = BodyShape.default()
    truth = model_sequence(shape, n=20, seed=1)
    joints = forward_kinematics(truth, shape).joints
    ik = inverse_kinematics(joints)
    assert np.abs(forward_kinematics(ik, shape).joints - joints).max() < 1e-9
    # a real mocap pose: fit one frame from scratch, with the clip's own shape
    clip = load_clip("cmu_05_01_walk")
    j15 = clip.joints15
    s = fit_shape(j15)
    p = fit_pose(j15[200], s)
    err = np.linalg.norm(forward_kinematics(p, s).joints - j15[200], axis=-1)
    assert p.shape == (24,) and err.mean() < 0.015
    with pytest.raises(FitError, match=r"expected one pose \(15, 3\)"):
        fit_pose(j15[:2], s)


def test_fit_mocap_command(tmp_path, capsys):
    out, js = tmp_path / "f.npz", tmp_path / "f.json"
    assert main(["fit-mocap", "--clip", "09_06", "--out", str(out), "--json", str(js)]) == 0
    text = capsys.readouterr().out
    assert "left_knee" in text and "mean" in text
    data = json.loads(js.read_text())
    f = FittedSequence.load(out)
    assert data["mean_error_mm"] == pytest.approx(f.mean_error_mm)
    assert f"{f.mean_error_mm:.1f}" in text
    assert main(["fit-mocap", "--clip", "no_such_clip"]) == 2
    assert "no_such_clip" in capsys.readouterr().err
