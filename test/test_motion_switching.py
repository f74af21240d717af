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

"""Switching motion update: diffusion vs APM prediction, per partition, batched."""

import dataclasses

import numpy as np
import pytest

from hppf_ros.config import MotionConfig
from hppf_ros.data.clips import load_clip
from hppf_ros.model.fit import fit_sequence
from hppf_ros.model.params import (
    BFV_INDEX,
    JOINT_ANGLE_INDEX,
    N_PARAMS,
    PARAM_INDEX,
    PARTITION_INDEX,
)
from hppf_ros.motion import ActionPrimitiveModel, APMError, MotionModel, diffusion_sigma

D = 3


@pytest.fixture(scope="module")
def walk():
    clip = load_clip("07_01")
    return fit_sequence(clip.joints15, clip.fps, sample_indices=clip.resampled_indices(20.0),
                        name=clip.name).params


@pytest.fixture(scope="module")
def apm(walk):
    return ActionPrimitiveModel(clusters=8, length=D).fit([walk])


@pytest.fixture(scope="module")
def particles(walk):
    rng = np.random.default_rng(5)
    return walk[20] + rng.normal(0, 0.02, (400, N_PARAMS))


#: The fixed velocity share (the default): the draws and moves below are written for it,
#: whatever the defaults become.
FIXED = dict(velocity_probability=0.5, velocity_reference=0.0, velocity_torso_cap=1.0,
             velocity_spine_cap=1.0)


def _cfg(**kw):
    return dataclasses.replace(MotionConfig(), **{**FIXED, **kw})


def _share(mm: MotionModel, velocity: np.ndarray, part: str) -> float | np.ndarray:
    """The one velocity share of ``part`` (every column's, checked equal): float or (P,)."""
    share = mm.velocity_share(velocity, part)
    assert share.shape[-1] == len(PARTITION_INDEX[part])
    np.testing.assert_array_equal(share, share[..., :1] + np.zeros_like(share))
    return float(share[0]) if share.ndim == 1 else share[:, 0]


def test_diffusion_sigma_by_parameter_kind():
    s = diffusion_sigma(_cfg(diffusion_position_m=0.01, diffusion_arm_rad=0.2))
    assert s.shape == (N_PARAMS,)
    np.testing.assert_array_equal(s[:3], 0.01)
    np.testing.assert_array_equal(s[PARTITION_INDEX["left_arm"]], 0.2)
    np.testing.assert_array_equal(s[PARTITION_INDEX["right_leg"]], 0.1)


def test_without_apm_it_is_gaussian_diffusion_of_the_partition_only():
    mm = MotionModel(None, _cfg(diffusion_position_m=0.03, diffusion_spine_rad=0.02))
    p = np.zeros((20000, N_PARAMS))
    out = mm.propagate(p, "torso", None, np.random.default_rng(0))
    cols = PARTITION_INDEX["torso"]
    std = out[:, cols].std(0)
    np.testing.assert_allclose(std, mm.sigma[cols], rtol=0.03)
    assert np.all(np.abs(out[:, cols].mean(0)) < 4 * mm.sigma[cols] / np.sqrt(len(p)))
    others = np.setdiff1d(np.arange(N_PARAMS), cols)
    np.testing.assert_array_equal(out[:, others], 0.0)
    assert mm.propagate(p, "torso", None, np.random.default_rng(0)) is not p


def test_switching_zero_equals_no_apm(apm, walk, particles):
    a = MotionModel(apm, _cfg(switching_probability=0.0)).propagate(
        particles, "left_leg", walk[18:20], np.random.default_rng(2))
    b = MotionModel(None, _cfg()).propagate(particles, "left_leg", walk[18:20],
                                             np.random.default_rng(2))
    np.testing.assert_array_equal(a, b)


def test_torso_is_never_moved_by_the_apm(apm, walk, particles):
    a = MotionModel(apm, _cfg(switching_probability=1.0)).propagate(
        particles, "torso", walk[18:20], np.random.default_rng(2))
    b = MotionModel(None, _cfg()).propagate(particles, "torso", walk[18:20],
                                             np.random.default_rng(2))
    np.testing.assert_array_equal(a, b)


