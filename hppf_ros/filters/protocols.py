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

"""The interfaces the filters are written against and the results they hand back.

A module of its own, importing nothing of :mod:`hppf_ros.filters`, so that the shared
pieces (:mod:`.base`, :mod:`.refine`, :mod:`.budget`, :mod:`.counting`), the filters and the
tracker can all use these types without importing one another in a circle.

Evaluation accounting (:class:`Evaluations`): ``part`` counts (particle, body part)
likelihood values asked for, ``body`` counts whole-particle global-likelihood values. The
counting itself is done in one place, :class:`~hppf_ros.filters.counting.CountingLikelihood`,
around the likelihood a filter is given; the per-frame formulas the budgets compare the
filters by are in :mod:`hppf_ros.filters.budget`.
"""

from __future__ import annotations

import dataclasses
from typing import Protocol

import numpy as np

from hppf_ros.model.shape import N_PARTS

#: Every body part's id, in ``PART_NAMES`` order: ``log_parts(particles, ALL_PARTS)``.
ALL_PARTS: np.ndarray = np.arange(N_PARTS)
ALL_PARTS.setflags(write=False)

#: Stages timed by the filters (the tracker adds ``observation`` and ``total``).
FILTER_STAGES: tuple[str, ...] = ("motion", "likelihood", "resampling", "estimate")


class Likelihood(Protocol):
    """The batched log likelihoods every filter weighs particles with (hppf.md section 5).

    Implemented by ``hppf_ros.likelihood.BodyLikelihood``; logs because products over
    parts and cameras leave float range.
    """

    def log_partition(self, particles: np.ndarray, partition: str) -> np.ndarray:
        """``log lambda_x`` of one partition ``(P, 24) -> (P,)``."""

    def log_parts(self, particles: np.ndarray, parts: object) -> np.ndarray:
        """``log lambda_i`` per part ``(P, 24) -> (P, n)`` (sum over cameras)."""

    def log_global(self, particles: np.ndarray) -> np.ndarray:
        """``log G`` ``(P, 24) -> (P,)``."""


class Motion(Protocol):
    """The motion update (``hppf_ros.motion.MotionModel``)."""

    def propagate(self, particles: np.ndarray, part: str | np.ndarray,
                  history: np.ndarray | None, rng: np.random.Generator,
                  diffusion_scale: float = 1.0) -> np.ndarray:
        """Move the ``part`` columns; returns a new ``(P, 24)`` array."""


@dataclasses.dataclass(frozen=True)
class Evaluations:
    """Likelihood evaluations spent: (particle, part) values and whole-particle global values.

    Frozen: a count handed out in a :class:`FilterResult` cannot change afterwards.
    """

    part: int = 0
    body: int = 0

    def __add__(self, other: Evaluations) -> Evaluations:
        return Evaluations(self.part + other.part, self.body + other.body)

    def __sub__(self, other: Evaluations) -> Evaluations:
        return Evaluations(self.part - other.part, self.body - other.body)

    def as_dict(self) -> dict[str, int]:
        """``{"part": ..., "body": ...}`` for reports."""
        return {"part": int(self.part), "body": int(self.body)}


@dataclasses.dataclass(frozen=True)
class Refined:
    """A refined pose and its likelihood terms (so nobody evaluates it again).

    ``params (24,)``; ``log_parts (10,)`` each part's ``log lambda_i`` over all cameras;
    ``log_global`` ``log G``. The terms are None when nothing was evaluated (refinement
    off).
    """

    params: np.ndarray
    log_parts: np.ndarray | None = None
    log_global: float | None = None


@dataclasses.dataclass
class FilterResult:
    """What one filter step produced.

    ``params (24,)`` the estimate; ``best (24,)`` the mode (best particle of the final
    weighting); ``n_close`` how many particles the estimate averaged; ``timings_ms`` per
    :data:`FILTER_STAGES`; ``evaluations`` the likelihood evaluations of the whole step,
    refinement included (filled in by ``ParticleFilter.step`` from its counting
    likelihood, so a filter's own schedule never counts); ``diagnostics`` filter-specific
    numbers (e.g. the APF's betas); ``filtered (24,)`` the filter's own estimate before
    :mod:`~hppf_ros.filters.refine` (what the motion model's history is built from; equal
    to ``params`` without refinement); ``refined`` the refinement's result with the
    likelihood terms of ``params`` when it evaluated them.
    """

    params: np.ndarray
    best: np.ndarray
    n_close: int
    timings_ms: dict[str, float]
    evaluations: Evaluations = dataclasses.field(default_factory=Evaluations)
    diagnostics: dict[str, list[float]] = dataclasses.field(default_factory=dict)
    filtered: np.ndarray | None = None
    refined: Refined | None = None


class Filter(Protocol):
    """What the tracker and the benchmarks need of a filter (``ParticleFilter`` has it).

    ``total`` is the evaluations of every step so far; ``particles`` the ``(P, 24)``
    cloud, None before :meth:`initialise`.
    """

    name: str
    n_particles: int
    particles: np.ndarray | None
    total: Evaluations

    def initialise(self, params: np.ndarray) -> None:
        """Every particle at ``params (24,)``."""

    def step(self, history: np.ndarray | None, rng: np.random.Generator) -> FilterResult:
        """One frame on the likelihood's current observations."""
