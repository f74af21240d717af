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


"""``TrackSession``: live tracking's state machine around one :class:`~hppf_ros.tracker.Tracker`.

The tracker only knows "initialise at a pose" and "step". Everything that decides *when*
to do which lives here, once, for every caller (the node, ``hppf track``, the benchmarks,
the demo and the tests, through :func:`hppf_ros.pipeline.run`):

``waiting``
    no frame set tracked yet; each frame set looks for an initial pose (below). Without
    one the frame set is skipped and counted (``initial_pose.missing``).
``tracking``
    every frame set steps the filter.
``lost``
    the tracker flagged the last estimate lost (its confidence stayed below
    ``filter.lost_confidence`` for ``filter.lost_frames`` frame sets). With ``reacquire``
    the body's id is retired (REP-155: a re-acquired body is a new body) and the next frame
    set goes to ``reacquiring``; without it (offline evaluation, where a re-start at the
    ground truth would hide the failure) the filter keeps stepping and the session stays
    ``tracking`` with the estimates still flagged.
``reacquiring``
    like ``waiting``, after a loss or a restart: the same shape and background models,
    a new body id.
``searching``
    detection (below) found nobody in the last frame set: no estimate, no body
    published; every frame set tries again (``detection.none`` counts them) unless the
    session keeps up with a live feed (``keep_up``): then a frame set stamped within the
    last attempt's duration of that attempt's stamp is skipped (``detection.busy``), so
    the searching node never falls behind.

A camera that joins while a body is tracked (its calibration or extrinsics arrived after
the body was initialised on the others) is taken in: a step on the cameras the body had,
then the filter restarted at that estimate on all of them, the body keeping its id
(``cameras_added`` counts it). The tracker weighs only the cameras it was initialised
with, so without it the camera would stay unused, or its frame sets be refused, until the
next loss.

A frame set whose stamp lies before the last one is a new sequence (a looping replay, a
restarted bag): one clean re-initialisation (``restarts`` counts it), never a string of
track losses from stepping a filter across a jump in time.

Initial poses (``init_source``): ``ground_truth`` uses only the frame set's own ground
truth (a bag's ``/ground_truth/joints``, or the node's topic matched by stamp);
``pose`` only the pose given with :meth:`TrackSession.set_initial_pose`; ``detect``
only :mod:`hppf_ros.detect` (the person found in the images, with a body shape from the
detected stature; for evaluating detection on sequences that have ground truth);
``auto`` the ground truth when the frame set has it, else the given pose, else
detection. A detected body starts with the detection's shape (a new body id may be a new
person); a ground-truth or given pose with the shape of the first initialisation.

A detected pose may settle before the track starts (:mod:`hppf_ros.detect.settle`,
``settle_settings``; off by default): a few filter steps on the detection frame set with
the detector's colour-free likelihood, since the tracker's colour references are taken
at the start pose and hold the track in whatever basin that pose is in.

A detected body's size is refined over its first tracked frame sets
(:mod:`hppf_ros.detect.shape_refine`, ``shape_settings``): each of them is scored with a
few scaled copies of the detected shape, and after ``frame_sets`` of them the tracker
tracks on with the best (``Tracker.set_shape``); ``shape_refinement`` keeps the outcome.
"""

from __future__ import annotations

import dataclasses
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np

from hppf_ros.config import TrackerConfig
from hppf_ros.detect import Candidate, Detection, Detector, DetectSettings, MotionHeading
from hppf_ros.detect.settle import Settled, SettleSettings, settle
from hppf_ros.detect.shape_refine import RefinedShape, ShapeRefiner, ShapeRefineSettings
from hppf_ros.errors import HppfError
from hppf_ros.estimate import Estimate
from hppf_ros.frame import FrameSet
from hppf_ros.observe import Observation
from hppf_ros.rep155 import check_body_id, new_body_id
from hppf_ros.tracker import MIN_VIEWS, Tracker

STATES = ("waiting", "searching", "tracking", "lost", "reacquiring")
INIT_SOURCES = ("auto", "ground_truth", "pose", "detect")


class SessionError(HppfError):
    """A session set up with values it cannot use (the message names the option)."""


