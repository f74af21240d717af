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

"""Track a HumanEva-layout sequence through ``pipeline.run`` and score it, for the benches.

Speed and accuracy benchmarks both need "initialise at the first frame's ground truth,
step through every third 60 Hz frame (20 fps, the paper's rate), keep what the tracker
says": this module is that set-up, once, on the one pipeline. It reads the sequence with
the HumanEva reader (``HumanEvaSequence``), so the benchmarks see exactly what a user's
HumanEva-II data gives, empty-room background frames included (the tracker's HumanEva
background model uses them).

Only the frame-set reading (PNG decoding) is outside the timed ``Tracker.step``; a node
receives decoded images too, so that is the like-for-like time.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros import pipeline
from hppf_ros.config import TrackerConfig
from hppf_ros.estimate import TIMING_STAGES, Estimate
from hppf_ros.evaluate.scores import FAILED_FRAME_MM
from hppf_ros.pipeline import TrackResult
from hppf_ros.session import Step, TrackSession

#: The tracking rate of the paper: every third frame of HumanEva's 60 Hz video.
FRAME_STEP = 3
#: A frame whose mean 3D error exceeds this is counted as lost (the goal: none).
LOST_FRAME_MM = FAILED_FRAME_MM


def open_sequence(root: str | Path, subject: str = "S2", action: str = "Combo",
                  trial: int = 1, cameras: Sequence[str] | None = None) -> Any:
    """The HumanEva reader on ``root`` (a synthetic sequence is in the HumanEva-II layout)."""
    from hppf_ros.data.humaneva.sequence import HumanEvaSequence

    return HumanEvaSequence(root, subject, action, trial,
                            cameras=list(cameras) if cameras else None)


def tracking_frames(sequence: Any, n_frames: int | None = None, step: int = FRAME_STEP
                    ) -> list[int]:
    """The synchronised frame ids tracked: every ``step``-th, the first ``n_frames + 1``.

    The first id is the initialisation frame (scored by nobody: it is the ground truth);
    ``n_frames`` counts the tracked frames after it (None: all).
    """
    from hppf_ros.data.bag.humaneva2bag import select_frames

    frames = select_frames(sequence.frame_ids, step)
    if n_frames is not None:
        if n_frames < 1:
            raise ValueError(f"frames: need at least 1 tracked frame, got {n_frames}")
        frames = frames[:n_frames + 1]
    if len(frames) < 2:
        raise ValueError(f"sequence {sequence.subject}/{sequence.action}_{sequence.trial}: "
                         f"{len(frames)} frame(s) at step {step}, need 2 (init + 1 tracked)")
    return frames


def build_session(config: TrackerConfig, sequence: Any, apm: Any = None, *,
                  init_source: str = "ground_truth", reacquire: bool = False) -> TrackSession:
    """A session with the sequence's empty-room frames; by default it starts at the truth.

    By default it never re-initialises after a loss: a benchmark counts lost frames, a
    restart at the ground truth would hide them (``hppf bench init`` runs the node's policy,
    ``init_source="auto"`` with ``reacquire``, on frame sets stripped of their truth).
    """
    session = TrackSession(config, apm=apm, init_source=init_source, reacquire=reacquire)
    for cam in sequence.camera_names:
        session.set_background(cam, np.stack(list(sequence.background(cam))))
    return session


def track(sequence: Any, config: TrackerConfig, frames: Sequence[int], apm: Any = None,
          prepare: Callable[[Any], None] | None = None,
          progress: Callable[[int, Estimate], None] | None = None) -> TrackResult:
    """Initialise at ``frames[0]``'s ground truth, step through the rest (``pipeline.run``).

    ``prepare(tracker)`` runs after initialisation (the speed baseline swaps in its
    unbatched likelihood there); ``progress(i, estimate)`` after every tracked step.
    """
    session = build_session(config, sequence, apm)
    if sequence.frame_set(frames[0]).ground_truth is None:
        raise ValueError(f"frame {frames[0]}: no valid ground truth to initialise from")
    tracked = 0

    def on_step(step: Step) -> None:
        nonlocal tracked
        if step.event == "initialised" and prepare is not None:
            prepare(session.tracker)
        elif step.scored:
            if progress is not None:
                progress(tracked, step.estimate)
            tracked += 1

    return pipeline.run(session, (sequence.frame_set(f) for f in frames), on_step)


def score(run: TrackResult) -> dict[str, Any]:
    """The run's :class:`~hppf_ros.evaluate.scores.Scores`, JSON-ready, with its wall time."""
    out = run.scores().as_dict()
    out["seconds"] = round(run.seconds, 2)
    return out


__all__ = ["FRAME_STEP", "LOST_FRAME_MM", "TIMING_STAGES", "TrackResult", "build_session",
           "open_sequence", "score", "track", "tracking_frames"]