def test_limb_update_uses_limb_or_segment_models(apm, walk, particles):
    hist = walk[18:20]
    cfg = _cfg(switching_probability=1.0, heating=0.0, difference_probability=1.0)
    cols = PARTITION_INDEX["right_arm"]
    limb = MotionModel(apm, dataclasses.replace(cfg, segment_probability=0.0)).propagate(
        particles, "right_arm", hist, np.random.default_rng(1))
    ref = apm.predict("right_arm", hist, particles, np.random.default_rng(0), 0.0,
                      mode="difference")
    np.testing.assert_allclose(limb[:, cols], ref, atol=1e-12)
    seg = MotionModel(apm, dataclasses.replace(cfg, segment_probability=1.0)).propagate(
        particles, "right_arm", hist, np.random.default_rng(1))
    for name in ("right_upper_arm", "right_lower_arm"):
        ref = apm.predict(name, hist, particles, np.random.default_rng(0), 0.0,
                          mode="difference")
        np.testing.assert_allclose(seg[:, BFV_INDEX[name]], ref, atol=1e-12)
    others = np.setdiff1d(np.arange(N_PARAMS), cols)
    np.testing.assert_array_equal(seg[:, others], particles[:, others])


def test_half_of_the_particles_take_the_apm_branch(apm, walk, particles):
    hist = walk[18:20]
    cfg = _cfg(heating=0.0, difference_probability=1.0, segment_probability=0.0)
    out = MotionModel(apm, cfg).propagate(particles, "head", hist, np.random.default_rng(7))
    ap = apm.predict("head", hist, particles, np.random.default_rng(0), 0.0, mode="difference")
    on_ap = np.all(np.abs(out[:, PARTITION_INDEX["head"]] - ap) < 1e-12, axis=1)
    # Binomial(400, 0.5): 4 standard deviations are 40 particles.
    assert abs(on_ap.sum() - 200) < 40
    # The others were diffused with the head sigma.
    step = out[~on_ap][:, PARTITION_INDEX["head"]] - particles[~on_ap][:, PARTITION_INDEX["head"]]
    assert 0.7 * 0.03 < step.std() < 1.3 * 0.03


def test_whole_particle_update(apm, walk, particles):
    cfg = _cfg(switching_probability=1.0, heating=0.0, difference_probability=1.0)
    out = MotionModel(apm, cfg).propagate(particles, "all", walk[18:20],
                                          np.random.default_rng(3))
    ref = apm.predict("whole_body", walk[18:20], particles, np.random.default_rng(0), 0.0,
                      mode="difference")
    np.testing.assert_allclose(out[:, JOINT_ANGLE_INDEX], ref, atol=1e-12)
    torso = PARTITION_INDEX["torso"]
    assert np.all(out[:, torso] != particles[:, torso])       # diffused, not AP


def test_columns_nudge_and_short_history(apm, walk, particles):
    mm = MotionModel(apm, _cfg(switching_probability=1.0))
    cols = np.array([0, 1, 3])
    out = mm.propagate(particles, cols, walk[18:20], np.random.default_rng(0),
                       diffusion_scale=0.1)
    others = np.setdiff1d(np.arange(N_PARAMS), cols)
    np.testing.assert_array_equal(out[:, others], particles[:, others])
    step = out[:, cols] - particles[:, cols]
    np.testing.assert_allclose(step.std(0), 0.1 * mm.sigma[cols], rtol=0.15)
    # Only one previous estimate (D - 1 = 2 needed): plain diffusion.
    a = mm.propagate(particles, "left_arm", walk[19:20], np.random.default_rng(4))
    b = MotionModel(None).propagate(particles, "left_arm", None, np.random.default_rng(4))
    np.testing.assert_array_equal(a, b)