@dataclasses.dataclass
class SessionCounters:
    """What ``/diagnostics`` and the summaries report about a session."""

    processed: int = 0
    initialisations: int = 0
    track_losses: int = 0
    restarts: int = 0
    #: restarts at the last estimate because a camera joined (module docstring)
    cameras_added: int = 0
    skipped: Counter[str] = dataclasses.field(default_factory=Counter)
    #: detection attempts, and the wall time (s) of the last one
    detections: int = 0
    detection_seconds: float = 0.0
    #: detected starts settled, and the wall time (s) of the last settling (also in
    #: ``detection_seconds``: it is part of the attempt that started the body)
    settles: int = 0
    settle_seconds: float = 0.0
    #: detected shapes refined, and the wall time (s) of the last refinement's scoring
    shape_refinements: int = 0
    shape_refine_seconds: float = 0.0


@dataclasses.dataclass
class Step:
    """The outcome of one frame set.

    ``event``: ``initialised`` (the estimate is the initial pose, fitted), ``tracked`` (a
    filter step) or ``skipped`` (no estimate; ``reason`` names the counter it went to).
    ``body_id`` is the body the estimate belongs to; ``new_body`` marks the first estimate
    of a body id (a consumer clears what it drew of the previous one).
    """

    frame_set: FrameSet
    event: str
    estimate: Estimate | None = None
    body_id: str = ""
    new_body: bool = False
    source: str = ""
    reason: str = ""

    @property
    def scored(self) -> bool:
        """Whether the estimate is the filter's (an initialisation is the given pose)."""
        return self.event == "tracked"


