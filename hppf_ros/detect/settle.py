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


"""Settling: the tracker's own search on the detection frame set, before colour is referenced.

Why: a detected start stays in the basin its first pose put it in, because the tracker
takes its reference colours *at that pose*. At the detection frame set the colour-free
terms (silhouette, edges, global) score a pose fitted to the true joints above the
detected pose on every start measured, but once the part colours are referenced at the
detected pose every part's colour cue prefers the detected pose by tens of nats, so the
filter never leaves it (docs/detection-bench.md, "Why a detected start keeps its
basin"). The gap before the references are taken is one of search, which the detector's
coordinate search leaves open (it moves one parameter at a time and stops 57-87 mm off).

So before the tracker starts, the particle filter searches from the detected pose with
the detector's colour-free likelihood on the same frame set: ``steps`` steps of the
configured filter (the HPPF's hierarchical partitioned search and its refinement),
plain diffusion only (the subject does not move between steps on one frame set: no
action-primitive prediction, no velocity), widened ``widen`` times at the first step and
annealed geometrically to the motion model's own diffusion at the last. The best
whole-body score among the detected pose and the steps' estimates is the start: settling
never scores below the detection. The tracker then takes its colour references there.
Deterministic for a seed: every draw comes from the ``rng`` passed in.

Off by default (``SettleSettings.steps = 0``): on the benchmark's starts the settled poses
score up to 21 nats above the detection but are not reliably nearer the truth (one frame
set's colour-free score is as high at some poses 60-110 mm off as at the truth's own
optimum), and the tracks were no better while two of 27 starts lost their lock
(docs/detection-bench.md).
"""

from __future__ import annotations

import dataclasses
import time

import numpy as np

from hppf_ros.config import TrackerConfig
from hppf_ros.filters import make_filter
from hppf_ros.filters.protocols import Likelihood, Motion
from hppf_ros.filters.refine import whole_body
from hppf_ros.model.shape import BodyShape


@dataclasses.dataclass(frozen=True)
class SettleSettings:
    """How long a detected start settles (defaults measured in ``docs/detection-bench.md``).

    ``steps``: filter steps on the detection frame set (0: off, the start is the detected
    pose); ``widen``: the first step's diffusion as a multiple of the motion model's, the
    later ones annealed geometrically down to 1; ``particles``: the settling filter's
    particles (0: the tracker's ``particles``).
    """

    steps: int = 0
    widen: float = 2.0
    particles: int = 0

    def __post_init__(self) -> None:
        if not isinstance(self.steps, int) or self.steps < 0:
            raise ValueError(f"settle.steps: expected an integer >= 0, got {self.steps!r}")
        if not 1.0 <= float(self.widen) <= 10.0:
            raise ValueError(f"settle.widen: expected 1 <= widen <= 10, got {self.widen!r}")
        if not isinstance(self.particles, int) or self.particles == 1 or self.particles < 0:
            raise ValueError(f"settle.particles: expected 0 (the tracker's) or an integer "
                             f">= 2, got {self.particles!r}")

    def scales(self) -> np.ndarray:
        """``(steps,)`` diffusion multipliers: ``widen`` down to 1, geometrically."""
        return float(self.widen) ** np.linspace(1.0, 0.0, self.steps)


@dataclasses.dataclass(frozen=True)
class Settled:
    """The outcome: the start ``params (24,)``, its whole-body score and the detection's.

    ``log_likelihood`` / ``start_log_likelihood`` (nats, the colour-free whole-body score);
    ``chosen``: the step whose estimate was kept (0: the detected pose); ``seconds``:
    wall time of the settling.
    """

    params: np.ndarray
    log_likelihood: float
    start_log_likelihood: float
    chosen: int
    seconds: float


class _Widened:
    """A motion model whose diffusion is ``scale`` times wider (the settling's annealing)."""

    def __init__(self, motion: Motion, scale: float) -> None:
        self.motion = motion
        self.scale = float(scale)

    def propagate(self, particles: np.ndarray, part: str | np.ndarray,
                  history: np.ndarray | None, rng: np.random.Generator,
                  diffusion_scale: float = 1.0) -> np.ndarray:
        return self.motion.propagate(particles, part, history, rng,
                                     diffusion_scale * self.scale)


def settle(params: np.ndarray, shape: BodyShape, likelihood: Likelihood, motion: Motion,
           config: TrackerConfig, settings: SettleSettings,
           rng: np.random.Generator) -> Settled:
    """The start pose after ``settings.steps`` filter steps from ``params`` (module docstring).

    ``likelihood``: colour-free, its observations the detection frame set's
    (``Detector.likelihood``); ``motion``: the tracker's motion model (stepped without a
    history, so it only diffuses); ``config``: the tracker's (algorithm, filter, particles).
    """
    start = time.perf_counter()
    x0 = np.asarray(params, dtype=float).copy()
    first = float(whole_body(likelihood, x0[None])[0][0])
    if settings.steps == 0:
        return Settled(x0, first, first, 0, time.perf_counter() - start)
    n = settings.particles or config.particles
    filt = make_filter(config.algorithm, config.filter, likelihood, motion, shape, n)
    filt.initialise(x0)
    estimates = []
    for scale in settings.scales():
        filt.motion = _Widened(motion, scale)
        estimates.append(filt.step(None, rng).params)
    scores = whole_body(likelihood, np.stack([x0, *estimates]))[0]
    best = int(np.argmax(scores))
    chosen = x0 if best == 0 else estimates[best - 1]
    return Settled(np.asarray(chosen, float).copy(), float(scores[best]), first, best,
                   time.perf_counter() - start)