def test_float32_deterministic_and_per_particle_history(apm, walk, particles):
    mm = MotionModel(apm, _cfg())
    p32 = particles.astype(np.float32)
    a = mm.propagate(p32, "left_leg", walk[18:20], np.random.default_rng(6))
    b = mm.propagate(p32, "left_leg", walk[18:20], np.random.default_rng(6))
    assert a.dtype == np.float32 and a.shape == p32.shape
    np.testing.assert_array_equal(a, b)
    per = np.broadcast_to(walk[18:20], (len(particles), 2, N_PARAMS))
    c = mm.propagate(p32, "left_leg", per, np.random.default_rng(6))
    np.testing.assert_array_equal(a, c)


def test_bad_arguments_are_named(apm, particles):
    with pytest.raises(APMError, match="motion.length=15"):
        MotionModel(apm, _cfg(length=15))
    with pytest.raises(APMError, match="not fitted"):
        MotionModel(ActionPrimitiveModel(), _cfg())
    with pytest.raises(ValueError, match="switching_probability"):
        MotionModel(None, _cfg(switching_probability=1.5))
    mm = MotionModel(None)
    with pytest.raises(KeyError, match="unknown part 'tail'"):
        mm.propagate(particles, "tail", None, np.random.default_rng(0))
    with pytest.raises(KeyError, match="columns"):
        mm.propagate(particles, np.array([30]), None, np.random.default_rng(0))
    with pytest.raises(ValueError, match="particles"):
        mm.propagate(particles[:, :20], "torso", None, np.random.default_rng(0))


def _turning_history(rate_rad: float, frames: int = 4) -> np.ndarray:
    """Estimates turning at ``rate_rad`` per frame, the right elbow bending at twice that."""
    h = np.zeros((frames, N_PARAMS))
    h[:, PARAM_INDEX["body_yaw"]] = rate_rad * np.arange(frames)
    h[:, PARAM_INDEX["right_elbow_flexion"]] = 2 * rate_rad * np.arange(frames)
    h[:, PARAM_INDEX["root_x"]] = 0.05 * np.arange(frames)          # walking along x
    return h


def test_angular_velocity_moves_the_chosen_particles_by_the_estimates_turn_rate():
    # no diffusion: every change is the velocity move; 0.2 rad per frame (a 180-deg turn
    # in ~0.8 s at 20 fps), averaged over the last 2 frames
    still = dict(diffusion_position_m=0.0, diffusion_yaw_rad=0.0, diffusion_spine_rad=0.0,
                 diffusion_arm_rad=0.0, velocity_frames=2)
    mm = MotionModel(None, _cfg(velocity_probability=0.3, **still))
    p = np.zeros((4000, N_PARAMS))
    out = mm.propagate(p, "torso", _turning_history(0.2), np.random.default_rng(1))
    yaw = out[:, PARAM_INDEX["body_yaw"]]
    moved = np.isclose(yaw, 0.2)
    assert np.all(moved | (yaw == 0.0))
    assert 0.27 < moved.mean() < 0.33                    # binomial(4000, 0.3): +-0.022 at 3 sd
    np.testing.assert_array_equal(out[:, PARAM_INDEX["root_x"]], 0.0)    # the filters' drift
    # an arm partition: its elbow at its own rate, the yaw untouched
    arm = mm.propagate(p, "right_arm", _turning_history(0.2), np.random.default_rng(1))
    elbow = arm[:, PARAM_INDEX["right_elbow_flexion"]]
    assert np.all(np.isclose(elbow, 0.4) | (elbow == 0.0)) and np.isclose(elbow, 0.4).any()
    np.testing.assert_array_equal(arm[:, PARAM_INDEX["body_yaw"]], 0.0)
    # a per-particle history gives the same moves
    per = np.broadcast_to(_turning_history(0.2), (len(p), 4, N_PARAMS))
    np.testing.assert_array_equal(
        mm.propagate(p, "torso", per, np.random.default_rng(1)), out)


