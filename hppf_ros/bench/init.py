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

"""``hppf bench init``: starting, and starting again, without ground truth.

The tracker is handed no pose: every frame set goes to a ``TrackSession(init_source="auto")``
with its ground truth removed (kept aside for scoring only), so the session finds the
person by detection (:mod:`hppf_ros.detect`), as the node does on a live rig, and after a
loss re-acquires by detection. Sequences are the accuracy bench's (``accuracy.SEQUENCES``:
walking, jogging, punching; four 656x490 cameras, 20 fps), 200 HPPF particles, the motion
model held out as in ``bench accuracy`` (C = 80, D = 3, trained without the test clip).
Three kinds of case:

* ``start``: several start frame sets per clip x seeds; ``frame_sets`` frame sets from
  there. *Lock*: the first estimate whose mean 3D error is below ``LOCK_MM``; the case is
  locked if that is within ``LOCK_WITHIN`` frame sets (1 = on the first). Its mean error
  over the frame sets after the lock is compared with the same run (same frames, same
  seed) initialised at the start's ground truth (``bench.run.track``).
* ``empty``: the same rooms and cameras with the subject absent throughout (``hppf synth
  --absent``), every 60 Hz frame: any initialisation is a false detection.
* ``return``: a sequence with the subject absent for a window (``ABSENCE``); frame sets
  from the first one after the subject's return up to a new lock, within
  ``REACQUIRE_WITHIN`` wanted. The track must first notice the loss (confidence below
  ``filter.lost_confidence`` for ``filter.lost_frames`` frame sets): the windows are long
  enough for that.

Every detection attempt's wall time is recorded (the issue's goal: <= 1 s at 4 cameras).
``--quick``: walking from frame set 0, one seed, 8 frame sets, the shipped motion model
(trained on the test clip too: a regression check, not a held-out result), and 24 frames
of a short empty room; ``test/test_bench_init.py`` runs it.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros.bench.accuracy import DEFAULT_C, DEFAULT_D, DEFAULT_P, SEQUENCES, sequence_root
from hppf_ros.bench.machine import machine_info
from hppf_ros.bench.run import LOST_FRAME_MM, build_session, open_sequence, tracking_frames

#: An estimate below this mean 3D error (mm) has locked on to the subject.
LOCK_MM = LOST_FRAME_MM
#: Frame sets within which a start should lock (the issue's K).
LOCK_WITHIN = 5
#: Frame sets after the subject's return within which the track should lock again.
REACQUIRE_WITHIN = 10
#: Goals (issue 11): share of starts locked, error ratio to the ground-truth start,
#: false detections, share of returns re-acquired, seconds per detection attempt.
GOAL_LOCK_RATE = 0.95
GOAL_ERROR_RATIO = 1.15
GOAL_REACQUIRE_RATE = 0.95
GOAL_DETECTION_S = 1.0
STARTS_PER_CLIP = 3
SEEDS = 5
START_FRAME_SETS = 15
#: 60 Hz frames of each empty sequence used (3 sequences: 240 >= 200 frame sets).
EMPTY_FRAMES = 80
#: Absence window (s of sequence time) of each sequence's ``return`` cases.
ABSENCE: dict[str, tuple[float, float]] = {
    "walking": (0.9, 1.6),
    "jogging": (0.35, 0.85),
    "punching": (1.0, 1.8),
}
QUICK_FRAME_SETS = 8
QUICK_EMPTY_SECONDS = 0.4


@dataclasses.dataclass(frozen=True)
class Case:
    """One run. ``kind``: ``start``, ``empty`` or ``return`` (module docstring).

    ``start``/``frame_sets``: the first tracked frame set (index into the sequence's 20 fps
    frame ids; 60 Hz frames for ``empty``) and how many (None: to the end). ``apm``:
    ``heldout`` or ``shipped``. ``quick``: the quick subset's short empty sequence.
    """

    kind: str
    sequence: str
    seed: int = 0
    start: int = 0
    frame_sets: int | None = None
    apm: str = "heldout"
    quick: bool = False

    @property
    def key(self) -> str:
        """Stable identifier."""
        return (f"{self.kind}|{self.sequence}|s{self.seed}|@{self.start}|n{self.frame_sets}|"
                f"{self.apm}{'|quick' if self.quick else ''}")


def full_plan(seeds: int = SEEDS, starts: int = STARTS_PER_CLIP,
              frame_sets: int = START_FRAME_SETS,
              cache_dir: str | Path | None = None) -> list[Case]:
    """Every clip: ``starts`` start frame sets x ``seeds``; its empty room; its return cases."""
    if seeds < 1 or starts < 1 or frame_sets <= LOCK_WITHIN:
        raise ValueError(f"seeds and starts must be >= 1 and frame sets > {LOCK_WITHIN}, got "
                         f"{seeds}, {starts}, {frame_sets}")
    cases: list[Case] = []
    for name in SEQUENCES:
        n = len(tracking_frames(open_sequence(sequence_root(name, cache_dir))))
        if n < frame_sets:
            raise ValueError(f"sequence {name}: {n} frame sets, fewer than {frame_sets}")
        firsts = sorted({int(round(x)) for x in np.linspace(0, n - frame_sets, starts)})
        cases += [Case("start", name, s, f, frame_sets) for f in firsts for s in range(seeds)]
        cases.append(Case("empty", name, 0, 0, EMPTY_FRAMES))
        cases += [Case("return", name, s) for s in range(seeds)]
    return cases


def quick_plan() -> list[Case]:
    """Walking from its first frame set, seed 0, the shipped APM; a short empty room."""
    return [Case("start", "walking", 0, 0, QUICK_FRAME_SETS, apm="shipped"),
            Case("empty", "walking", 0, 0, None, apm="shipped", quick=True)]


# ------------------------------------------------------------------ sequences and models


def case_root(case: Case, cache_dir: str | Path | None = None) -> Path:
    """Dataset root of the case's sequence: the accuracy bench's, or one with absence."""
    if case.kind == "start":
        return sequence_root(case.sequence, cache_dir)
    from hppf_ros.data.synth.cache import DEFAULT_SEED, cached_sequence
    from hppf_ros.data.synth.writer import SynthParams

    clip, start_s, seconds = SEQUENCES[case.sequence]
    if case.kind == "return":
        window = ABSENCE[case.sequence]
    elif case.quick:
        seconds = QUICK_EMPTY_SECONDS
        window = (0.0, seconds)
    else:
        from hppf_ros.data.clips import load_clip

        window = (0.0, float(seconds if seconds is not None else load_clip(clip).seconds))
    params = SynthParams(start_s=start_s, seconds=seconds, absent_s=(window,))
    return cached_sequence(clip, params, DEFAULT_SEED, cache_dir)


def case_model(case: Case, cache_dir: str | Path | None = None,
               log: Callable[[str], None] = print) -> Any:
    """The motion model of a case: held out from its clip (C = 80, D = 3), or shipped."""
    if case.apm == "shipped":
        from hppf_ros.motion import load_default

        return load_default()
    from hppf_ros.bench.training import heldout_apm

    return heldout_apm(DEFAULT_C, DEFAULT_D, SEQUENCES[case.sequence][0], cache_dir=cache_dir,
                       log=log)


def _config(seed: int) -> Any:
    from hppf_ros.config import TrackerConfig

    config = TrackerConfig(seed=seed, algorithm="hppf")
    config.particles = DEFAULT_P
    config.motion.clusters, config.motion.length = DEFAULT_C, DEFAULT_D
    return config


# ------------------------------------------------------------------ one run without ground truth


@dataclasses.dataclass
class AutoRun:
    """A run that got no ground truth: per frame set its event, error and detection time.

    ``errors_mm[i]``: mean 3D error of frame set ``i``'s estimate (NaN: no estimate, or no
    ground truth to score it); ``detection_s`` / ``empty_detection_s``: the wall time (s)
    of every attempt on a frame set with / without the subject (an empty room has no
    hull blob, so its attempts end early); ``heading_waits``: attempts that saw a person
    but waited for them to move (the session's heading from motion) and scored nothing.
    ``shapes``: per detected body, ``detected`` (its BodyShape), ``refined`` (BodyShape or
    None), ``scale`` and ``seconds_per_set`` of the refinement (``detect.shape_refine``).
    """

    events: list[str]
    sources: list[str]
    body_ids: list[str]
    errors_mm: np.ndarray
    detection_s: list[float]
    empty_detection_s: list[float]
    heading_waits: int
    track_losses: int
    seconds: float
    #: per detected body: its detected shape and, once refined, the refined one
    shapes: list[dict[str, Any]] = dataclasses.field(default_factory=list)


def run_auto(sequence: Any, frames: Sequence[int], config: Any, apm: Any,
             shape_settings: Any = None) -> AutoRun:
    """Track ``frames`` of ``sequence`` from the images alone (auto init, re-acquisition).

    Each frame set's ground truth is taken off before the session sees it and only
    scores the estimate afterwards. ``shape_settings``: the session's
    ``ShapeRefineSettings`` (None: its default).
    """
    from hppf_ros import pipeline
    from hppf_ros.evaluate.metrics import error_3d

    session = build_session(config, sequence, apm, init_source="auto",
                            reacquire=True)   # the node's policy
    if shape_settings is not None:
        session.shape_settings = shape_settings
    truths: list[np.ndarray | None] = []
    detection_s: list[float] = []
    empty_s: list[float] = []
    attempts = heading_waits = refinements = 0
    shapes: list[dict[str, Any]] = []

    def frame_sets() -> Iterator[Any]:
        for f in frames:
            fs = sequence.frame_set(f)
            truths.append(fs.ground_truth)
            yield dataclasses.replace(fs, ground_truth=None)

    def on_step(step: Any) -> None:
        nonlocal attempts, heading_waits, refinements
        if step.event == "initialised" and step.source == "detection":
            shapes.append({"detected": session.tracker.shape, "refined": None, "scale": None,
                           "seconds_per_set": None})
        if session.counters.shape_refinements > refinements and shapes:
            refinements = session.counters.shape_refinements
            r = session.shape_refinement
            shapes[-1].update(refined=r.shape, scale=r.scale,
                              seconds_per_set=r.seconds / max(r.frame_sets, 1))
        if session.counters.detections > attempts:
            attempts = session.counters.detections
            if step.reason == "detection.heading":   # hull only: no pose was scored
                heading_waits += 1
            elif truths[-1] is None:   # nobody there (or no ground truth to tell)
                empty_s.append(float(session.counters.detection_seconds))
            else:
                detection_s.append(float(session.counters.detection_seconds))

    result = pipeline.run(session, frame_sets(), on_step)
    errors = np.full(len(result.steps), np.nan)
    for i, (step, truth) in enumerate(zip(result.steps, truths, strict=True)):
        if step.estimate is not None and truth is not None:
            errors[i] = float(error_3d(truth, step.estimate.joints15).per_frame[0])
    return AutoRun([s.event for s in result.steps], [s.source for s in result.steps],
                   [s.body_id for s in result.steps], errors, detection_s, empty_s, heading_waits,
                   session.counters.track_losses, result.seconds, shapes)


def true_shape(sequence: Any) -> Any:
    """The subject's shape fitted to every tracked frame set's ground truth (scoring only)."""
    from hppf_ros.model.fit import fit_shape

    truths = [sequence.frame_set(f).ground_truth for f in tracking_frames(sequence)]
    return fit_shape(np.stack([t for t in truths if t is not None]))


def shape_errors(shapes: Sequence[dict[str, Any]], truth: Any) -> dict[str, Any]:
    """The first detected body's shape against ``truth``: bone errors (mm), before and after.

    ``detected_mm`` / ``refined_mm``: signed bone length errors by part (``fit.shape_error_mm``;
    ``refined_mm`` None when no refinement finished); ``scale`` and ``seconds_per_set`` of
    the refinement.
    """
    from hppf_ros.model.fit import shape_error_mm

    if not shapes:
        return {"detected_mm": None, "refined_mm": None, "scale": None, "seconds_per_set": None}
    first = shapes[0]

    def errors(shape: Any) -> dict[str, float] | None:
        return None if shape is None else {k: round(v, 1)
                                           for k, v in shape_error_mm(shape, truth).items()}

    return {"detected_mm": errors(first["detected"]), "refined_mm": errors(first["refined"]),
            "scale": None if first["scale"] is None else round(first["scale"], 4),
            "seconds_per_set": (None if first["seconds_per_set"] is None
                                else round(first["seconds_per_set"], 4))}


def lock_index(errors_mm: np.ndarray, first: int = 0) -> int | None:
    """Index of the first frame set from ``first`` whose error is below ``LOCK_MM``."""
    hits = np.flatnonzero(np.asarray(errors_mm[first:]) < LOCK_MM)
    return int(hits[0]) + first if hits.size else None


def _mean(values: Any) -> float | None:
    v = np.asarray([x for x in values if x is not None], dtype=float)
    v = v[np.isfinite(v)]
    return round(float(v.mean()), 2) if v.size else None


def _round(values: Any) -> list[float | None]:
    return [None if not math.isfinite(x) else round(float(x), 2) for x in values]


# ------------------------------------------------------------------ the three kinds


def run_case(case: Case, cache_dir: str | Path | None = None,
             shape_settings: Any = None) -> dict[str, Any]:
    """Run one case; a JSON-ready dict (the case's fields + its measurements).

    ``shape_settings``: the sessions' shape refinement (None: the session's default).
    """
    sequence = open_sequence(case_root(case, cache_dir))
    apm = case_model(case, cache_dir)
    config = _config(case.seed)
    out: dict[str, Any] = dataclasses.asdict(case)
    out["key"] = case.key
    if case.kind == "start":
        out.update(_start(case, sequence, config, apm, shape_settings))
    elif case.kind == "empty":
        out.update(_empty(case, sequence, config, apm, shape_settings))
    elif case.kind == "return":
        out.update(_return(case, sequence, config, apm, shape_settings))
    else:
        raise ValueError(f"case kind: expected start, empty or return, got {case.kind!r}")
    return out


def _start(case: Case, sequence: Any, config: Any, apm: Any,
           shape_settings: Any = None) -> dict[str, Any]:
    from hppf_ros.bench.run import track

    every = tracking_frames(sequence)
    stop = None if case.frame_sets is None else case.start + case.frame_sets
    frames = every[case.start:stop]
    auto = run_auto(sequence, frames, config, apm, shape_settings)
    lock = lock_index(auto.errors_mm)
    # the same frames and seed, started at the first frame set's ground truth
    reference = track(sequence, _config(case.seed), frames, apm=apm).scores().abs_mm
    gt_errors = np.concatenate([[np.nan], np.asarray(reference, float)])
    after = slice(lock + 1, None) if lock is not None else slice(0, 0)
    auto_after, gt_after = auto.errors_mm[after], gt_errors[after]
    both = np.isfinite(auto_after) & np.isfinite(gt_after)
    auto_mean = _mean(auto_after[both])
    gt_mean = _mean(gt_after[both])
    return {
        "frames": [int(f) for f in frames],
        "locked": lock is not None and lock < LOCK_WITHIN,
        "frame_sets_to_lock": None if lock is None else lock + 1,
        "first_estimate_mm": _mean(auto.errors_mm[np.isfinite(auto.errors_mm)][:1]),
        "error_after_lock_mm": auto_mean,
        "gt_error_after_lock_mm": gt_mean,
        "error_ratio": (round(auto_mean / gt_mean, 3)
                        if auto_mean is not None and gt_mean else None),
        "after_lock_without_estimate": int(np.sum(~np.isfinite(auto_after))),
        "shape": shape_errors(auto.shapes, true_shape(sequence)),
        "after_lock_over_lock_mm": int(np.sum(auto_after >= LOCK_MM)),
        "per_frame_mm": _round(auto.errors_mm),
        "gt_per_frame_mm": _round(gt_errors),
        "events": auto.events,
        "initialisations": auto.events.count("initialised"),
        "track_losses": auto.track_losses,
        "detection_s": [round(s, 4) for s in auto.detection_s],
        "empty_detection_s": [round(s, 4) for s in auto.empty_detection_s],
        "heading_waits": auto.heading_waits,
        "seconds": round(auto.seconds, 2),
    }


def _empty(case: Case, sequence: Any, config: Any, apm: Any,
           shape_settings: Any = None) -> dict[str, Any]:
    frames = sequence.frame_ids[case.start:]
    if case.frame_sets is not None:
        frames = frames[:case.frame_sets]
    auto = run_auto(sequence, frames, config, apm, shape_settings)
    return {
        "frames": [int(f) for f in frames],
        "frame_sets": len(frames),
        "false_detections": auto.events.count("initialised"),
        "frame_sets_with_estimate": sum(e != "skipped" for e in auto.events),
        "detection_s": [round(s, 4) for s in auto.detection_s],
        "empty_detection_s": [round(s, 4) for s in auto.empty_detection_s],
        "heading_waits": auto.heading_waits,
        "seconds": round(auto.seconds, 2),
    }


def _return(case: Case, sequence: Any, config: Any, apm: Any,
            shape_settings: Any = None) -> dict[str, Any]:
    from hppf_ros.data.humaneva.sync import VIDEO_RATE_HZ

    frames = tracking_frames(sequence)
    a, b = ABSENCE[case.sequence]
    times = (np.asarray(frames) - 1) / VIDEO_RATE_HZ
    gone = int(np.searchsorted(times, a - 1e-9))
    back = int(np.searchsorted(times, b - 1e-9))   # first frame set with the subject again
    auto = run_auto(sequence, frames, config, apm, shape_settings)
    lock = lock_index(auto.errors_mm, back)
    before = lock_index(auto.errors_mm[:gone])
    during = auto.events[gone:back]
    return {
        "frames": [int(f) for f in frames],
        "absent_s": [a, b],
        "absent_frame_sets": [gone, back],
        "locked_before": before is not None,
        "estimates_while_absent": sum(e != "skipped" for e in during),
        "searching_at_return": auto.events[back - 1] == "skipped" if back > 0 else True,
        "frame_sets_to_relock": None if lock is None else lock - back + 1,
        "reacquired": lock is not None and lock - back < REACQUIRE_WITHIN,
        "new_body": (lock is not None and gone > 0
                     and auto.body_ids[lock] != auto.body_ids[gone - 1]),
        "per_frame_mm": _round(auto.errors_mm),
        "events": auto.events,
        "track_losses": auto.track_losses,
        "detection_s": [round(s, 4) for s in auto.detection_s],
        "empty_detection_s": [round(s, 4) for s in auto.empty_detection_s],
        "heading_waits": auto.heading_waits,
        "seconds": round(auto.seconds, 2),
    }


# ------------------------------------------------------------------ summary and goals


def summarise(runs: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Per kind (and per sequence for starts): the rates and means the goals are about."""
    starts = [r for r in runs if r["kind"] == "start"]
    empties = [r for r in runs if r["kind"] == "empty"]
    returns = [r for r in runs if r["kind"] == "return"]

    def start_summary(rs: Sequence[dict[str, Any]]) -> dict[str, Any]:
        locked = [r for r in rs if r["locked"]]
        to_lock = [r["frame_sets_to_lock"] for r in rs if r["frame_sets_to_lock"] is not None]
        ratios = [r["error_ratio"] for r in locked if r["error_ratio"] is not None]
        return {
            "cases": len(rs), "locked": len(locked),
            "lock_rate": round(len(locked) / len(rs), 3) if rs else None,
            "frame_sets_to_lock_mean": _mean(to_lock),
            "frame_sets_to_lock_max": max(to_lock) if to_lock else None,
            "never_locked": sum(r["frame_sets_to_lock"] is None for r in rs),
            "first_estimate_mm_mean": _mean(r["first_estimate_mm"] for r in rs),
            "error_after_lock_mm": _mean(r["error_after_lock_mm"] for r in locked),
            "gt_error_after_lock_mm": _mean(r["gt_error_after_lock_mm"] for r in locked),
            "error_ratio_mean": _mean(ratios),
            "error_ratio_max": max(ratios) if ratios else None,
            "after_lock_over_lock_mm": sum(r["after_lock_over_lock_mm"] for r in locked),
            "after_lock_frame_sets": sum(len(r["per_frame_mm"]) - r["frame_sets_to_lock"]
                                         for r in locked),
        }

    by_sequence = {name: start_summary([r for r in starts if r["sequence"] == name])
                   for name in dict.fromkeys(r["sequence"] for r in starts)}
    relock = [r["frame_sets_to_relock"] for r in returns if r["frame_sets_to_relock"]]
    return {
        "start": start_summary(starts),
        "start_by_sequence": by_sequence,
        "shape": shape_summary(starts),
        "empty": {
            "sequences": len(empties),
            "frame_sets": sum(r["frame_sets"] for r in empties),
            "false_detections": sum(r["false_detections"] for r in empties),
            "frame_sets_with_estimate": sum(r["frame_sets_with_estimate"] for r in empties),
        },
        "return": {
            "cases": len(returns),
            "reacquired": sum(r["reacquired"] for r in returns),
            "reacquire_rate": (round(sum(r["reacquired"] for r in returns) / len(returns), 3)
                               if returns else None),
            "frame_sets_to_relock_mean": _mean(relock),
            "frame_sets_to_relock_max": max(relock) if relock else None,
            "searching_at_return": sum(r["searching_at_return"] for r in returns),
            "estimates_while_absent": sum(r["estimates_while_absent"] for r in returns),
            "new_body": sum(r["new_body"] for r in returns),
        },
        "detection": _times(s for r in runs for s in r["detection_s"]),
        "detection_empty": _times(s for r in runs for s in r["empty_detection_s"]),
    }


def shape_summary(starts: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """Mean absolute bone error (mm) of the detected shapes and, where refined, the refined.

    ``detected_mm`` over every start with a detection; ``refined_mm`` and ``by_part``
    (detected, refined) over the starts whose refinement finished, so that those two
    compare the same bodies.
    """
    shapes = [r["shape"] for r in starts if r.get("shape") and r["shape"]["detected_mm"]]
    both = [sh for sh in shapes if sh["refined_mm"]]
    out: dict[str, Any] = {
        "cases": len(shapes), "refined_cases": len(both),
        "detected_mm": _mean(abs(v) for sh in shapes for v in sh["detected_mm"].values()),
        "refined_mm": None, "by_part": {}, "scale_mean": None, "seconds_per_set_mean": None}
    if shapes:
        out["by_part"] = {part: [_mean(abs(sh["detected_mm"][part]) for sh in shapes), None]
                          for part in shapes[0]["detected_mm"]}
    if both:
        out["refined_mm"] = _mean(abs(v) for sh in both for v in sh["refined_mm"].values())
        for part, pair in out["by_part"].items():
            pair[:] = [_mean(abs(sh[k][part]) for sh in both)
                       for k in ("detected_mm", "refined_mm")]
        out["scale_mean"] = round(float(np.mean([sh["scale"] for sh in both])), 4)
        out["seconds_per_set_mean"] = round(float(np.mean([sh["seconds_per_set"]
                                                           for sh in both])), 3)
    return out


def _times(seconds: Any) -> dict[str, Any]:
    v = np.fromiter(seconds, float)
    if not v.size:
        return {"attempts": 0, "mean_s": None, "p95_s": None, "max_s": None}
    return {"attempts": int(v.size), "mean_s": round(float(v.mean()), 3),
            "p95_s": round(float(np.percentile(v, 95)), 3), "max_s": round(float(v.max()), 3)}


def goals(summary: dict[str, Any]) -> list[dict[str, Any]]:
    """The issue's goals that this bench measures, met or not, with the gap."""
    out = []
    st, em, rt, dt = (summary["start"], summary["empty"], summary["return"],
                      summary["detection"])
    if st["cases"]:
        rate = st["lock_rate"]
        out.append({"goal": f"lock (< {LOCK_MM:.0f} mm) within {LOCK_WITHIN} frame sets",
                    "target": f">= {GOAL_LOCK_RATE:.0%} of starts",
                    "reached": f"{rate:.1%} ({st['locked']}/{st['cases']})",
                    "met": rate >= GOAL_LOCK_RATE,
                    "gap": f"{max(0.0, GOAL_LOCK_RATE - rate):.1%}"})
        ratio = st["error_ratio_mean"]
        out.append({"goal": "mean error after lock vs the ground-truth start (same seed)",
                    "target": f"<= {GOAL_ERROR_RATIO:.2f} x",
                    "reached": "no locked start" if ratio is None else
                    f"{ratio:.3f} x ({st['error_after_lock_mm']} vs "
                    f"{st['gt_error_after_lock_mm']} mm)",
                    "met": ratio is not None and ratio <= GOAL_ERROR_RATIO,
                    "gap": None if ratio is None else f"{max(0.0, ratio - GOAL_ERROR_RATIO):.3f}"})
    if em["sequences"]:
        out.append({"goal": "false detections in empty rooms",
                    "target": "0 over >= 200 frame sets",
                    "reached": f"{em['false_detections']} over {em['frame_sets']} frame sets",
                    "met": em["false_detections"] == 0 and em["frame_sets"] >= 200,
                    "gap": f"{em['false_detections']} detections, "
                           f"{max(0, 200 - em['frame_sets'])} frame sets short"})
    if rt["cases"]:
        rate = rt["reacquire_rate"]
        out.append({"goal": f"re-acquired within {REACQUIRE_WITHIN} frame sets of the return",
                    "target": f">= {GOAL_REACQUIRE_RATE:.0%} of returns",
                    "reached": f"{rate:.1%} ({rt['reacquired']}/{rt['cases']})",
                    "met": rate >= GOAL_REACQUIRE_RATE,
                    "gap": f"{max(0.0, GOAL_REACQUIRE_RATE - rate):.1%}"})
    if dt["attempts"]:
        out.append({"goal": "one detection attempt with the subject in view, 4 cameras (p95)",
                    "target": f"<= {GOAL_DETECTION_S:.0f} s",
                    "reached": f"mean {dt['mean_s']} s, p95 {dt['p95_s']} s, max {dt['max_s']} s "
                               f"({dt['attempts']} attempts)",
                    "met": dt["p95_s"] <= GOAL_DETECTION_S,
                    "gap": f"{max(0.0, dt['p95_s'] - GOAL_DETECTION_S):.3f} s"})
    return out


def run_init(cases: Sequence[Case], jobs: int = 1, cache_dir: str | Path | None = None,
             log: Callable[[str], None] = print, shape_settings: Any = None
             ) -> dict[str, Any]:
    """Run every case (in ``jobs`` processes); the JSON document (runs, summary, goals).

    ``shape_settings``: every session's ``ShapeRefineSettings`` (None: the default).
    """
    started = time.perf_counter()
    for case in {(c.kind, c.sequence, c.quick): c for c in cases}.values():
        t0 = time.perf_counter()
        root = case_root(case, cache_dir)   # rendered once, before parallel runs share it
        log(f"{case.kind} {case.sequence}: {root} ({time.perf_counter() - t0:.1f} s)")
    for case in {(c.sequence, c.apm): c for c in cases}.values():
        case_model(case, cache_dir, log)
    runs: dict[str, dict[str, Any]] = {}

    def record(i: int, r: dict[str, Any]) -> None:
        runs[r["key"]] = r
        log(f"[{i}/{len(cases)}] {r['key']}: " + ", ".join(
            f"{k} {r[k]}" for k in ("frame_sets_to_lock", "error_ratio", "false_detections",
                                    "frame_sets_to_relock") if k in r))

    if jobs > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(run_case, c, cache_dir, shape_settings) for c in cases]
            for i, fut in enumerate(futures, 1):
                record(i, fut.result())
    else:
        for i, c in enumerate(cases, 1):
            record(i, run_case(c, cache_dir, shape_settings))
    ordered = [runs[c.key] for c in cases]
    summary = summarise(ordered)
    quick = all(c.apm == "shipped" for c in cases)
    return {"mode": "quick" if quick else "full", "machine": machine_info(),
            "note": ("shipped APM (trained on all shipped clips, the test clip included)"
                     if quick else "APM C=80 D=3 trained on every shipped clip except the "
                                   "test clip"),
            "settings": {"particles": DEFAULT_P, "cameras": 4, "lock_mm": LOCK_MM,
                         "lock_within": LOCK_WITHIN, "reacquire_within": REACQUIRE_WITHIN,
                         "absence_s": {k: list(v) for k, v in ABSENCE.items()}},
            "seconds": round(time.perf_counter() - started, 1),
            "runs": ordered, "summary": summary, "goals": goals(summary)}


def markdown_report(result: dict[str, Any]) -> str:
    """The summary and the goals as Markdown tables."""
    from hppf_ros.bench.report import markdown_table

    s = result["summary"]

    def pair(*values: Any) -> str:
        return " / ".join("–" if v is None else str(v) for v in values)

    lines = [f"# hppf bench init ({result['mode']})", "", result["note"] + ".", ""]
    rows = []
    for name, st in {"all": s["start"], **s["start_by_sequence"]}.items():
        rows.append([name, st["cases"], st["lock_rate"], st["frame_sets_to_lock_mean"],
                     st["frame_sets_to_lock_max"], st["first_estimate_mm_mean"],
                     st["error_after_lock_mm"], st["gt_error_after_lock_mm"],
                     st["error_ratio_mean"],
                     pair(st["after_lock_over_lock_mm"], st["after_lock_frame_sets"])])
    lines += ["## Starts without ground truth", "", markdown_table(
        ["sequence", "starts", "lock rate", "frame sets to lock (mean)", "(max)",
         "first estimate mm", "error after lock mm", "GT start mm", "ratio",
         f"after lock >= {LOCK_MM:.0f} mm / frame sets"], rows), ""]
    sh = s.get("shape")
    if sh and sh["cases"]:
        refined = ("not refined" if not sh["refined_cases"] else
                   f"{sh['refined_mm']} mm refined over the {sh['refined_cases']} refined "
                   f"(mean scale {sh['scale_mean']}, {sh['seconds_per_set_mean']} s of "
                   f"scoring per frame set)")
        lines += ["## Body shape against the true bone lengths", "",
                  f"Mean absolute bone length error over {sh['cases']} detected starts: "
                  f"{sh['detected_mm']} mm as detected; {refined}.", "", markdown_table(
                      ["bone", "detected mm", "refined mm"],
                      [[part, *v] for part, v in sh["by_part"].items()]), ""]
    em, rt, dt, de = s["empty"], s["return"], s["detection"], s["detection_empty"]
    lines += ["## Empty rooms, returns, detection time", "", markdown_table(
        ["measure", "value"],
        [["empty-room frame sets", em["frame_sets"]],
         ["false detections", em["false_detections"]],
         ["return cases", rt["cases"]],
         [f"re-acquired within {REACQUIRE_WITHIN}", rt["reacquired"]],
         ["frame sets to relock (mean / max)",
          pair(rt["frame_sets_to_relock_mean"], rt["frame_sets_to_relock_max"])],
         ["searching when the subject returned", rt["searching_at_return"]],
         ["estimates while the subject was absent", rt["estimates_while_absent"]],
         ["detection attempts, subject in view", dt["attempts"]],
         ["detection s, subject in view (mean / p95 / max)",
          pair(dt["mean_s"], dt["p95_s"], dt["max_s"])],
         ["detection s, empty room (mean / p95 / max)",
          pair(de["mean_s"], de["p95_s"], de["max_s"])]]),
        "", "## Goals", "", markdown_table(
            ["goal", "target", "reached", "met", "gap"],
            [[g["goal"], g["target"], g["reached"], "yes" if g["met"] else "**no**", g["gap"]]
             for g in result["goals"]]), ""]
    return "\n".join(lines)
