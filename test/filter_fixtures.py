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

"""A joint-space likelihood with a known answer, for testing the filters' schedules.

The image likelihood (``hppf_ros.likelihood``) decides *how well* a pose fits images; what
these tests check is what the filters *do* with weights: which particles survive a
resampling, that partitions resample independently, that the annealing exponent hits its
survival target, that counts add up. Those need weights the test controls exactly, so
here each part's likelihood is ``exp(-d_i^2 / (2 s^2))`` with ``d_i`` the mean distance of
the part's joints to a target pose; the tracker tests run the real image likelihood.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.joints import JOINT_INDEX
from hppf_ros.model.fit import PART_BONES
from hppf_ros.model.kinematics import joint_positions
from hppf_ros.model.shape import PART_NAMES, PART_PARTITION, BodyShape

PART_JOINTS = [[JOINT_INDEX[j] for j in PART_BONES[p]] for p in PART_NAMES]


class JointLikelihood:
    """Per-part Gaussian likelihood of joint distance to ``target`` (24,), sigma ``s`` m."""

    def __init__(self, shape: BodyShape, target: np.ndarray, s: float = 0.05) -> None:
        self.shape = shape
        self.target_joints = joint_positions(np.asarray(target, float)[None], shape)[0]
        self.s = s
        self.calls = {"parts": 0, "global": 0}

    def _part_distances(self, particles: np.ndarray) -> np.ndarray:
        j = joint_positions(np.asarray(particles, float), self.shape)
        d = np.linalg.norm(j - self.target_joints[None], axis=-1)          # (P, 15)
        return np.stack([d[:, idx].mean(axis=1) for idx in PART_JOINTS], axis=1)

    def log_parts(self, particles: np.ndarray, part_ids: np.ndarray) -> np.ndarray:
        self.calls["parts"] += len(particles) * len(part_ids)
        d = self._part_distances(particles)[:, np.asarray(part_ids)]
        return -0.5 * (d / self.s) ** 2

    def log_partition(self, particles: np.ndarray, partition: str) -> np.ndarray:
        ids = [i for i, x in enumerate(PART_PARTITION) if x == partition]
        return self.log_parts(particles, np.array(ids)).sum(axis=1)

    def log_global(self, particles: np.ndarray) -> np.ndarray:
        self.calls["global"] += len(particles)
        d = self._part_distances(particles).mean(axis=1)
        return -0.5 * (d / (2 * self.s)) ** 2