def test_angular_velocity_off_outside_its_partitions_and_for_column_nudges(particles):
    h = _turning_history(0.2)
    on = MotionModel(None, _cfg(velocity_probability=1.0, velocity_partitions=["torso"]))
    off = MotionModel(None, _cfg(velocity_probability=0.0))
    for part in ("left_leg", np.array([0, 1, 3])):
        np.testing.assert_array_equal(
            on.propagate(particles, part, h, np.random.default_rng(3)),
            off.propagate(particles, part, h, np.random.default_rng(3)))
    # one estimate only: no velocity yet, plain diffusion
    np.testing.assert_array_equal(
        on.propagate(particles, "torso", h[-1:], np.random.default_rng(3)),
        off.propagate(particles, "torso", h[-1:], np.random.default_rng(3)))
    moved = on.propagate(particles, "torso", h, np.random.default_rng(3))
    shift = moved[:, PARAM_INDEX["body_yaw"]] - off.propagate(
        particles, "torso", h, np.random.default_rng(3))[:, PARAM_INDEX["body_yaw"]]
    np.testing.assert_allclose(shift, 0.2)
    with pytest.raises(ValueError, match="velocity_probability"):
        MotionModel(None, _cfg(velocity_probability=-0.1))


def test_velocity_share_by_speed_in_diffusion_sigmas():
    # arms diffuse by 0.1 rad per frame: with r0 = 1 the full share 0.8 is reached at
    # 0.1 rad per frame, half of it at 0.05
    mm = MotionModel(None, _cfg(velocity_probability=0.8, velocity_reference=1.0,
                                diffusion_arm_rad=0.1, diffusion_yaw_rad=0.05))
    arm = "right_arm"
    v = np.zeros(N_PARAMS)
    assert _share(mm, v, arm) == 0.0                       # a still arm: none
    v[PARAM_INDEX["right_elbow_flexion"]] = 0.05
    assert _share(mm, v, arm) == pytest.approx(0.4)
    v[PARAM_INDEX["right_shoulder_flexion"]] = -0.02              # the fastest column counts
    assert _share(mm, v, arm) == pytest.approx(0.4)
    v[PARAM_INDEX["right_elbow_flexion"]] = 0.3                   # a punch: capped at 0.8
    assert _share(mm, v, arm) == pytest.approx(0.8)
    # the torso: a 0.01 rad per frame turn of the 0.05 rad yaw sigma is a fifth
    v[PARAM_INDEX["body_yaw"]] = 0.01
    assert _share(mm, v, "torso") == pytest.approx(0.16)
    # r0 = 2 halves every ratio; per-particle velocities give a share per particle
    mm2 = MotionModel(None, _cfg(velocity_probability=0.8, velocity_reference=2.0))
    per = np.zeros((3, N_PARAMS))
    per[:, PARAM_INDEX["right_elbow_flexion"]] = [0.0, 0.1, 0.5]
    np.testing.assert_allclose(_share(mm2, per, arm), [0.0, 0.4, 0.8])
    # a column without diffusion is fast as soon as it moves; r0 = 0 is the fixed share
    still = MotionModel(None, _cfg(velocity_probability=0.8, velocity_reference=1.0,
                                   diffusion_arm_rad=0.0))
    assert _share(still, v, arm) == 0.8
    assert _share(still, np.zeros(N_PARAMS), arm) == 0.0
    assert _share(MotionModel(None, _cfg(velocity_probability=0.8)), v, arm) == 0.8


def _velocity_moves(model: MotionModel, part: str, history: np.ndarray) -> np.ndarray:
    """``(4000, 24)``: what ``model`` adds to 4000 still particles of ``part`` beyond the
    diffusion alone (the same draws with no velocity move, seed 2)."""
    off = MotionModel(None, dataclasses.replace(model.config, velocity_probability=0.0))
    p = np.zeros((4000, N_PARAMS))
    return (model.propagate(p, part, history, np.random.default_rng(2))
            - off.propagate(p, part, history, np.random.default_rng(2)))


def test_share_by_speed_moves_that_fraction_of_the_particles():
    # the elbow bends at 0.4 rad per frame, 4 arm sigmas: r0 = 8 gives half of 0.6
    h = _turning_history(0.2)
    cfg = dict(velocity_probability=0.6, diffusion_arm_rad=0.1)
    by_speed = MotionModel(None, _cfg(velocity_reference=8.0, **cfg))
    shift = _velocity_moves(by_speed, "right_arm", h)[:, PARAM_INDEX["right_elbow_flexion"]]
    moved = np.isclose(shift, 0.4)
    assert np.all(moved | np.isclose(shift, 0.0, atol=1e-12))
    assert 0.276 < moved.mean() < 0.324                  # binomial(4000, 0.3): +-0.022 at 3 sd