class TrackSession:
    """Waiting, tracking, lost, re-acquiring: feed frame sets to :meth:`process`.

    ``config``/``apm`` build the :class:`Tracker`. ``body_id`` fixes the first body's id
    (later bodies get fresh ones); ``new_id`` makes ids (injectable for reproducible
    output). ``reacquire``: re-initialise after a loss (the node) or keep stepping
    (evaluations). ``keep_up``: skip detection attempts the last one's duration has not
    left time for (a live feed; offline runs try every frame set, reproducibly).
    ``detect_settings``: how hard detection looks; ``settle_settings``: how long a
    detected pose settles before the track starts (:mod:`hppf_ros.detect.settle`,
    ``steps=0``: not at all); ``shape_settings``: how a detected body's size is refined
    (``frame_sets=0``: not at all).
    """

    def __init__(self, config: TrackerConfig | None = None, *, apm: Any = None,
                 init_source: str = "auto", reacquire: bool = True,
                 body_id: str | None = None,
                 new_id: Callable[[], str] = new_body_id, keep_up: bool = False,
                 detect_settings: DetectSettings | None = None,
                 settle_settings: SettleSettings | None = None,
                 shape_settings: ShapeRefineSettings | None = None) -> None:
        if init_source not in INIT_SOURCES:
            raise SessionError(f"init source: expected one of {INIT_SOURCES}, "
                               f"got {init_source!r}")
        self.tracker = Tracker(config, apm=apm)
        self.init_source = init_source
        self.reacquire = reacquire
        self._new_id = new_id
        self.body_id = check_body_id(body_id) if body_id else new_id()
        self.state = "waiting"
        self.counters = SessionCounters()
        self.last_estimate: Estimate | None = None
        self._initial_pose: tuple[np.ndarray, str] | None = None
        self._last_stamp: int | None = None
        self._new_body = True
        self._was_lost = False
        self.background_frames: dict[str, int] = {}
        self.keep_up = keep_up
        self.detect_settings = detect_settings
        self._detector: Detector | None = None
        self._heading = MotionHeading(detect_settings or DetectSettings())
        self._last_attempt: tuple[int, float] | None = None   # (stamp ns, seconds)
        #: the last detection attempt's outcome (candidates, time), for diagnostics
        self.last_detection: Detection | None = None
        if settle_settings is not None and not isinstance(settle_settings, SettleSettings):
            raise SessionError(f"settle settings: expected a SettleSettings, got "
                               f"{type(settle_settings).__name__}")
        self.settle_settings = SettleSettings() if settle_settings is None else settle_settings
        #: the last detected start's settling (None until one settled)
        self.last_settle: Settled | None = None
        self.shape_settings = ShapeRefineSettings() if shape_settings is None else shape_settings
        self._refiner: ShapeRefiner | None = None
        #: the last detected body's size refinement (None until one finished)
        self.shape_refinement: RefinedShape | None = None

    @property
    def config(self) -> TrackerConfig:
        """The tracker's configuration."""
        return self.tracker.config

    # -- inputs besides frame sets ------------------------------------------------------

    def set_background(self, camera: str, frames: Any) -> None:
        """Empty-room frames of ``camera``: its Gaussian background model.

        Handed to the tracker at once: given before the first frame set, the track starts
        with it; given mid-track (a live node whose latched frames arrive late), the next
        frame set is observed with it, without a re-initialisation (tracking is never held
        back waiting for background frames).
        """
        self.tracker.set_background(camera, frames)
        self.background_frames[camera] = len(frames)

    def background_model(self, camera: str) -> str:
        """``gaussian (N frames)`` or ``adaptive``: what ``camera`` is tracked with."""
        n = self.background_frames.get(camera)
        return "adaptive" if n is None else f"gaussian ({n} frames)"

    def set_initial_pose(self, pose: np.ndarray, source: str) -> None:
        """The pose to start (and re-start) at when the frame set has no ground truth.

        ``pose``: 15 joints ``(15, 3)`` m or 24 parameters; ``source`` names where it came
        from (logged and reported with the initialisation).
        """
        self._initial_pose = (np.asarray(pose, dtype=float), source)

    @property
    def needs_pose(self) -> bool:
        """Whether the next frame set (re)initialises."""
        return self.state in ("waiting", "searching", "reacquiring", "lost")

    def count_skip(self, kind: str) -> int:
        """Count a frame set skipped before it reached the session; the new count."""
        self.counters.skipped[kind] += 1
        return self.counters.skipped[kind]

    # -- the state machine ----------------------------------------------------------------

    def _pose_for(self, frame_set: FrameSet) -> tuple[np.ndarray, str] | None:
        if self.init_source in ("auto", "ground_truth") and frame_set.ground_truth is not None:
            return frame_set.ground_truth, "ground truth"
        if self.init_source in ("auto", "pose") and self._initial_pose is not None:
            return self._initial_pose
        return None

    def _detector_for(self, frame_set: FrameSet) -> Detector:
        cameras = tuple(v.camera for v in frame_set.views)
        if self._detector is None or self._detector.cameras != cameras:
            self._detector = Detector(cameras, self.tracker.apm, self.config,
                                      self.detect_settings)
        return self._detector

    def _busy(self, stamp: int) -> bool:
        """Whether a live session is still "inside" its last detection attempt."""
        if not self.keep_up or self._last_attempt is None:
            return False
        when, seconds = self._last_attempt
        return when <= stamp < when + int(seconds * 1e9)

    def _detect(self, frame_set: FrameSet) -> Step | None:
        """Initialise on the best detected person, or the skipped step saying why not."""
        stamp = int(frame_set.stamp_ns)
        if self._busy(stamp):
            self.count_skip("detection.busy")
            return Step(frame_set, "skipped", body_id=self.body_id, reason="detection.busy")
        observations = self.tracker.observe(frame_set)
        detector = self._detector_for(frame_set)
        start = time.perf_counter()
        blobs, people = detector.blobs(observations)
        ready, hint = self._heading.update(people)
        detection = (detector.detect(observations, hint) if ready
                     else Detection([], time.perf_counter() - start, blobs))
        self.last_detection = detection
        self.counters.detections += 1
        self.counters.detection_seconds = detection.seconds
        self._last_attempt = (stamp, detection.seconds)
        if not detection.candidates:
            # someone seen, not yet moved far enough to tell which way they face
            reason = "detection.heading" if people and not ready else "detection.none"
            self.state = "searching"
            self.count_skip(reason)
            return Step(frame_set, "skipped", body_id=self.body_id, reason=reason)
        best = detection.candidates[0]
        params = self._settle(best, detector, observations, stamp)
        estimate = self.tracker.initialise(frame_set, params, shape=best.shape,
                                           observations=observations)
        if self.shape_settings.frame_sets > 0:
            self._refiner = ShapeRefiner(best.shape, detector.cameras, self.config,
                                         self.shape_settings)
        return self._finish(frame_set, estimate, "initialised", "detection")

    def _settle(self, best: Candidate, detector: Detector, observations: list[Observation],
                stamp: int) -> np.ndarray:
        """The start pose of a detected body: ``best``'s, settled if ``settle_settings`` say.

        Settling is part of the attempt that started the body: its time is added to the
        attempt's (``detection_seconds``, and what ``keep_up`` waits for).
        """
        if self.settle_settings.steps == 0:
            return best.params
        settled = settle(best.params, best.shape, detector.likelihood(best.shape, observations),
                         self.tracker.motion, self.config, self.settle_settings,
                         self.tracker.rng)
        self.last_settle = settled
        self.counters.settles += 1
        self.counters.settle_seconds = settled.seconds
        self.counters.detection_seconds += settled.seconds
        self._last_attempt = (stamp, self.counters.detection_seconds)
        return settled.params

    def _refine_shape(self, estimate: Estimate) -> None:
        """Score a detected body's tracked frame set; swap in the refined shape when done."""
        if self._refiner is None or estimate.lost:
            return
        self._refiner.add(estimate.params, self.tracker.observations)
        if not self._refiner.done:
            return
        refined = self._refiner.result()
        self._refiner = None
        self.tracker.set_shape(refined.shape, refined.scale)
        self.shape_refinement = refined
        self.counters.shape_refinements += 1
        self.counters.shape_refine_seconds = refined.seconds

    def _cameras_joined(self, frame_set: FrameSet) -> bool:
        """Whether ``frame_set`` has a camera the tracking body was not initialised with."""
        return (self.last_estimate is not None
                and not set(frame_set.camera_names) <= set(self.tracker.camera_names))

    def _add_cameras(self, frame_set: FrameSet) -> Estimate:
        """Step on the body's own cameras, then restart the filter there on all of them.

        The restart takes the colour references at the new estimate on every camera; with
        fewer than ``MIN_VIEWS`` of the body's cameras in the set, at the last estimate.
        """
        self.counters.cameras_added += 1
        self._refiner = None
        order = {name: i for i, name in enumerate(self.tracker.camera_names)}
        known = sorted((v for v in frame_set.views if v.name in order),
                       key=lambda v: order[v.name])
        pose = self.last_estimate.params
        if len(known) >= min(MIN_VIEWS, len(order)):
            pose = self.tracker.step(dataclasses.replace(frame_set, views=known)).params
        return self.tracker.initialise(frame_set, pose, shape=self.tracker.shape)

    def _retire_body(self) -> None:
        self.body_id = self._new_id()
        self._new_body = True

    def process(self, frame_set: FrameSet) -> Step:
        """Initialise, step or skip on ``frame_set``; the :class:`Step` says which."""
        stamp = int(frame_set.stamp_ns)
        if self._last_stamp is not None and stamp < self._last_stamp:
            self.counters.restarts += 1
            if self.state not in ("waiting", "searching"):
                self._retire_body()
                self.state = "reacquiring"
        if self.state == "lost" and self.reacquire:
            self.state = "reacquiring"
        if self.state in ("waiting", "searching", "reacquiring"):
            found = self._pose_for(frame_set)
            if found is None and self.init_source in ("auto", "detect"):
                self._last_stamp = stamp
                return self._detect(frame_set)
            if found is None:
                self.count_skip("initial_pose.missing")
                return Step(frame_set, "skipped", body_id=self.body_id,
                            reason="initial_pose.missing")
            pose, source = found
            self._refiner = None
            if self.tracker.shape is None:
                estimate = self.tracker.initialise(frame_set, pose)
            else:
                estimate = self.tracker.reinitialise(frame_set, pose)
            event = "initialised"
        elif self._cameras_joined(frame_set):
            estimate = self._add_cameras(frame_set)
            source, event = "", "tracked"
        else:
            estimate = self.tracker.step(frame_set)
            source, event = "", "tracked"
            self._refine_shape(estimate)
        self._last_stamp = stamp
        return self._finish(frame_set, estimate, event, source)

    def _finish(self, frame_set: FrameSet, estimate: Estimate, event: str,
                source: str) -> Step:
        """Count, record and move the state machine on after an estimate."""
        if event == "initialised":
            self.counters.initialisations += 1
            self._heading.reset()
        self.counters.processed += 1
        self.last_estimate = estimate
        step = Step(frame_set, event, estimate, self.body_id, self._new_body, source)
        self._new_body = False
        self.state = "tracking"
        if estimate.lost and event == "tracked":
            if not self._was_lost:
                self.counters.track_losses += 1
            if self.reacquire:
                self.state = "lost"
                self._retire_body()
        self._was_lost = estimate.lost and not self.reacquire
        return step
