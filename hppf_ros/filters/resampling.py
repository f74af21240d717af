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

"""Resamplers: tiny pure functions of weights and an explicit random source.

Every filter (HPPF partitions, APF layers, SIR) draws through these, so that resampling
statistics are tested once. Weights need not be normalised; they must be finite and >= 0.
"""

from __future__ import annotations

import numpy as np


def normalise(weights: np.ndarray) -> np.ndarray:
    """Weights scaled to sum 1; all-zero (or empty mass) weights become uniform.

    A frame where no particle explains the image must not crash the filter: uniform weights
    keep the cloud and let the motion model search on.
    """
    w = np.asarray(weights, dtype=float)
    if w.ndim != 1 or w.size == 0:
        raise ValueError(f"weights must be a non-empty 1-D array, got shape {w.shape}")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ValueError("weights must be finite and non-negative")
    total = w.sum()
    if total <= 0.0:
        return np.full(w.size, 1.0 / w.size)
    return w / total


def systematic(weights: np.ndarray, rng: np.random.Generator, n: int | None = None) -> np.ndarray:
    """Systematic resampling: ``n`` indices with one uniform offset on a regular grid.

    Each particle i is drawn floor(n w_i) or ceil(n w_i) times, which has the lowest
    variance of the standard schemes.
    """
    w = normalise(weights)
    n = w.size if n is None else int(n)
    positions = (rng.random() + np.arange(n)) / n
    cumulative = np.cumsum(w)
    cumulative[-1] = 1.0
    return np.searchsorted(cumulative, positions, side="right")


def survivors_mask(weights: np.ndarray, survival: float) -> np.ndarray:
    """Boolean mask of the particles allowed to survive: the best ``survival`` fraction.

    Ties at the cut are broken by index (stable sort), so the mask has exactly
    ``ceil(survival * n)`` entries, at least one.
    """
    w = np.asarray(weights, dtype=float)
    if not 0.0 < survival <= 1.0:
        raise ValueError(f"survival must be in (0, 1], got {survival}")
    keep = max(1, int(np.ceil(survival * w.size - 1e-9)))
    order = np.argsort(-w, kind="stable")
    mask = np.zeros(w.size, dtype=bool)
    mask[order[:keep]] = True
    return mask


def truncated_systematic(weights: np.ndarray, rng: np.random.Generator,
                         survival: float = 0.8, n: int | None = None) -> np.ndarray:
    """The paper's modified systematic resampling: only the best ``survival`` fraction survive.

    The weights of the other particles are set to zero before systematic resampling, so a
    weak particle is never copied however lucky the offset (hppf.md section 4, step 3).
    """
    w = normalise(weights)
    w = np.where(survivors_mask(w, survival), w, 0.0)
    return systematic(w, rng, n)


def effective_sample_size(weights: np.ndarray) -> float:
    """Kish's effective sample size ``1 / sum(w^2)`` of the normalised weights."""
    w = normalise(weights)
    return float(1.0 / np.sum(w * w))