def _track_walk(**motion: float) -> np.ndarray:
    """Estimates of 5 frame sets of the default walk, 40 particles, seed 3, ``motion`` set."""
    from hppf_ros import pipeline
    from hppf_ros.config import TrackerConfig
    from hppf_ros.data.humaneva import HumanEvaSequence
    from hppf_ros.data.synth.cache import default_sequence
    from hppf_ros.session import TrackSession

    seq = HumanEvaSequence(default_sequence(), "S2", "Combo", 1)
    config = TrackerConfig(particles=40, seed=3)
    for key, value in motion.items():
        setattr(config.motion, key, value)
    session = TrackSession(config, init_source="ground_truth", body_id="b0")
    for cam in seq.camera_names:
        session.set_background(cam, list(seq.background(cam)))
    result = pipeline.run(session, (seq.frame_set(f) for f in seq.frame_ids[::3][:5]))
    return np.array([s.estimate.params for s in result.steps])


def test_share_by_speed_keeps_the_draws_and_a_tracker_run_is_deterministic(particles):
    # a tiny r0 gives every moving partition the full share: the same draws and moves as
    # the fixed share (r0 = 0), so adding the option changed nothing with it off
    h = _turning_history(0.2)
    fixed = MotionModel(None, _cfg(velocity_probability=0.5))
    tiny = MotionModel(None, _cfg(velocity_probability=0.5, velocity_reference=1e-9))
    for part in ("torso", "right_arm"):
        np.testing.assert_array_equal(
            tiny.propagate(particles, part, h, np.random.default_rng(4)),
            fixed.propagate(particles, part, h, np.random.default_rng(4)))

    def track(reference: float) -> np.ndarray:
        return _track_walk(**{**FIXED, "velocity_reference": reference})

    by_speed = track(1.0)
    np.testing.assert_array_equal(by_speed, track(1.0))          # same seed, same estimates
    np.testing.assert_array_equal(track(0.0), track(1e-9))       # r0 = 0 is the fixed share
    assert not np.array_equal(by_speed, track(0.0))              # and the option acts


def test_velocity_reference_refused_when_negative_or_not_finite():
    for bad in (-0.5, float("nan"), float("inf")):
        with pytest.raises(ValueError, match=r"^motion\.velocity_reference: .*got"):
            MotionModel(None, _cfg(velocity_reference=bad))


def _both(cap: float) -> dict[str, float]:
    """Both torso caps (heading and spine) at ``cap``: the one torso cap of before."""
    return dict(velocity_torso_cap=cap, velocity_spine_cap=cap)


def test_torso_cap_limits_only_the_torsos_share():
    # p 0.75 from one sigma per frame, the torso at most 0.5: a 180-degree turn's heading
    # (0.2 rad per frame, 4 yaw sigmas) and a punching elbow (0.3 rad, 3 arm sigmas)
    mm = MotionModel(None, _cfg(velocity_probability=0.75, velocity_reference=1.0,
                                **_both(0.5), diffusion_yaw_rad=0.05,
                                diffusion_arm_rad=0.1))
    v = np.zeros(N_PARAMS)
    v[PARAM_INDEX["body_yaw"]] = 0.2
    v[PARAM_INDEX["right_elbow_flexion"]] = 0.3
    assert _share(mm, v, "torso") == 0.5
    assert _share(mm, v, "right_arm") == pytest.approx(0.75)
    # below the cap the speed rule holds: 0.01 rad per frame is a fifth of the yaw sigma
    v[PARAM_INDEX["body_yaw"]] = 0.01
    assert _share(mm, v, "torso") == pytest.approx(0.15)
    per = np.zeros((3, N_PARAMS))
    per[:, PARAM_INDEX["body_yaw"]] = [0.0, 0.02, 0.2]
    np.testing.assert_allclose(_share(mm, per, "torso"), [0.0, 0.3, 0.5])
    # with the fixed share (r0 = 0) the torso gets the cap, the limbs the share
    fixed = MotionModel(None, _cfg(velocity_probability=0.75, **_both(0.5)))
    assert (_share(fixed, v, "torso"), _share(fixed, v, "left_leg")) == (0.5, 0.75)
    # a cap above the share changes nothing
    assert _share(MotionModel(None, _cfg(velocity_probability=0.4, **_both(0.6))),
                  v, "torso") == 0.4


