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

"""Refinement of the estimate: a batched coordinate search on the whole-body likelihood.

Why. The HPPF decides the global parameters (pelvis position, heading) at level 1, from the
torso and the thighs the particles carry from the last frame, and only nudges them at the
lower levels. The torso's own likelihood barely changes when the body moves a few cm (its
large frustum stays on the silhouette), while the whole body with its limbs where the
filter has just put them pins the pelvis much more tightly. The filter's estimate scores
below the likelihood optimum next to the truth (a search shortfall, not a likelihood one),
most of all in the pelvis position and the legs.

So after the filter's step the estimate is refined: a few rounds of a coordinate search
over ``filter.refine_columns`` (default the pelvis position, the heading and the hips' and
knees' flexion) scored by the whole-body likelihood, every column's candidates of a round
in one batched call (:func:`refine`). The particles' refined columns then move by
``refine_feedback`` of the change, so the next frame starts from the better pose; the
motion model's history keeps the filter's own estimate (``FilterResult.filtered``).

Cost: ``rounds x (1 + columns x nonzero steps)`` whole-body evaluations (10 part and 1 body
evaluation each) in ``rounds`` calls, the same for every filter (:func:`refine_evaluations`).
A call's cost is mostly fixed for a few dozen poses, which is why the columns are searched
together rather than one after the other; the scores of the chosen pose give the tracker's
confidences for free.

The measurements behind the defaults (accuracy with and without, the variants tried, the
cost per frame): ``docs/filters.md``.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.config import FilterConfig
from hppf_ros.filters.protocols import ALL_PARTS, Evaluations, Likelihood, Refined
from hppf_ros.model.params import PARAMS, index_of, log_prior
from hppf_ros.model.shape import N_PARTS


def refine_columns(config: FilterConfig) -> np.ndarray:
    """Parameter indices ``filter.refine_columns`` names (clear error for unknown names)."""
    try:
        return index_of(*config.refine_columns) if config.refine_columns else np.empty(0, int)
    except KeyError as exc:
        raise ValueError(f"filter.refine_columns: {exc.args[0]}") from None


def check_refine(config: FilterConfig) -> np.ndarray:
    """The refined columns; ``ValueError`` naming the ``filter.refine_*`` key out of range."""
    columns = refine_columns(config)
    if config.refine_rounds < 0:
        raise ValueError(f"filter.refine_rounds: need >= 0, got {config.refine_rounds}")
    if config.refine_steps < 2:
        raise ValueError(f"filter.refine_steps: need >= 2, got {config.refine_steps}")
    if not 0 < config.refine_shrink <= 1:
        raise ValueError(f"filter.refine_shrink: need 0 < shrink <= 1, got {config.refine_shrink}")
    if not 0 <= config.refine_feedback <= 1:
        raise ValueError(f"filter.refine_feedback: need 0 <= feedback <= 1, got "
                         f"{config.refine_feedback}")
    if config.refine_position_m <= 0 or config.refine_angle_rad <= 0:
        raise ValueError("filter.refine_position_m and filter.refine_angle_rad: need > 0, got "
                         f"{config.refine_position_m} and {config.refine_angle_rad}")
    return columns


def whole_body(likelihood: Likelihood, particles: np.ndarray
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Whole-body ``(score (P,), log lambda_i (P, 10), log G (P,))`` of each particle.

    ``score = log pi(p) + sum_i log lambda_i(p) + log G(p)``: every part and G, the
    APF's and SIR's weight (``ParticleFilter.body_log_likelihood``).
    """
    parts = np.asarray(likelihood.log_parts(particles, ALL_PARTS), float)
    glob = np.asarray(likelihood.log_global(particles), float)
    return parts.sum(axis=1) + glob + log_prior(particles), parts, glob


def refine_evaluations(config: FilterConfig) -> Evaluations:
    """What :func:`refine` spends per frame: ``rounds x (1 + columns x nonzero steps)`` poses.

    The same for every filter, so budgets compare the filters' own schedules
    (:mod:`hppf_ros.filters.budget`) and the refinement adds the same count to each.
    """
    columns = refine_columns(config)
    if columns.size == 0:
        return Evaluations()
    nonzero = int(np.count_nonzero(np.linspace(-1.0, 1.0, int(config.refine_steps))))
    poses = int(config.refine_rounds) * (1 + columns.size * nonzero)
    return Evaluations(part=poses * N_PARTS, body=poses)


def candidates_around(x: np.ndarray, columns: np.ndarray, unit: np.ndarray,
                      spans: np.ndarray) -> np.ndarray:
    """``x`` first, then ``x`` with one column offset by each nonzero ``unit * span``.

    ``(1 + len(columns) * k, 24)`` with ``k`` the nonzero entries of ``unit``; column ``c``'s
    candidates are rows ``1 + i k ... 1 + (i + 1) k`` for its position ``i``.
    """
    steps = unit[unit != 0]
    out = np.repeat(x[None], 1 + columns.size * steps.size, axis=0)
    rows = 1 + np.arange(columns.size * steps.size)
    out[rows, np.repeat(columns, steps.size)] += np.tile(steps, columns.size) * np.repeat(
        spans, steps.size)
    return out


def refine(params: np.ndarray, likelihood: Likelihood, config: FilterConfig,
           columns: np.ndarray | None = None) -> Refined:
    """``params (24,)`` after the batched coordinate search of the module docstring.

    Each round scores, in one batched call, the current pose and the pose with one of
    ``filter.refine_columns`` offset by each of ``refine_steps - 1`` values evenly spaced
    over ``+-refine_position_m`` (metres) or ``+-refine_angle_rad`` (radians), 0 left out;
    every column then takes its best offset if it beats the current pose (all columns at
    once: one call per round instead of one per column, which is what makes the search
    affordable: a call's cost is mostly fixed for a few dozen poses), and the spans shrink by
    ``refine_shrink``. The result is the best pose scored in any round (the combined step
    of the last round is left unscored and not taken), so the score never decreases.
    ``columns``: ``refine_columns(config)``, if already known. The filters pass their
    :class:`~hppf_ros.filters.counting.CountingLikelihood`, which counts the evaluations.
    """
    columns = refine_columns(config) if columns is None else columns
    x = np.asarray(params, dtype=float).copy()
    if columns.size == 0 or config.refine_rounds == 0:
        return Refined(x)
    unit = np.linspace(-1.0, 1.0, int(config.refine_steps))
    k = int(np.count_nonzero(unit))
    spans = np.array([config.refine_position_m if PARAMS[c].unit == "m"
                      else config.refine_angle_rad for c in columns])
    best, best_score = Refined(x), -np.inf
    for _ in range(int(config.refine_rounds)):
        cands = candidates_around(x, columns, unit, spans)
        score, parts, glob = whole_body(likelihood, cands)
        top = int(np.argmax(score))
        if score[top] > best_score:
            best = Refined(cands[top].copy(), parts[top].copy(), float(glob[top]))
            best_score = float(score[top])
        per_column = score[1:].reshape(columns.size, k)
        pick = np.argmax(per_column, axis=1)
        gain = per_column[np.arange(columns.size), pick] > score[0]
        step = np.zeros_like(x)
        step[columns[gain]] = unit[unit != 0][pick[gain]] * spans[gain]
        x = x + step
        spans = spans * config.refine_shrink
    return best
