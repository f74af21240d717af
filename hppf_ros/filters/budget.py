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

"""Likelihood budgets: what a filter spends per frame, and particles for a given spend.

Comparisons between filters are fair only at an equal number of likelihood evaluations
(the likelihood is where the time goes). Per frame with P particles (see the filters):

* HPPF: every part once at its level + the global evaluation: ``10 P`` part, ``P`` body,
  plus ``P`` part evaluations per part of ``filter.level1_parts`` (weighed again at level 1);
* APF with L layers: the whole-body likelihood each layer: ``10 P L`` part, ``P L`` body;
* SIR: the whole-body likelihood once: ``10 P`` part, ``P`` body.

Every filter's estimate is then refined (:mod:`hppf_ros.filters.refine`), which adds the
same fixed count to each (``refine_evaluations``; 340 part and 34 body evaluations with the
default settings), so budgets are set on the schedules above. Without refinement the
tracker's estimate adds ``10`` part and ``1`` body evaluations (its confidences; with it,
they come from the refinement's own scores).
"""

from __future__ import annotations

from hppf_ros.config import FilterConfig
from hppf_ros.filters.protocols import Evaluations
from hppf_ros.model.shape import N_PARTS

ALGORITHMS: tuple[str, ...] = ("hppf", "apf", "sir")


def _rounds(algorithm: str, layers: int) -> int:
    if algorithm not in ALGORITHMS:
        raise ValueError(f"algorithm: expected one of {ALGORITHMS}, got {algorithm!r}")
    if layers < 1:
        raise ValueError(f"layers: need >= 1, got {layers}")
    return layers if algorithm == "apf" else 1


def evaluations_per_frame(algorithm: str, particles: int, layers: int = 5,
                          level1_parts: int | None = None) -> Evaluations:
    """Likelihood evaluations one filter step spends.

    ``layers`` only matters for the APF, ``level1_parts`` (the number of
    ``filter.level1_parts``; None = the default configuration's) only for the HPPF.
    """
    if level1_parts is None:
        level1_parts = len(FilterConfig().level1_parts)
    n = particles * _rounds(algorithm, layers)
    extra = particles * level1_parts if algorithm == "hppf" else 0
    return Evaluations(part=N_PARTS * n + extra, body=n)


def particles_for_budget(algorithm: str, budget: Evaluations | int, layers: int = 5) -> int:
    """Most particles whose per-frame spend does not exceed ``budget`` (at least 2).

    ``budget`` is an :class:`Evaluations` (both counts must fit) or a part-evaluation count.
    E.g. the HPPF at 200 particles with the default two level-1 parts spends 2400 part
    and 200 body evaluations; the APF with 5 layers fits 40 particles into that (its
    5 body evaluations per particle are the binding count).
    """
    if isinstance(budget, int):
        budget = Evaluations(part=budget, body=budget // N_PARTS)
    per_particle = evaluations_per_frame(algorithm, 1, layers)
    n = min(budget.part // per_particle.part, budget.body // per_particle.body)
    return max(2, int(n))