def test_torso_cap_moves_that_fraction_of_the_torso_particles():
    h = _turning_history(0.2)
    capped = MotionModel(None, _cfg(velocity_probability=0.9, velocity_reference=1.0,
                                    **_both(0.3)))
    shift = _velocity_moves(capped, "torso", h)[:, PARAM_INDEX["body_yaw"]]
    moved = np.isclose(shift, 0.2)
    assert np.all(moved | np.isclose(shift, 0.0, atol=1e-12))
    assert 0.276 < moved.mean() < 0.324                  # binomial(4000, 0.3): +-0.022 at 3 sd
    # the arm is not capped: 0.4 rad per frame, 4 sigmas, the full 0.9
    arm = _velocity_moves(capped, "right_arm", h)[:, PARAM_INDEX["right_elbow_flexion"]]
    assert 0.876 < np.isclose(arm, 0.4).mean() < 0.924  # binomial(4000, 0.9): +-0.014


def test_torso_cap_off_is_the_fixed_share_tracker_and_the_default_is_deterministic():
    track = _track_walk
    # caps at or above the fixed share's 0.5 leave that tracker bit for bit
    fixed = track(**FIXED)
    np.testing.assert_array_equal(fixed, track(**{**FIXED, **_both(0.5)}))
    # the default (docs/accuracy.md): 0.75 by speed from one sd per frame, the torso at
    # most 0.5 in heading and spine
    default = track()
    np.testing.assert_array_equal(default, track(velocity_probability=0.75,
                                                 velocity_reference=1.0, **_both(0.5)))
    np.testing.assert_array_equal(default, track())                       # same seed
    assert not np.array_equal(default, track(velocity_torso_cap=1.0))     # each cap acts
    assert not np.array_equal(default, track(velocity_spine_cap=1.0))
    assert not np.array_equal(default, fixed)


def test_heading_and_spine_caps_per_column():
    # p 0.75 from one sigma per frame (all torso angles 0.05 rad), the heading at most
    # 0.5, the spine uncapped: a turn at 0.2 rad per frame (4 sigmas) gives the heading
    # 0.5 and the spine lean the full 0.75; the position columns take the heading's cap
    mm = MotionModel(None, _cfg(velocity_probability=0.75, velocity_reference=1.0,
                                velocity_torso_cap=0.5, velocity_spine_cap=1.0,
                                diffusion_yaw_rad=0.05, diffusion_spine_rad=0.05))
    cols = PARTITION_INDEX["torso"]
    spine = np.isin(cols, [PARAM_INDEX["spine_tilt"], PARAM_INDEX["spine_azimuth"]])
    np.testing.assert_array_equal(mm.velocity_caps("torso"), np.where(spine, 1.0, 0.5))
    np.testing.assert_array_equal(mm.velocity_caps("left_arm"), 1.0)
    v = np.zeros(N_PARAMS)
    v[PARAM_INDEX["body_yaw"]] = 0.2
    np.testing.assert_allclose(mm.velocity_share(v, "torso"), np.where(spine, 0.75, 0.5))
    # the speed is the partition's: a lean at 0.02 rad per frame alone (0.4 sigma) gives
    # both groups 0.3, under both caps
    v[PARAM_INDEX["body_yaw"]] = 0.0
    v[PARAM_INDEX["spine_tilt"]] = -0.02
    np.testing.assert_allclose(mm.velocity_share(v, "torso"), 0.3)
    # per particle: (P, n_cols)
    per = np.zeros((2, N_PARAMS))
    per[:, PARAM_INDEX["spine_azimuth"]] = [0.01, 0.1]
    np.testing.assert_allclose(mm.velocity_share(per, "torso"),
                               [np.full(len(cols), 0.15), np.where(spine, 0.75, 0.5)])
    # the fixed share (r0 = 0): each group its cap or the share
    fixed = MotionModel(None, _cfg(velocity_probability=0.75, velocity_torso_cap=0.2,
                                   velocity_spine_cap=0.6))
    np.testing.assert_allclose(fixed.velocity_share(v, "torso"), np.where(spine, 0.6, 0.2))


