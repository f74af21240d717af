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

"""The tracker node's ``/diagnostics`` content, built from what the node and its session hold.

ROS-free: the node gathers a :class:`NodeSnapshot` (under its lock) and this module turns it
into the key/values and the status line, so the keys are defined once, next to each other,
and the tests read exactly these (``hppf_ros.ros.outputs.diagnostics`` wraps them in the
message).
"""

from __future__ import annotations

import dataclasses
from collections import deque
from typing import Any

#: Steps the latency and rate figures are taken over.
WINDOW = 100

OK, WARN = b"\x00", b"\x01"  # diagnostic_msgs/DiagnosticStatus.OK and .WARN
#: Skip reasons of a searching session (``hppf_ros.session``): nobody found, the attempt
#: skipped to keep up, someone seen who has not yet moved enough to tell their heading.
DETECTION_SKIPS = ("detection.none", "detection.busy", "detection.heading")


class StepTimes:
    """The last ``WINDOW`` steps: when each frame set arrived and when its outputs were out.

    Times are monotonic seconds; the latency [ms] is arrival to published outputs, the rate
    [Hz] the steps per second over the window.
    """

    def __init__(self, window: int = WINDOW) -> None:
        self._latencies_ms: deque[float] = deque(maxlen=window)
        self._done: deque[float] = deque(maxlen=window)

    def add(self, arrived_s: float, done_s: float) -> None:
        """One step whose frame set arrived at ``arrived_s`` and was answered at ``done_s``."""
        self._latencies_ms.append((done_s - arrived_s) * 1e3)
        self._done.append(done_s)

    def values(self) -> list[tuple[str, str]]:
        """``rate_hz``, ``latency_ms.last`` and ``latency_ms.max`` (``nan`` before a step)."""
        done, lat = list(self._done), list(self._latencies_ms)
        span = done[-1] - done[0] if len(done) > 1 else 0.0
        rate = (len(done) - 1) / span if span > 0 else 0.0
        return [("rate_hz", f"{rate:.3f}"),
                ("latency_ms.last", f"{lat[-1]:.1f}" if lat else "nan"),
                ("latency_ms.max", f"{max(lat):.1f}" if lat else "nan")]


@dataclasses.dataclass
class NodeSnapshot:
    """What one ``/diagnostics`` message reports, copied at one instant.

    ``counters`` is the session's :class:`~hppf_ros.session.SessionCounters` (its
    ``skipped`` copied), ``backgrounds`` the per-camera model text, ``sync`` the
    synchroniser's key/values (empty before the cameras are known), ``missing`` the cameras
    the synchroniser leaves out of the sets for now (late or stopped).
    """

    body_id: str
    state: str
    cameras: list[str]
    counters: Any
    skipped: dict[str, int]
    dropped: int
    incomplete: int
    times: list[tuple[str, str]]
    confidence: float | None
    lost: bool
    stopped: list[str]
    backgrounds: dict[str, str]
    sync: list[tuple[str, str]]
    missing: list[str] = dataclasses.field(default_factory=list)
    #: mean wall time of the session's detection attempts [s], None before the first
    detection_mean_s: float | None = None


def values(s: NodeSnapshot) -> list[tuple[str, str]]:
    """The ``/diagnostics`` key/values, in their published order."""
    c = s.counters
    out = [
        ("body_id", s.body_id),
        ("state", s.state),
        ("cameras", ",".join(s.cameras)),
        ("frame_sets.processed", str(c.processed)),
        ("frame_sets.dropped", str(s.dropped)),
        ("frame_sets.skipped", str(sum(s.skipped.values()))),
        ("frame_sets.incomplete", str(s.incomplete)),
        ("initialisations", str(c.initialisations)),
        ("track_losses", str(c.track_losses)),
        ("restarts", str(c.restarts)),
        *s.times,
        ("confidence", f"{s.confidence:.6g}" if s.confidence is not None else "nan"),
        ("stopped_inputs", ",".join(s.stopped)),
        ("cameras.missing", ",".join(s.missing)),
        ("detections", str(c.detections)),
        ("detection_s.mean", f"{s.detection_mean_s:.3f}" if s.detection_mean_s is not None
         else "nan"),
    ]
    out += [(f"background.{cam}", text) for cam, text in s.backgrounds.items()]
    # the searching counters are always there, so a monitor can watch them from the start
    skipped = {k: 0 for k in DETECTION_SKIPS} | dict(s.skipped)
    out += [(f"skipped.{k}", str(v)) for k, v in sorted(skipped.items())]
    out += [(f"sync.{k}", v) for k, v in s.sync]
    return out


def status(s: NodeSnapshot) -> tuple[bytes, str]:
    """The status level and line: OK only while tracking with every input delivering."""
    if not s.cameras:
        return WARN, "waiting for camera topics"
    if s.stopped:
        return WARN, "inputs stopped: " + ", ".join(s.stopped)
    if s.missing:
        return WARN, (f"cameras missing: {', '.join(s.missing)} (tracking with "
                      f"{len(s.cameras) - len(s.missing)} of {len(s.cameras)})")
    if s.lost:
        return WARN, "track lost"
    if s.state == "searching":
        return WARN, "searching: nobody detected in the last frame set"
    if s.state != "tracking":
        return WARN, "waiting for an initial pose"
    return OK, "tracking"
