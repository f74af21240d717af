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


"""The one loop: frame sets through a :class:`~hppf_ros.session.TrackSession`, then one score.

``hppf track`` (frame sets from a bag), the benchmarks (from a HumanEva-layout sequence)
and the tests call :func:`run`; the node feeds the same session one frame set at a time
from its worker. :meth:`TrackResult.scores` is the one scorer's view
(:func:`hppf_ros.evaluate.scores.score`) of what was tracked.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

from hppf_ros.evaluate.scores import Scores, score
from hppf_ros.frame import FrameSet
from hppf_ros.joints import N_JOINTS
from hppf_ros.session import Step, TrackSession


@dataclasses.dataclass
class TrackResult:
    """Every :class:`Step` of a run, the cameras it saw and its wall time (s)."""

    steps: list[Step]
    cameras: dict[str, Any]
    seconds: float

    @property
    def estimated(self) -> list[Step]:
        """Steps with an estimate (initialisations and filter steps)."""
        return [s for s in self.steps if s.estimate is not None]

    @property
    def tracked(self) -> list[Step]:
        """The filter's steps: what is scored and timed (initialisations excluded)."""
        return [s for s in self.steps if s.scored]

    def stage_array(self, stage: str) -> np.ndarray:
        """``(T,)`` ms of one timing stage over the tracked steps (0 where not reported)."""
        return np.array([s.estimate.timings_ms.get(stage, 0.0) for s in self.tracked], float)

    @property
    def evaluations(self) -> list[dict[str, int]]:
        """Likelihood evaluations per tracked step."""
        return [dict(s.estimate.evaluations) for s in self.tracked]

    def scores(self) -> Scores:
        """The tracked steps scored against their frame sets' ground truth."""
        steps = self.tracked
        nan = np.full((N_JOINTS, 3), np.nan)
        gt = [s.frame_set.ground_truth if s.frame_set.ground_truth is not None else nan
              for s in steps]
        return score(np.array(gt).reshape(-1, N_JOINTS, 3),
                     np.array([s.estimate.joints15 for s in steps]).reshape(-1, N_JOINTS, 3),
                     self.cameras, stamps_ns=[s.frame_set.stamp_ns for s in steps],
                     lost=[s.estimate.lost for s in steps],
                     timings_ms=[s.estimate.timings_ms for s in steps],
                     evaluations=[s.estimate.evaluations for s in steps])


def run(session: TrackSession, frame_sets: Iterable[FrameSet],
        on_step: Callable[[Step], None] | None = None) -> TrackResult:
    """Process every frame set in order; ``on_step(step)`` after each (writers, progress)."""
    steps: list[Step] = []
    cameras: dict[str, Any] = {}
    start = time.perf_counter()
    for frame_set in frame_sets:
        step = session.process(frame_set)
        steps.append(step)
        for view in frame_set.views:
            cameras.setdefault(view.name, view.camera)
        if on_step is not None:
            on_step(step)
    return TrackResult(steps, cameras, time.perf_counter() - start)