def _leaning_turn(frames: int = 4) -> np.ndarray:
    """Estimates turning at 0.2 rad per frame while the spine tilts by 0.1 rad per frame."""
    h = _turning_history(0.2, frames)
    h[:, PARAM_INDEX["spine_tilt"]] = 0.1 * np.arange(frames)
    return h


def test_heading_and_spine_caps_move_those_fractions_with_one_draw():
    # p 0.9, the heading at most 0.3, the spine at most 0.6: of 4000 particles about 30 %
    # move their heading, 60 % their spine, and every one that moves its heading also
    # moves its spine (one draw per particle, below 0.3 is below 0.6)
    h = _leaning_turn()
    capped = MotionModel(None, _cfg(velocity_probability=0.9, velocity_reference=1.0,
                                    velocity_torso_cap=0.3, velocity_spine_cap=0.6))
    shift = _velocity_moves(capped, "torso", h)
    heading = np.isclose(shift[:, PARAM_INDEX["body_yaw"]], 0.2)
    tilt = np.isclose(shift[:, PARAM_INDEX["spine_tilt"]], 0.1)
    assert np.all(heading | np.isclose(shift[:, PARAM_INDEX["body_yaw"]], 0.0, atol=1e-12))
    assert np.all(tilt | np.isclose(shift[:, PARAM_INDEX["spine_tilt"]], 0.0, atol=1e-12))
    assert 0.276 < heading.mean() < 0.324                # binomial(4000, 0.3): +-0.022 at 3 sd
    assert 0.573 < tilt.mean() < 0.627                   # binomial(4000, 0.6): +-0.023
    assert np.all(tilt[heading])
    np.testing.assert_array_equal(shift[:, :3], 0.0)    # the position has no velocity move


def test_equal_caps_move_the_whole_torso_or_none_as_the_one_cap_did():
    # the one-cap rule of before, written out: a diffused particle moves every torso angle
    # by the velocity if one draw is below min(p share by speed, cap); the same draws
    h = _leaning_turn()
    cfg = _cfg(velocity_probability=0.75, velocity_reference=1.0, **_both(0.4))
    mm = MotionModel(None, cfg)
    p = np.random.default_rng(7).normal(0, 0.1, (500, N_PARAMS))
    out = mm.propagate(p, "torso", h, np.random.default_rng(11))
    rng = np.random.default_rng(11)
    cols = PARTITION_INDEX["torso"]
    rng.random(len(p))                                           # the switch (no APM)
    step = mm.sigma[cols] * rng.standard_normal((len(p), len(cols)))
    velocity = mm.angular_velocity(h)
    ratio = np.abs(velocity[cols]) / mm.sigma[cols]
    moving = rng.random(len(p)) < min(0.75 * min(1.0, ratio.max()), 0.4)
    step[moving] += velocity[cols]
    expected = p.copy()
    expected[:, cols] = p[:, cols] + step
    np.testing.assert_array_equal(out, expected)


def test_torso_caps_refused_outside_zero_one():
    from hppf_ros.config import ConfigError, TrackerConfig, with_overrides

    for key in ("velocity_torso_cap", "velocity_spine_cap"):
        for bad in (-0.1, 1.5, float("nan")):
            with pytest.raises(ValueError, match=rf"^motion\.{key}: .*got"):
                MotionModel(None, _cfg(**{key: bad}))
            with pytest.raises(ConfigError) as err:
                with_overrides(TrackerConfig(), {f"motion.{key}": bad})
            assert str(err.value).startswith(f"motion.{key}: got ")
