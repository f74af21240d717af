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

"""Body feature vectors (BFVs): the 14 parameter subsets of hppf.md section 2.

The paper's BFVs are all *direct* features, joint angles, so a BFV is a column selection
of the ``(..., 24)`` parameter array; which columns is read from the parameter table
(:data:`hppf_ros.model.params.BFV_INDEX`), never restated here. The functions below turn
parameter sequences into the action primitives (APs) the model is trained on: windows of
``D + 1`` consecutive BFVs at the tracking rate.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.model.params import BFV_INDEX, BFVS, check_params


def bfv_columns(name: str) -> np.ndarray:
    """Parameter columns of one BFV kind; a clear error for an unknown name."""
    try:
        return BFV_INDEX[name]
    except KeyError:
        raise KeyError(f"unknown BFV {name!r}; known: {BFVS}") from None


def extract(params: np.ndarray, name: str) -> np.ndarray:
    """The BFV ``name`` of parameters ``(..., 24) -> (..., k)`` (a copy)."""
    return check_params(params)[..., bfv_columns(name)]


def action_primitives(bfvs: np.ndarray, length: int) -> tuple[np.ndarray, np.ndarray]:
    """All overlapping APs of one BFV sequence ``(T, k)``.

    Returns ``(first, nbfv)``: ``first (N, D, k)`` the first ``D = length`` BFVs of each AP,
    ``nbfv (N, k)`` its last BFV (the next BFV), with ``N = T - D`` (0 when the sequence is
    shorter than ``D + 1``). APs never span two sequences, which is why this works on one.
    """
    bfvs = np.asarray(bfvs, dtype=float)
    if bfvs.ndim != 2:
        raise ValueError(f"action_primitives: expected a (T, k) BFV sequence, got {bfvs.shape}")
    if length < 1:
        raise ValueError(f"action_primitives: AP length D must be >= 1, got {length}")
    n = max(len(bfvs) - length, 0)
    k = bfvs.shape[1]
    if n == 0:
        return np.empty((0, length, k)), np.empty((0, k))
    windows = np.lib.stride_tricks.sliding_window_view(bfvs, length + 1, axis=0)
    windows = np.moveaxis(windows, -1, 1)[:n]          # (N, D+1, k)
    return windows[:, :length].copy(), windows[:, length].copy()
