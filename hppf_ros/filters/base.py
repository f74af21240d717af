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

"""What every filter shares: the counted likelihood, the estimate, the drift, a step.

The three filters (HPPF, APF, SIR) differ only in their *schedule*: which columns are moved,
which likelihood is asked for which particles, and how often the cloud is resampled. Every
number they compute comes from the same places: one likelihood object
(:class:`~hppf_ros.filters.protocols.Likelihood`, implemented by
``hppf_ros.likelihood.BodyLikelihood``, counted by
:class:`~hppf_ros.filters.counting.CountingLikelihood`), one motion model
(``hppf_ros.motion.MotionModel``), the resamplers of :mod:`hppf_ros.filters.resampling`,
the prior of the parameter table and the estimate of this module
(:func:`estimate_near_mode`). That is the ``particles`` library habit: the model is
separate from the algorithm.

Weights are handled as logs (``log prior + log likelihood``) and exponentiated only after
subtracting their maximum, because a product of 10 parts x 4 cameras of ``exp(-x / s)``
terms easily leaves float range.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterator
from contextlib import AbstractContextManager, contextmanager

import numpy as np

from hppf_ros.config import FilterConfig
from hppf_ros.filters.counting import CountingLikelihood
from hppf_ros.filters.protocols import (
    ALL_PARTS,
    FILTER_STAGES,
    Evaluations,
    FilterResult,
    Likelihood,
    Motion,
)
from hppf_ros.filters.refine import check_refine, refine, whole_body
from hppf_ros.model.kinematics import joint_positions
from hppf_ros.model.params import ANGLE_INDEX, N_PARAMS, check_params, index_of
from hppf_ros.model.shape import BodyShape

# ALL_PARTS, FILTER_STAGES, Evaluations and FilterResult are re-exported for the tracker.
__all__ = ["ALL_PARTS", "FILTER_STAGES", "Evaluations", "FilterResult", "Likelihood",
           "Motion", "ParticleFilter", "StageTimer", "drift", "estimate_near_mode",
           "joint_distance", "resample_columns", "weights_from_log", "wrap_pi"]


@contextmanager
def _timed(ms: dict[str, float], stage: str) -> Iterator[None]:
    """Adds the block's wall time (ms) to ``ms[stage]``."""
    start = time.perf_counter()
    try:
        yield
    finally:
        ms[stage] = ms.get(stage, 0.0) + (time.perf_counter() - start) * 1e3


class StageTimer:
    """Accumulates wall time per stage, in milliseconds."""

    def __init__(self) -> None:
        self.ms: dict[str, float] = dict.fromkeys(FILTER_STAGES, 0.0)

    def __call__(self, stage: str) -> AbstractContextManager[None]:
        """``with timer("motion"): ...`` adds the block's wall time to ``stage``."""
        return _timed(self.ms, stage)


def weights_from_log(log_w: np.ndarray) -> np.ndarray:
    """Normalised weights ``exp(log_w - max)``: the scale-free form the resamplers take."""
    lw = np.asarray(log_w, dtype=float)
    w = np.exp(lw - lw.max())
    return w / w.sum()


