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

"""The Hierarchical Partitioned Particle Filter (hppf.md section 4; Husz et al. 2007, sec. 2).

Per frame, for each level of the parameter table (1: torso/global, 2: arms and head, 3:
legs), in order:

1. motion update of each of the level's partitions (``MotionModel.propagate``);
2. weights per partition x: ``pi(p_x) * lambda_x(I | p_x)``, all partitions of a level
   weighed on the same (moved) particles, "independently and in parallel";
3. per-partition resampling: partition x's columns are copied from the particles its own
   weights pick (``truncated_systematic``: only the best ``survival`` = 80 % may survive),
   independently of the other partitions, which mixes a good left arm of one particle
   with a good right arm of another (the paper's crossover).

The last partition of levels 2 and 3 (head, right leg: the last one listed in the table)
also "contains higher level parameters, slightly tuned to the lower level body parts": the
level-1 columns are diffused a little (``nudge_scale`` x their motion diffusion). The
project reads "higher level" as the level-1 (global) parameters for both levels: the legs
and the head hang from the pelvis and the torso and can judge them; the legs cannot see
the arms, so nudging the arms by the legs' weights would only add noise. With
``filter.nudge_by = "last"`` the nudged columns are weighed and resampled with the last
partition only; with ``"level"`` (the default) every partition of the level is weighed on
the nudged particles and the level-1 columns are resampled by the product of all of the
level's weights, which costs nothing more: one leg (or the small head) says little about
the pelvis position and the heading, both legs (both arms and the head) much more.

Level 1's evidence. The torso's own likelihood barely changes when the body moves 10 cm
(its large frustum stays on the silhouette) and not at all with the heading; the paper's
level 1 works because its torso edges constrain the root. Here level 1 also weighs the
parts of ``filter.level1_parts`` (default: the thighs, which hang from the pelvis) at the
values the particles carry from the last frame (P part evaluations each), and then
resamples whole particles, because the weights judged those carried limbs too. Not the
head by default: the HumanEva head joint the model's head was built to reach sits above a
real head top (humaneva.md), so a head scored at level 1 pulls the body down.

Then the global evaluation weighs whole particles with ``pi(p) G(I | p)`` (optionally
times the partition likelihoods each particle carried through its levels: with
``filter.global_weight = "global_parts"``; the paper notes G alone "has adverse effects"
because it rewards covering the silhouette, not fitting it), the estimate is the mean of
the particles near the mode (:func:`~hppf_ros.filters.base.estimate_near_mode`), and the
cloud is resampled (best 80 %) for the next frame. The default is the paper's G alone:
the levels have already selected by the partition likelihoods, and weighing by them a
second time makes the global weights so peaked that one particle takes the whole cloud
and the estimate averages nothing.

What each of these choices was measured against, with which runs: ``docs/filters.md``.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.filters.base import FilterResult, ParticleFilter, StageTimer, resample_columns
from hppf_ros.filters.resampling import truncated_systematic
from hppf_ros.model.params import (
    LEVEL_INDEX,
    LEVEL_PARTITIONS,
    LEVELS,
    PARTITION_INDEX,
    PARTITIONS,
    log_prior,
    partition_prior,
)
from hppf_ros.model.shape import PART_NAMES, PARTITION_PARTS

#: Number of body parts in each partition.
PARTS_IN_PARTITION: dict[str, int] = {x: len(ids) for x, ids in PARTITION_PARTS.items()}

GLOBAL_WEIGHTS = ("global", "global_parts")
NUDGE_BY = ("last", "level")
_PARTITION_POS: dict[str, int] = {x: i for i, x in enumerate(PARTITIONS)}
_LEVEL1 = LEVEL_PARTITIONS[LEVELS[0]][0]
_TORSO = _PARTITION_POS[_LEVEL1]
_LEVEL1_PART = "torso"


def nudged_columns(level: int) -> np.ndarray:
    """The higher-level columns the last partition of ``level`` also moves (see module doc)."""
    return LEVEL_INDEX[LEVELS[0]] if level != LEVELS[0] else np.empty(0, dtype=np.intp)


class HPPF(ParticleFilter):
    """Hierarchical partitioned particle filter over the parameter table's levels."""

    name = "hppf"

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if self.config.global_weight not in GLOBAL_WEIGHTS:
            raise ValueError(f"filter.global_weight: expected one of {GLOBAL_WEIGHTS}, "
                             f"got {self.config.global_weight!r}")
        if self.config.nudge_by not in NUDGE_BY:
            raise ValueError(f"filter.nudge_by: expected one of {NUDGE_BY}, "
                             f"got {self.config.nudge_by!r}")
        unknown = [p for p in self.config.level1_parts
                   if p not in PART_NAMES or p == _LEVEL1_PART]
        if unknown or len(set(self.config.level1_parts)) != len(self.config.level1_parts):
            raise ValueError(f"filter.level1_parts: expected distinct part names other than "
                             f"{_LEVEL1_PART!r} from {PART_NAMES}, got "
                             f"{list(self.config.level1_parts)}")
        #: Per partition, the indices its last resampling drew and the log weights it drew
        #: them by (diagnostics; the tests check the 80 % rule on them).
        self.last_indices: dict[str, np.ndarray] = {}
        self.last_log_weights: dict[str, np.ndarray] = {}

    def weigh_partition(self, particles: np.ndarray, partition: str,
                        extra_columns: np.ndarray, log_lik: np.ndarray | None = None
                        ) -> tuple[np.ndarray, np.ndarray]:
        """``(log weight, log lambda_x)`` of one partition: prior(columns) x evidence.

        The evidence is lambda_x, times at level 1 the ``filter.level1_parts`` and (with
        ``filter.level1_global``) G; the second value is lambda_x alone, what the
        partition carries to the global evaluation (the extra parts are weighed again at
        their own levels). ``log_lik``: lambda_x of ``particles`` if already evaluated
        with the level's other partitions (:meth:`level_partitions`).
        """
        extra_parts = list(self.config.level1_parts) if partition == _LEVEL1 else []
        if extra_parts:
            ids = np.array([PART_NAMES.index(p) for p in (_LEVEL1_PART, *extra_parts)])
            per_part = self.likelihood.log_parts(particles, ids)
            log_lik, evidence = per_part[:, 0], per_part.sum(axis=1)
        else:
            if log_lik is None:
                log_lik = self.likelihood.log_partition(particles, partition)
            evidence = log_lik
        if partition == _LEVEL1 and self.config.level1_global:
            evidence = evidence + self.likelihood.log_global(particles)
        log_pr = np.log(np.maximum(partition_prior(particles, partition), 1e-300))
        if extra_columns.size:
            log_pr = log_pr + log_prior(particles, extra_columns)
        return log_pr + evidence, log_lik

    def level_partitions(self, particles: np.ndarray, partitions: tuple[str, ...]
                         ) -> dict[str, np.ndarray]:
        """``log lambda_x (P,)`` of several partitions weighed on the same particles.

        One batched call for all their parts instead of one per partition (the same
        numbers: a part's likelihood does not depend on which others are asked for; the
        call's fixed cost is paid once).
        """
        ids = np.concatenate([PARTITION_PARTS[x] for x in partitions])
        per_part = self.likelihood.log_parts(particles, ids)
        out, start = {}, 0
        for x in partitions:
            n = PARTS_IN_PARTITION[x]
            out[x] = per_part[:, start:start + n].sum(axis=1)
            start += n
        return out

    def run_level(self, particles: np.ndarray, level: int, history: np.ndarray | None,
                  rng: np.random.Generator, carried: np.ndarray, timer: StageTimer
                  ) -> np.ndarray:
        """Motion, weights and per-partition resampling of one level; returns new particles.

        ``carried (P, 6)`` (updated in place) holds each particle's latest log partition
        likelihood per partition (``PARTITIONS`` order); an entry travels with its
        partition's columns when they are resampled, so the global evaluation can use the
        partition likelihoods without evaluating them again.
        """
        parts = LEVEL_PARTITIONS[level]
        extra = nudged_columns(level) if self.config.nudge_scale > 0 else np.empty(0, np.intp)
        with timer("motion"):
            moved = particles
            for x in parts:
                moved = self.motion.propagate(moved, x, history, rng)
            nudged = moved
            if extra.size:
                nudged = self.motion.propagate(moved, extra, history, rng,
                                               diffusion_scale=self.config.nudge_scale)
        by_level = self.config.nudge_by == "level" and extra.size > 0
        plan = []
        with timer("likelihood"):
            known = self.level_partitions(nudged, parts) if by_level else {}
            for i, x in enumerate(parts):
                last = i == len(parts) - 1
                src = nudged if last or by_level else moved
                extra_cols = extra if last and not by_level else np.empty(0, dtype=np.intp)
                plan.append((x, src, extra_cols,
                             *self.weigh_partition(src, x, extra_cols, known.get(x))))
        if by_level:
            with timer("resampling"):
                log_w = sum(entry[3] for entry in plan) + log_prior(nudged, extra)
                idx = truncated_systematic(np.exp(log_w - log_w.max()), rng,
                                           self.config.survival)
                nudged_cols = nudged[np.ix_(idx, extra)]
                carried[:, _TORSO] = carried[idx, _TORSO]
        with timer("resampling"):
            out = moved.copy()
            for x, src, extra_cols, log_w, log_lik in plan:
                idx = truncated_systematic(np.exp(log_w - log_w.max()), rng,
                                           self.config.survival)
                self.last_indices[x] = idx
                self.last_log_weights[x] = log_w
                if x == _LEVEL1 and self.config.level1_parts:
                    # the weights judged the carried limbs too: keep particles whole
                    out = src[idx].copy()
                    carried[:] = carried[idx]
                else:
                    resample_columns(out, src, np.concatenate([PARTITION_INDEX[x], extra_cols]),
                                     idx)
                if extra_cols.size:
                    carried[:, _TORSO] = carried[idx, _TORSO]
                carried[:, _PARTITION_POS[x]] = log_lik[idx]
            if by_level:
                out[:, extra] = nudged_cols
        return out

    def _step(self, history: np.ndarray | None, rng: np.random.Generator) -> FilterResult:
        timer = StageTimer()
        particles = self.particles
        carried = np.zeros((particles.shape[0], len(PARTITIONS)))
        for level in LEVELS:
            particles = self.run_level(particles, level, history, rng, carried, timer)
        with timer("likelihood"):
            log_w = self.likelihood.log_global(particles) + log_prior(particles)
            if self.config.global_weight == "global_parts":
                log_w = log_w + carried.sum(axis=1)
        params, best, n_close = self.finish(particles, log_w, timer)
        with timer("resampling"):
            idx = truncated_systematic(np.exp(log_w - log_w.max()), rng, self.config.survival)
            self.particles = particles[idx]
        return FilterResult(params=params, best=best, n_close=n_close, timings_ms=timer.ms)
