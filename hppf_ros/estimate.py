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

"""What the tracker reports per frame set: the ``Estimate`` every consumer reads.

The node turns it into messages, ``hppf track`` into a result bag and a JSON summary, the
benchmarks into error tables; nothing downstream needs the filter itself.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

#: Timing keys of ``Estimate.timings_ms`` (ms): the filter's stages plus the observation
#: (foreground, edges, colour for every camera) and the whole step.
TIMING_STAGES: tuple[str, ...] = ("observation", "motion", "likelihood", "resampling",
                                  "estimate", "total")


@dataclasses.dataclass
class Estimate:
    """The tracker's estimate for one frame set.

    * ``stamp_ns``, ``frame``: copied from the frame set (the image stamp, never "now");
    * ``params (24,)`` body parameters (m, rad), ``joints15 (15, 3)`` HumanEva joints (m,
      world) by forward kinematics of ``params``;
    * ``part_confidence (10,)`` each part's likelihood lambda_i at the estimate (product over
      cameras, in [0, 1]; ``hppf_ros.model.shape.PART_NAMES`` order);
    * ``confidence`` in [0, 1]: the global likelihood G of the estimate (per camera) times
      the share of its skeleton on the foreground (see ``hppf_ros.tracker``: G alone is 1
      on an empty view), what track loss is decided on;
    * ``action_primitives``: per BFV name, the id of the action primitive cluster the
      estimate matches (empty without a motion model or before D frames of history);
    * ``timings_ms``: per :data:`TIMING_STAGES`; ``evaluations``: ``{"part", "body"}``
      likelihood evaluations spent on this frame set;
    * ``lost``: confidence has been below ``filter.lost_confidence`` for
      ``filter.lost_frames`` consecutive frame sets; the tracker needs ``reinitialise``.
    """

    stamp_ns: int
    frame: int
    params: np.ndarray
    joints15: np.ndarray
    part_confidence: np.ndarray
    confidence: float
    action_primitives: dict[str, int]
    timings_ms: dict[str, float]
    evaluations: dict[str, int]
    lost: bool = False

    def summary(self) -> dict[str, Any]:
        """JSON-ready view (lists and plain numbers)."""
        return {
            "stamp_ns": int(self.stamp_ns), "frame": int(self.frame),
            "params": [float(v) for v in self.params],
            "joints15_m": np.asarray(self.joints15, float).round(6).tolist(),
            "part_confidence": [float(v) for v in self.part_confidence],
            "confidence": float(self.confidence),
            "action_primitives": {k: int(v) for k, v in self.action_primitives.items()},
            "timings_ms": {k: float(v) for k, v in self.timings_ms.items()},
            "evaluations": {k: int(v) for k, v in self.evaluations.items()},
            "lost": bool(self.lost),
        }