def wrap_pi(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into ``[-pi, pi)``."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def joint_distance(joints: np.ndarray, reference: np.ndarray) -> np.ndarray:
    """Mean Euclidean distance (m) of each pose's 15 joints to a reference pose, ``(P,)``."""
    return np.linalg.norm(joints - reference[None], axis=-1).mean(axis=-1)


def estimate_near_mode(particles: np.ndarray, weights: np.ndarray, shape: BodyShape,
                       radius_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The mean of the particles close to the mode (hppf.md section 4), and its mask.

    The mode is the particle of largest weight. "Close" is a mean joint distance (over the
    15 HumanEva joints, forward kinematics of each particle) of at most ``radius_m`` to the
    mode's joints: measured in joint space because two parameter vectors far apart can be
    the same pose (a straight limb's twist) and two near ones very different (a long chain
    of small angle changes). The close particles are averaged with their weights; angles
    are averaged as offsets from the mode's angles wrapped into [-pi, pi), so a yaw near
    +-pi and an unwrapped yaw of 4 pi both average correctly and stay continuous. A cloud
    with two modes therefore gives a pose in the heavier mode, never the mean of both.
    """
    p = check_params(particles, "particles")
    w = np.asarray(weights, dtype=float)
    if p.ndim != 2 or w.shape != (p.shape[0],):
        raise ValueError(f"estimate: expected (P, {N_PARAMS}) particles and (P,) weights, "
                         f"got {p.shape} and {w.shape}")
    best = int(np.argmax(w))
    joints = joint_positions(p.astype(float), shape)
    close = joint_distance(joints, joints[best]) <= radius_m
    close[best] = True
    wc = w[close]
    wc = wc / wc.sum() if wc.sum() > 0 else np.full(wc.size, 1.0 / wc.size)
    sub = p[close].astype(float)
    offsets = sub - p[best]
    offsets[:, ANGLE_INDEX] = wrap_pi(offsets[:, ANGLE_INDEX])
    return p[best].astype(float) + wc @ offsets, close


#: Columns moved by the constant-velocity drift: where the subject goes. Not the yaw: an
#: estimated yaw change is mostly noise, and drifting by it fed back into a runaway turn
#: (docs/filters.md).
VELOCITY_INDEX: np.ndarray = index_of("root_x", "root_y")


def drift(particles: np.ndarray, history: np.ndarray | None, gain: float,
          frames: int = 1) -> np.ndarray:
    """Particles moved by ``gain`` x the estimated root x/y velocity (m per frame).

    The paper diffuses the global parameters only; a walking subject then moves about one
    diffusion sigma per frame (1.3 m/s at 20 fps) and the cloud lags behind. Any steady
    translation is followed for free this way; diffusion still covers the change. The
    velocity is the mean change over the last ``frames`` estimates (fewer while the
    history is short): one frame's change carries the estimate's own jitter into every
    particle and feeds back, while a walk's pace is steady over a few frames
    (measurements: docs/filters.md).
    """
    if frames < 1:
        raise ValueError(f"filter.velocity_frames: need >= 1, got {frames}")
    if gain == 0 or history is None or len(history) < 2:
        return particles
    k = min(int(frames), len(history) - 1)
    out = particles.copy()
    out[:, VELOCITY_INDEX] += gain * (history[-1, VELOCITY_INDEX]
                                      - history[-1 - k, VELOCITY_INDEX]) / k
    return out


def resample_columns(particles: np.ndarray, source: np.ndarray, columns: np.ndarray,
                     index: np.ndarray) -> None:
    """``particles[:, columns] = source[index][:, columns]`` in place (one partition)."""
    particles[:, columns] = source[np.ix_(index, columns)]


class ParticleFilter:
    """State and plumbing shared by the filters; subclasses implement :meth:`_step`.

    The constructor only stores its parts (scikit-learn habit); :meth:`initialise` puts
    every particle at a pose; :meth:`step` runs one frame and returns a
    :class:`FilterResult`. ``history`` given to :meth:`step` is the tracker's previous
    estimates ``(H, 24)``, oldest first, for the motion model.
    """

    name = "base"

    def __init__(self, config: FilterConfig, likelihood: Likelihood, motion: Motion,
                 shape: BodyShape, n_particles: int) -> None:
        if n_particles < 2:
            raise ValueError(f"particles: need at least 2, got {n_particles}")
        #: Parameter columns the refinement searches and the feedback moves (checked once).
        self.refine_columns = check_refine(config)
        self.config = config
        self.likelihood = likelihood  # the setter wraps it in a CountingLikelihood
        self.motion = motion
        self.shape = shape
        self.n_particles = int(n_particles)
        self.particles: np.ndarray | None = None
        self.total = Evaluations()

    @property
    def likelihood(self) -> CountingLikelihood:
        """The likelihood the filter weighs with, counting every evaluation asked of it."""
        return self._likelihood

    @likelihood.setter
    def likelihood(self, value: Likelihood) -> None:
        # Replacing it (e.g. the speed bench's per-particle baseline) keeps the counting.
        self._likelihood = CountingLikelihood(value)

    def initialise(self, params: np.ndarray) -> None:
        """Every particle at ``params (24,)``; the first motion update spreads them."""
        params = check_params(params, "initial pose").astype(float)
        if params.shape != (N_PARAMS,):
            raise ValueError(f"initial pose: expected ({N_PARAMS},) parameters, got {params.shape}")
        self.particles = np.repeat(params[None], self.n_particles, axis=0)

    def step(self, history: np.ndarray | None, rng: np.random.Generator) -> FilterResult:
        """One frame: the filter's schedule on the likelihood's current observations."""
        if self.particles is None:
            raise RuntimeError(f"{self.name}: step() before initialise()")
        before = self.likelihood.evaluations
        self.particles = drift(self.particles, history, self.config.velocity_gain,
                               self.config.velocity_frames)
        result = self._step(history, rng)
        with _timed(result.timings_ms, "estimate"):
            columns = self.refine_columns
            refined = refine(result.params, self.likelihood, self.config, columns)
            self.particles[:, columns] += (self.config.refine_feedback
                                           * (refined.params - result.params)[columns])
        spent = self.likelihood.evaluations - before
        result = dataclasses.replace(result, params=refined.params, filtered=result.params,
                                     refined=refined, evaluations=spent)
        self.total = self.total + spent
        return result

    def _step(self, history: np.ndarray | None, rng: np.random.Generator) -> FilterResult:
        raise NotImplementedError

    # -- shared pieces -----------------------------------------------------------------

    def body_log_likelihood(self, particles: np.ndarray) -> np.ndarray:
        """Whole-body log likelihood ``(P,)``: every part's lambda_i times G (see apf.py).

        The product of all ten part likelihoods is the product of all partition
        likelihoods (each part belongs to one partition); G adds what only the whole
        body can judge (silhouette pixels nobody explains).
        """
        return whole_body(self.likelihood, particles)[0]

    def finish(self, particles: np.ndarray, log_w: np.ndarray, timer: StageTimer
               ) -> tuple[np.ndarray, np.ndarray, int]:
        """Estimate near the mode of a weighted cloud: ``(params, best, n_close)``."""
        with timer("estimate"):
            w = weights_from_log(log_w)
            params, close = estimate_near_mode(particles, w, self.shape,
                                               self.config.estimate_radius_m)
            best = particles[int(np.argmax(w))].astype(float)
        return params, best, int(close.sum())
