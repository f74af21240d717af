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

"""The annealed particle filter baseline (Deutscher, Blake and Reid 2000; Deutscher and Reid 2005).

Per frame, ``L = filter.apf_layers`` layers m = 0 .. L-1 of: move, weigh with the
whole-body likelihood raised to an exponent beta_m, resample. Layer 0 moves the particles
with the tracker's motion model (the same ``MotionModel`` the HPPF uses, whole particle at
once: ``"all"``); layers m >= 1 only diffuse, with the motion model's diffusion
``B`` times ``apf_diffusion_decay ** m`` (the search narrows as the weighting sharpens).

beta_m is not a fixed schedule but chosen, per layer, by bisection so that the *survival
rate* ``alpha = ESS / P`` of the weights ``w_i = exp(beta_m log l_i)`` equals
``filter.apf_survival_target`` (Deutscher and Reid's particle survival diagnostic D; ESS
falls monotonically as beta grows, from P at beta = 0). If even ``apf_beta_max`` keeps
more survivors than the target, ``apf_beta_max`` is used.

Whole-body likelihood (the same functions the HPPF uses): ``pi(p) * prod_i lambda_i(p)
* G(p)``, the product of all ten part likelihoods (= the product of all six partition
likelihoods) and the global one, so the baseline sees everything the HPPF sees, only
without the partitioning. One layer with P particles costs 10 P part and P body
evaluations, exactly one HPPF frame with P particles.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.filters.base import FilterResult, ParticleFilter, StageTimer
from hppf_ros.filters.resampling import effective_sample_size, systematic
from hppf_ros.model.params import N_PARAMS

_ALL_COLUMNS = np.arange(N_PARAMS)
#: Bisection steps: beta in [0, beta_max] to better than beta_max / 2**40.
BISECTION_STEPS = 40


def survival_rate(log_l: np.ndarray, beta: float) -> float:
    """``ESS / P`` of the weights ``exp(beta * log_l)``."""
    lw = beta * (log_l - log_l.max())
    return effective_sample_size(np.exp(lw)) / log_l.size


def anneal_beta(log_l: np.ndarray, target: float, beta_max: float) -> float:
    """The exponent beta in ``[0, beta_max]`` whose survival rate is ``target`` (bisection)."""
    if not 0.0 < target <= 1.0:
        raise ValueError(f"filter.apf_survival_target: expected (0, 1], got {target}")
    log_l = np.asarray(log_l, dtype=float)
    if survival_rate(log_l, beta_max) >= target:
        return float(beta_max)
    lo, hi = 0.0, float(beta_max)
    for _ in range(BISECTION_STEPS):
        mid = 0.5 * (lo + hi)
        if survival_rate(log_l, mid) > target:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


class APF(ParticleFilter):
    """Annealed particle filter on the whole-body likelihood."""

    name = "apf"

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        if self.config.apf_layers < 1:
            raise ValueError(f"filter.apf_layers: need >= 1, got {self.config.apf_layers}")

    def _step(self, history: np.ndarray | None, rng: np.random.Generator) -> FilterResult:
        cfg = self.config
        timer = StageTimer()
        particles = self.particles
        betas, rates = [], []
        for m in range(cfg.apf_layers):
            with timer("motion"):
                if m == 0:
                    particles = self.motion.propagate(particles, "all", history, rng)
                else:
                    particles = self.motion.propagate(
                        particles, _ALL_COLUMNS, history, rng,
                        diffusion_scale=cfg.apf_diffusion_decay ** m)
            with timer("likelihood"):
                log_l = self.body_log_likelihood(particles)
            with timer("resampling"):
                beta = anneal_beta(log_l, cfg.apf_survival_target, cfg.apf_beta_max)
                log_w = beta * log_l
                betas.append(beta)
                rates.append(survival_rate(log_l, beta))
                if m < cfg.apf_layers - 1:
                    particles = particles[systematic(np.exp(log_w - log_w.max()), rng)]
        params, best, n_close = self.finish(particles, log_w, timer)
        with timer("resampling"):
            self.particles = particles[systematic(np.exp(log_w - log_w.max()), rng)]
        return FilterResult(params=params, best=best, n_close=n_close, timings_ms=timer.ms,
                            diagnostics={"beta": betas, "survival_rate": rates})
