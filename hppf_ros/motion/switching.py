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

"""The switching motion update the filters call, level by level (hppf.md sections 3 and 4).

Per particle and step, with ``switching_probability`` (the paper: "equal probabilities"),
a partition's parameters are predicted by the action primitive model, otherwise they are
diffused, ``p' = p + B e`` with ``B`` diagonal (:func:`diffusion_sigma`). The switch keeps
movement the training data never showed possible.

Which BFV moves which partition (the paper lists the 14 BFVs and says they update the
partitions of the levels, but not which where; this is the project reading):

* ``torso`` (level 1: root position, yaw, spine tilt and azimuth): diffusion only; the
  paper's BFVs are joint angles and none covers these parameters;
* ``head``: the head BFV;
* each arm / leg partition: per particle, either its limb BFV (4 angles, one model) or,
  with ``segment_probability``, its two segment BFVs (upper: flexion + abduction, lower:
  twist + hinge, each its own model). The segment models see only 2 angles, so they
  generalise to limb coordinations the limb model never saw (a normal arm swing with an
  unusual elbow), while the limb model keeps the coordination it did see;
* ``"all"`` (a whole-particle update, e.g. the SIR and APF baselines that move every
  parameter at once): torso by diffusion, the 18 joint angles by the whole-body BFV;
* a BFV name: that BFV's columns, by that BFV's model;
* an array of column indices: diffusion only (the filters' slight nudge of higher-level
  parameters at a lower level, usually with a small ``diffusion_scale``).

NBFV or difference draw: the paper gives both the NBFV form (6) and the difference form
(7) and switches "between (8) and the AP based models defined in (6) and (7)" without a
rule for choosing between (6) and (7). The project draws (7) with
``difference_probability`` (default 0.5) and (6) otherwise, per particle: (6) pulls a
particle back to the trained pose of its cluster (recovers a drifting limb but ignores
a subject's own offsets), (7) keeps the particle's pose and adds the cluster's typical step
(follows the subject but lets errors persist); an even mix keeps both behaviours.

Without a model, or while the tracker has fewer than ``D - 1`` previous estimates (the
first frames), every update is plain diffusion.

Angular velocity (``velocity_probability``): a diffused particle of a partition in
``velocity_partitions`` also moves its angles by the tracker's recent angular velocity
(the mean change over the last ``velocity_frames`` estimates), with that probability.
Diffusion alone lets the cloud follow a joint only as fast as its sigma (0.05 rad per frame
for the heading): a 180-degree turn in 1 s (up to 0.24 rad per frame) or a punch (a
shoulder or elbow at 0.3-0.4 rad per frame) leaves it behind, and the APM has seen no
turns and, held out, no punches. It is a per-particle mixture, not a drift of every
particle: the particles that keep still (and the AP predictions) remain, so a wrong
velocity estimate cannot carry the whole cloud away (a drift of every particle's heading
ran away into a turn, docs/filters.md). The root position is left out: the filters already
move it by its velocity (``filter.velocity_gain``).

Share by speed (``velocity_reference`` r0 > 0): the share is then ``velocity_probability
* min(1, max_c |v_c| / (r0 sigma_c))`` over the partition's columns ``c`` (``sigma`` the
diffusion's sd), per partition and frame. A fixed share is a compromise: the punch's arms
(several sigma per frame) want more particles moved, the walk's slow limbs fewer (a moved
particle of a limb that is nearly still is a particle spent on a noisy velocity), and one
number could not serve both. Scaling by the speed in sigma units gives a fast limb the
full share and a still one almost none. Measured: docs/accuracy.md.

Torso caps (``velocity_torso_cap``, ``velocity_spine_cap`` < 1): the torso's share is at
most ``velocity_torso_cap`` in its heading (``body_yaw``) and at most
``velocity_spine_cap`` in its spine lean (``spine_tilt``, ``spine_azimuth``), whatever the
speed (its position has no angular velocity). The speed scaling is per partition, so in a
turn the heading, several sigma per frame, gets the full share like a punching arm; the
caps let the limbs have a large share while the torso, which carries the whole body and
whose wrong move costs every joint, keeps a small one. Two caps because the torso's two
groups want different things: the turn is carried by the heading, the punch by the trunk
leaning into each throw (docs/accuracy.md). Both groups take the share from the speed of
the whole partition (its fastest column, as every partition) and one draw per particle
decides both (a particle moves its heading if the draw is below the heading's share, its
spine if below the spine's), so with equal caps a particle moves all its torso angles or
none, as with the one cap before.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hppf_ros.config import MotionConfig
from hppf_ros.model.params import (
    BFVS,
    JOINT_ANGLE_INDEX,
    N_PARAMS,
    PARAMS,
    PARTITION_INDEX,
    PARTITIONS,
    check_params,
)
from hppf_ros.motion.apm import ActionPrimitiveModel, APMError, load_default
from hppf_ros.motion.bfv import bfv_columns

#: Alternative BFV sets (each covering the same columns) per partition with an AP model.
_LIMB_SEGMENTS: dict[str, tuple[str, str]] = {
    "left_arm": ("left_upper_arm", "left_lower_arm"),
    "right_arm": ("right_upper_arm", "right_lower_arm"),
    "left_leg": ("left_thigh", "left_shin"),
    "right_leg": ("right_thigh", "right_shin"),
}
ALL = "all"
#: Columns the angular-velocity move may shift: the angles (the root position has the
#: filters' own velocity drift).
_ANGLE = np.array([p.unit == "rad" for p in PARAMS])
#: The torso's spine-lean columns (``velocity_spine_cap``); its other columns take
#: ``velocity_torso_cap`` (the heading; the position has no angular velocity).
_SPINE = np.array([p.name in ("spine_tilt", "spine_azimuth") for p in PARAMS])


def diffusion_sigma(config: MotionConfig) -> np.ndarray:
    """Per-parameter diffusion standard deviations ``B`` ``(24,)`` (m or rad per frame).

    Kinds are read from the parameter table: metres -> position, ``body_yaw`` -> yaw, the
    other torso parameters -> spine, then head, arm and leg partitions.
    """
    by_partition = {"head": config.diffusion_head_rad,
                    "left_arm": config.diffusion_arm_rad, "right_arm": config.diffusion_arm_rad,
                    "left_leg": config.diffusion_leg_rad, "right_leg": config.diffusion_leg_rad}
    sigma = []
    for p in PARAMS:
        if p.unit == "m":
            sigma.append(config.diffusion_position_m)
        elif p.name == "body_yaw":
            sigma.append(config.diffusion_yaw_rad)
        elif p.partition == "torso":
            sigma.append(config.diffusion_spine_rad)
        else:
            sigma.append(by_partition[p.partition])
    out = np.array(sigma, dtype=float)
    if np.any(out < 0) or not np.all(np.isfinite(out)):
        raise ValueError(f"motion.diffusion_*: standard deviations must be >= 0, got {out}")
    return out


def _plan(part: str | np.ndarray) -> tuple[np.ndarray, np.ndarray, list[tuple[str, ...]]]:
    """(columns to update, columns an AP model may move, alternative BFV sets)."""
    if isinstance(part, str):
        if part == ALL:
            return np.arange(N_PARAMS), JOINT_ANGLE_INDEX, [("whole_body",)]
        if part in _LIMB_SEGMENTS:
            return PARTITION_INDEX[part], PARTITION_INDEX[part], [(part,), _LIMB_SEGMENTS[part]]
        if part == "head":
            return PARTITION_INDEX[part], PARTITION_INDEX[part], [("head",)]
        if part in PARTITION_INDEX:                       # torso: no BFV covers it
            return PARTITION_INDEX[part], np.empty(0, dtype=np.intp), []
        if part in BFVS:
            cols = bfv_columns(part)
            return cols, cols, [(part,)]
        raise KeyError(f"unknown part {part!r}: expected a partition {PARTITIONS}, a BFV "
                       f"{BFVS}, {ALL!r} or an array of column indices")
    cols = np.asarray(part)
    if cols.ndim != 1 or not np.issubdtype(cols.dtype, np.integer) or cols.size == 0 \
            or cols.min() < 0 or cols.max() >= N_PARAMS:
        raise KeyError(f"columns: expected a non-empty 1-D array of indices in 0..{N_PARAMS - 1},"
                       f" got {part!r}")
    return cols, np.empty(0, dtype=np.intp), []


class MotionModel:
    """Switching motion update: APM prediction or Gaussian diffusion, per particle.

    ``apm`` None gives plain diffusion everywhere. The model's D must equal
    ``config.length``.
    """

    def __init__(self, apm: ActionPrimitiveModel | None,
                 config: MotionConfig | None = None) -> None:
        self.config = MotionConfig() if config is None else config
        if apm is not None:
            if not apm.fitted:
                raise APMError("MotionModel: the action primitive model is not fitted")
            if apm.length != self.config.length:
                raise APMError(f"motion.length={self.config.length} but the action primitive "
                               f"model has D={apm.length}; train one with "
                               f"`hppf train-apm -D {self.config.length}`")
        for key in ("switching_probability", "difference_probability", "segment_probability",
                    "velocity_probability", "velocity_torso_cap", "velocity_spine_cap"):
            value = getattr(self.config, key)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"motion.{key}: expected a probability in [0, 1], got {value}")
        reference = self.config.velocity_reference
        if not 0.0 <= reference < np.inf:
            raise ValueError(f"motion.velocity_reference: expected a speed >= 0 in diffusion "
                             f"sds per frame (0 = a fixed share), got {reference}")
        self.apm = apm
        self.sigma = diffusion_sigma(self.config)
        self._velocity_parts = frozenset(self.config.velocity_partitions)

    @classmethod
    def from_config(cls, config: MotionConfig) -> MotionModel:
        """Load the model named by ``config.apm_path`` ('' = shipped; none if not use_apm)."""
        if not config.use_apm:
            return cls(None, config)
        apm = (load_default() if config.apm_path == ""
               else ActionPrimitiveModel.load(Path(config.apm_path).expanduser()))
        return cls(apm, config)

    def _history_ready(self, history: np.ndarray | None) -> bool:
        if self.apm is None or history is None:
            return False
        return np.shape(history)[-2] >= self.apm.length - 1 if np.ndim(history) >= 2 else False

    def angular_velocity(self, history: np.ndarray | None) -> np.ndarray | None:
        """Mean per-frame change of the angles over the last ``velocity_frames`` estimates.

        ``(24,)`` rad per frame for an ``(H, 24)`` history, ``(P, 24)`` for a per-particle
        ``(P, H, 24)`` one; 0 in the position columns; None with fewer than two estimates.
        """
        if history is None or np.ndim(history) not in (2, 3) or np.shape(history)[-2] < 2:
            return None
        h = np.asarray(history, dtype=float)
        k = min(int(self.config.velocity_frames), h.shape[-2] - 1)
        return np.where(_ANGLE, (h[..., -1, :] - h[..., -1 - k, :]) / k, 0.0)

    def velocity_caps(self, part: str) -> np.ndarray:
        """Highest velocity share per column of partition ``part`` ``(n_cols,)``.

        1 outside the torso; in the torso ``velocity_spine_cap`` on the spine lean and
        ``velocity_torso_cap`` on the rest (the heading).
        """
        cols = PARTITION_INDEX[part]
        if part != "torso":
            return np.ones(len(cols))
        return np.where(_SPINE[cols], self.config.velocity_spine_cap,
                        self.config.velocity_torso_cap)

    def velocity_share(self, velocity: np.ndarray, part: str) -> np.ndarray:
        """Probability per column that a diffused particle of ``part`` moves by ``velocity``.

        ``velocity``: :meth:`angular_velocity`, ``(24,)`` rad per frame (an ``(n_cols,)``
        share back, one per column of the partition) or ``(P, 24)`` (``(P, n_cols)``).
        ``velocity_probability`` itself when ``velocity_reference`` is 0, else that times
        ``min(1, max_c |v_c| / (r0 sigma_c))`` over the partition's columns ``c`` (a column
        without diffusion counts as fast once it moves at all); each column at most its
        :meth:`velocity_caps`.
        """
        p_max = self.config.velocity_probability
        r0 = self.config.velocity_reference
        caps = self.velocity_caps(part)
        if r0 == 0.0:
            return np.minimum(p_max, caps)
        cols = PARTITION_INDEX[part]
        speed = np.abs(np.asarray(velocity)[..., cols])
        scale = r0 * self.sigma[cols]
        ratio = np.divide(speed, scale, out=np.where(speed > 0, np.inf, 0.0), where=scale > 0)
        return np.minimum(p_max * np.minimum(1.0, ratio.max(axis=-1))[..., None], caps)

    def propagate(self, particles: np.ndarray, part: str | np.ndarray,
                  history: np.ndarray | None, rng: np.random.Generator,
                  diffusion_scale: float = 1.0) -> np.ndarray:
        """Move the ``part`` columns of ``particles (P, 24)``; returns a new array.

        ``part``: see the module docstring. ``history``: the tracker's estimates of the
        previous frames ``(H, 24)``, oldest first (the last ``D - 1`` are used), or None.
        ``diffusion_scale`` multiplies ``B``. Other columns are returned unchanged; the
        dtype (float32 or float64) is kept. Draws, in order: ``rng.random(P)`` (switch),
        ``rng.standard_normal((P, n_cols))`` (diffusion), ``rng.random(P)`` (angular
        velocity, only for a named partition of ``velocity_partitions`` with
        ``velocity_probability > 0`` and two estimates, whatever :meth:`velocity_share`
        gives), ``rng.random(P)`` (which BFV set,
        when there are alternatives), then the APM draws per BFV.
        """
        parts = check_params(particles, "particles")
        if parts.ndim != 2:
            raise ValueError(f"particles: expected (P, {N_PARAMS}), got {parts.shape}")
        cols, ap_cols, options = _plan(part)
        n = parts.shape[0]
        out = parts.copy()
        use_ap = rng.random(n) < self.config.switching_probability
        if not options or not self._history_ready(history):
            use_ap[:] = False
        noise = rng.standard_normal((n, len(cols)))
        step = diffusion_scale * self.sigma[cols] * noise
        velocity = self.angular_velocity(history) if isinstance(part, str) \
            and part in self._velocity_parts and self.config.velocity_probability > 0 else None
        if velocity is not None:
            draw = rng.random(n)[:, None]
            moving = ~use_ap[:, None] & (draw < self.velocity_share(velocity, part))
            np.add(step, np.broadcast_to(velocity, (n, N_PARAMS))[:, cols], out=step,
                   where=moving)
        diffuse = ~use_ap[:, None] | ~np.isin(cols, ap_cols)[None, :]
        out[:, cols] = parts[:, cols] + np.where(diffuse, step, 0.0).astype(parts.dtype)
        if len(options) > 1:
            choice = np.where(rng.random(n) < self.config.segment_probability, 1, 0)
        else:
            choice = np.zeros(n, dtype=int)
        if not use_ap.any():
            return out
        hist = np.asarray(history)
        for i, bfv_set in enumerate(options):
            rows = np.flatnonzero(use_ap & (choice == i))
            if rows.size == 0:
                continue
            sub_hist = hist[rows] if hist.ndim == 3 else hist
            for name in bfv_set:
                kind_cols = self.apm.kind(name).columns
                out[np.ix_(rows, kind_cols)] = self.apm.predict(
                    name, sub_hist, parts[rows], rng, heating=self.config.heating,
                    mode="mix", difference_probability=self.config.difference_probability)
        return out
