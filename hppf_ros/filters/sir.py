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

"""The plain SIR particle filter baseline: move, weigh, resample (Gordon et al. 1993).

One step per frame: the whole particle is moved by the tracker's motion model (``"all"``:
the torso diffused, the 18 joint angles by the whole-body BFV's action primitives or
diffusion), weighed with the whole-body likelihood the APF uses (``pi(p) prod_i lambda_i
G``, see :mod:`hppf_ros.filters.apf`) and resampled systematically. The estimate is the
same near-the-mode mean as the other filters'. Cost: 10 P part and P body evaluations.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.filters.base import FilterResult, ParticleFilter, StageTimer
from hppf_ros.filters.resampling import systematic


class SIR(ParticleFilter):
    """Sampling importance resampling on the whole-body likelihood."""

    name = "sir"

    def _step(self, history: np.ndarray | None, rng: np.random.Generator) -> FilterResult:
        timer = StageTimer()
        with timer("motion"):
            particles = self.motion.propagate(self.particles, "all", history, rng)
        with timer("likelihood"):
            log_w = self.body_log_likelihood(particles)
        params, best, n_close = self.finish(particles, log_w, timer)
        with timer("resampling"):
            self.particles = particles[systematic(np.exp(log_w - log_w.max()), rng)]
        return FilterResult(params=params, best=best, n_close=n_close, timings_ms=timer.ms)
