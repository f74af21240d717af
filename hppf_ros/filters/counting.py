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

"""``CountingLikelihood``: the one place likelihood evaluations are counted.

Budgets compare the filters at equal numbers of likelihood evaluations, so the counts have
to be exactly what was asked of the likelihood. Counting by hand next to every call drifts
as schedules change (a new batched call, a skipped partition); counting in a wrapper that
every call goes through cannot. ``ParticleFilter`` wraps the likelihood it is given, the
filters call only the wrapper, and a step's evaluations are the wrapper's count after the
step minus its count before.

Only the three methods of the :class:`~hppf_ros.filters.protocols.Likelihood` interface
are forwarded, on purpose: anything else (``parts``, ``cue_terms``, ...) would be an
uncounted evaluation, so it fails loudly instead of passing through.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.filters.protocols import Evaluations, Likelihood
from hppf_ros.model.shape import PARTITION_PARTS


class CountingLikelihood:
    """A likelihood that counts what is asked of it, per particle.

    ``log_parts`` of ``P`` particles and ``n`` parts adds ``P n`` part evaluations;
    ``log_partition`` adds ``P`` x the partition's parts; ``log_global`` adds ``P`` body
    evaluations. :attr:`evaluations` is the running total since construction (frozen
    values: take one before and subtract, see ``ParticleFilter.step``). The values are the
    inner likelihood's, as float arrays.
    """

    def __init__(self, inner: Likelihood) -> None:
        self.inner = inner
        self.evaluations = Evaluations()

    def log_parts(self, particles: np.ndarray, parts: object) -> np.ndarray:
        """``log lambda_i (P, n)`` of the inner likelihood; counts ``P n`` part evaluations."""
        out = np.asarray(self.inner.log_parts(particles, parts), dtype=float)
        self.evaluations += Evaluations(part=out.shape[0] * out.shape[1])
        return out

    def log_partition(self, particles: np.ndarray, partition: str) -> np.ndarray:
        """``log lambda_x (P,)``; counts ``P`` x the partition's part evaluations."""
        out = np.asarray(self.inner.log_partition(particles, partition), dtype=float)
        self.evaluations += Evaluations(part=out.shape[0] * len(PARTITION_PARTS[partition]))
        return out

    def log_global(self, particles: np.ndarray) -> np.ndarray:
        """``log G (P,)``; counts ``P`` body evaluations."""
        out = np.asarray(self.inner.log_global(particles), dtype=float)
        self.evaluations += Evaluations(body=out.shape[0])
        return out
