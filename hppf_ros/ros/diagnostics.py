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

import numpy as np

#: Steps the latency and rate figures are taken over.
WINDOW = 100

OK, WARN = b"\x00", b"\x01"  # diagnostic_msgs/DiagnosticStatus.OK and .WARN
#: Skip reasons of a searching session (``hppf_ros.session``): nobody found, the attempt
#: skipped to keep up, someone seen who has not yet moved enough to tell their heading.
DETECTION_SKIPS = ("detection.none", "detection.busy", "detection.heading")


#: A header stamp further than this from the node's clock is not on that clock [ns] (a bag
#: replayed without ``/clock``): the latency is then taken from the set's arrival.
STAMP_CLOCK_LIMIT_NS = 60 * 10**9


def percentile(values: list[float], q: float) -> float:
    """The ``q``-th percentile (0-100, linear interpolation) of ``values``; nan if empty."""
    return float(np.percentile(values, q)) if values else float("nan")


class StepTimes:
    """The last ``WINDOW`` steps: their latency, their own time, when their outputs were out.

    The latency [ms] runs from the frame set's header stamp to its published outputs, on
    the node's clock (the ROS clock: wall time from live cameras, bag time with
    ``use_sim_time`` and a player's ``/clock``), which includes transport and
    synchronisation. A stamp not on that clock (more than ``STAMP_CLOCK_LIMIT_NS`` away, or
    in the future) falls back to the monotonic time since the set was complete at the node
    (``latency_ms.from`` says which the last step used). The step time [ms] runs from the
    worker taking the set to its outputs out (conversion, tracking, publishing): the
    latency's lower bound, against which a one-slot mailbox adds at most one more step and
    the wait for a set to complete. The rate [Hz] is the steps per second over the window.
    """

    def __init__(self, window: int = WINDOW) -> None:
        self._latencies_ms: deque[float] = deque(maxlen=window)
        self._steps_ms: deque[float] = deque(maxlen=window)
        self._done: deque[float] = deque(maxlen=window)
        self._source = ""

    def add(self, arrived_s: float, done_s: float, stamp_ns: int | None = None,
            clock_ns: int | None = None, taken_s: float | None = None) -> None:
        """One step: set complete at ``arrived_s``, answered at ``done_s`` (monotonic s).

        ``stamp_ns``: the set's header stamp; ``clock_ns``: the node's clock when the step's
        outputs were out; ``taken_s``: when the worker took the set (monotonic s).
        """
        if taken_s is not None:
            self._steps_ms.append((done_s - taken_s) * 1e3)
        age_ns = None if stamp_ns is None or clock_ns is None else clock_ns - stamp_ns
        if age_ns is not None and 0 <= age_ns <= STAMP_CLOCK_LIMIT_NS:
            self._latencies_ms.append(age_ns * 1e-6)
            self._source = "stamp"
        else:
            self._latencies_ms.append((done_s - arrived_s) * 1e3)
            self._source = "arrival"
        self._done.append(done_s)

    def values(self) -> list[tuple[str, str]]:
        """``rate_hz``, ``latency_ms.{last,p50,p95,max,from}``, ``step_ms.{p50,p95}``.

        ``nan`` before a step.
        """
        done, lat, steps = list(self._done), list(self._latencies_ms), list(self._steps_ms)
        span = done[-1] - done[0] if len(done) > 1 else 0.0
        rate = (len(done) - 1) / span if span > 0 else 0.0
        return [("rate_hz", f"{rate:.3f}"),
                ("latency_ms.last", f"{lat[-1]:.1f}" if lat else "nan"),
                ("latency_ms.p50", f"{percentile(lat, 50):.1f}"),
                ("latency_ms.p95", f"{percentile(lat, 95):.1f}"),
                ("latency_ms.max", f"{max(lat):.1f}" if lat else "nan"),
                ("latency_ms.from", self._source),
                ("step_ms.p50", f"{percentile(steps, 50):.1f}"),
                ("step_ms.p95", f"{percentile(steps, 95):.1f}")]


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
    #: from the first complete frame set to the first estimate published [s], None before
    first_estimate_s: float | None = None
    #: cameras left out of a frame set whose other cameras were tracked, by error kind
    left_out: dict[str, int] = dataclasses.field(default_factory=dict)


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
        ("cameras_added", str(c.cameras_added)),
        *s.times,
        ("first_estimate_s", f"{s.first_estimate_s:.3f}" if s.first_estimate_s is not None
         else "nan"),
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
    out.append(("cameras.left_out", str(sum(s.left_out.values()))))
    out += [(f"left_out.{k}", str(v)) for k, v in sorted(s.left_out.items())]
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
