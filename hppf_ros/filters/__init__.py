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

"""Particle filters on one shared likelihood: the HPPF and the APF and SIR baselines.

They share :mod:`.protocols` (the likelihood, motion and filter interfaces and the result
types), :mod:`.counting` (the one place evaluations are counted), :mod:`.base` (the
near-the-mode estimate, the drift, the step with its refinement) and :mod:`.resampling`,
and differ only in their schedule of levels, layers and partitions. :func:`make_filter`
builds one by name.
"""

from __future__ import annotations

from hppf_ros.config import FilterConfig
from hppf_ros.filters.apf import APF, anneal_beta, survival_rate
from hppf_ros.filters.base import ParticleFilter, estimate_near_mode
from hppf_ros.filters.budget import ALGORITHMS, evaluations_per_frame, particles_for_budget
from hppf_ros.filters.counting import CountingLikelihood
from hppf_ros.filters.hppf import HPPF
from hppf_ros.filters.protocols import (
    Evaluations,
    Filter,
    FilterResult,
    Likelihood,
    Motion,
    Refined,
)
from hppf_ros.filters.sir import SIR
from hppf_ros.model.shape import BodyShape

_CLASSES: dict[str, type[ParticleFilter]] = {"hppf": HPPF, "apf": APF, "sir": SIR}
assert tuple(_CLASSES) == ALGORITHMS


def make_filter(algorithm: str, config: FilterConfig, likelihood: Likelihood, motion: Motion,
                shape: BodyShape, n_particles: int) -> ParticleFilter:
    """The filter named ``algorithm`` (``hppf``, ``apf`` or ``sir``)."""
    try:
        cls = _CLASSES[algorithm]
    except KeyError:
        raise ValueError(f"algorithm: expected one of {ALGORITHMS}, got {algorithm!r}") from None
    return cls(config, likelihood, motion, shape, n_particles)


__all__ = ["ALGORITHMS", "APF", "HPPF", "SIR", "CountingLikelihood", "Evaluations", "Filter",
           "FilterResult", "Likelihood", "Motion", "ParticleFilter", "Refined", "anneal_beta",
           "estimate_near_mode", "evaluations_per_frame", "make_filter", "particles_for_budget",
           "survival_rate"]
