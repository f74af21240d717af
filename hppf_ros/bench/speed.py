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

"""``hppf bench speed``: milliseconds per frame of the real tracker, per configuration.

Each configuration (particles x cameras x algorithm) tracks the default synthetic sequence
(``cmu_07_01_walk``, four 656x490 cameras) in a **fresh subprocess**, so that its peak
resident memory (``VmHWM``: ``machine.peak_rss_mb``) is its own and no configuration
inherits another's warm caches (a warm-up subprocess first fills numba's on-disk cache
of compiled loops: :func:`run_speed`). Per configuration: median and 95th percentile of
the per-frame time, total and per stage (observation, motion, likelihood, resampling,
estimate), likelihood evaluations per second and peak RSS. The first tracked frame is left
out of the statistics when at least three are tracked (one-off allocations and caches warm
up there).

Baseline, measured in the same run: the paper's own unoptimised program (65 ms per
particle per frame with four views on a 2.4 GHz Pentium 4, 13 s per frame at 200
particles) cannot run here. The runnable stand-in chosen is **the same tracker with the
likelihood evaluated one particle at a time** (:class:`UnbatchedLikelihood`: every
likelihood call the filter makes is split into one call per particle). It isolates what
the reference implementation lacked and what this one is built on: batching the
likelihood over particles. Everything else (observation, motion model, resampling,
filter schedule, data) is identical, so the ratio measures batching alone on this machine.
The SIR filter at an equal budget was rejected as a baseline: it runs the same batched
code, so its ratio would compare schedules, not implementations. The baseline runs few
frames (it is slow by design) at the paper's configuration, 200 particles x 4 cameras.

The ratio to the paper is reported as well, with the obvious caveat that it mixes 2007
hardware with today's. Targets (issue 14; hppf, 4 cameras): median <= 28 ms at 200
particles (0.8 x the 35 ms of a serial C++ annealed particle filter on the same
sequence), <= 80 ms at 1000 (the accuracy of 1000 particles at 12 frame sets per
second); peak RSS <= 500 MB in every configuration.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import subprocess
import sys
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from hppf_ros.bench.machine import machine_info, peak_rss_mb
from hppf_ros.estimate import TIMING_STAGES

#: The paper's speed: ms per frame per particle with four views (hppf.md section 6).
PAPER_MS_PER_PARTICLE_4VIEWS = 65.0
PAPER_PARTICLES = 200
PAPER_MS_PER_FRAME = 13000.0
TARGETS: dict[str, float] = {"median_ms_200x4": 28.0, "median_ms_1000x4": 80.0,
                             "peak_rss_mb": 500.0}
BASELINE_FRAMES = 3
WORKER_MARK = "HPPF-SPEED-RESULT "


@dataclasses.dataclass(frozen=True)
class SpeedCase:
    """One configuration to time; ``unbatched`` selects the per-particle baseline."""

    particles: int
    cameras: int
    algorithm: str = "hppf"
    frames: int = 20
    unbatched: bool = False
    seed: int = 0


class UnbatchedLikelihood:
    """The tracker's likelihood, asked one particle at a time (the speed baseline).

    Wraps any likelihood object: every method called with a ``(P, 24)`` particle array as
    its first argument is called ``P`` times on ``(1, 24)`` slices and the results stacked,
    so the numbers are the batched ones (up to float rounding) and only the batching is
    removed. Other attributes pass through.
    """

    def __init__(self, inner: Any) -> None:
        self._inner = inner

    def __getattr__(self, name: str) -> Any:
        attr = getattr(self._inner, name)
        if not callable(attr):
            return attr

        def per_particle(*args: Any, **kwargs: Any) -> Any:
            if not args or not isinstance(args[0], np.ndarray) or args[0].ndim != 2:
                return attr(*args, **kwargs)
            rows = [attr(args[0][i:i + 1], *args[1:], **kwargs) for i in range(len(args[0]))]
            return np.concatenate([np.asarray(r) for r in rows], axis=0)

        return per_particle


class ReleasingSequence:
    """A sequence whose frame sets let go of their images once the next one is read.

    The bench's run keeps every step with its frame set (``pipeline.TrackResult``), and
    four 656x490 RGB images are 3.9 MB a frame set: at 40 frames 150 MB of the peak RSS was
    the bench's own record, growing with ``--frames``, not the tracker's (measured: 435,
    473 and 511 MB at 10, 20 and 30 frames of 200 x 4). A frame set's images are done with
    when the next is read (its step has run); the views keep their names and cameras, the
    scores need only the ground truth. Everything else passes through.
    """

    def __init__(self, inner: Any) -> None:
        self._inner = inner
        self._last: Any = None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)

    def frame_set(self, frame: int) -> Any:
        """The inner sequence's frame set; the previous one's images released."""
        if self._last is not None:
            for view in self._last.views:
                view.image = _RELEASED
        self._last = self._inner.frame_set(frame)
        return self._last


_RELEASED = np.zeros((0, 0, 3), np.uint8)
_RELEASED.flags.writeable = False


def _unbatch(tracker: Any) -> None:
    tracker.filter.likelihood = UnbatchedLikelihood(tracker.filter.likelihood)


def _stats(values: np.ndarray) -> dict[str, float]:
    return {"median": round(float(np.median(values)), 3),
            "p95": round(float(np.percentile(values, 95)), 3),
            "mean": round(float(np.mean(values)), 3)}


def measure(case: SpeedCase, root: str | None = None) -> dict[str, Any]:
    """Time one configuration in this process (the worker of :func:`run_case`)."""
    from hppf_ros.bench.run import open_sequence, score, track, tracking_frames
    from hppf_ros.config import TrackerConfig
    from hppf_ros.data.synth.cache import default_sequence

    seq_root = root if root is not None else default_sequence()
    probe = open_sequence(seq_root)
    if case.cameras < 1 or case.cameras > len(probe.camera_names):
        raise ValueError(f"cameras: the default sequence has {len(probe.camera_names)} "
                         f"cameras, asked for {case.cameras}")
    sequence = open_sequence(seq_root, cameras=probe.camera_names[:case.cameras])
    frames = tracking_frames(sequence, case.frames)
    config = TrackerConfig(seed=case.seed, particles=case.particles, algorithm=case.algorithm)
    run = track(ReleasingSequence(sequence), config, frames,
                prepare=_unbatch if case.unbatched else None)
    keep = slice(1, None) if len(run.tracked) >= 3 else slice(None)
    total = run.stage_array("total")[keep]
    likelihood = run.stage_array("likelihood")[keep]
    part_evals = np.array([e.get("part", 0) for e in run.evaluations], float)[keep]
    scored = score(run)
    return {
        "particles": case.particles, "cameras": case.cameras, "algorithm": case.algorithm,
        "unbatched": case.unbatched, "frames": len(run.tracked), "frames_timed": int(total.size),
        "median_ms": round(float(np.median(total)), 3),
        "p95_ms": round(float(np.percentile(total, 95)), 3),
        "stages_ms": {s: _stats(run.stage_array(s)[keep]) for s in TIMING_STAGES},
        "evaluations_per_frame": {k: float(np.mean([e.get(k, 0) for e in run.evaluations]))
                                  for k in ("part", "body")},
        "evaluations_per_s": round(float(part_evals.sum() / (total.sum() / 1e3)), 1),
        "likelihood_evaluations_per_s": round(
            float(part_evals.sum() / max(likelihood.sum() / 1e3, 1e-9)), 1),
        "error_3d_abs_mm": scored["error_3d_abs_mm"],
        "peak_rss_mb": peak_rss_mb(),
    }


def run_case(case: SpeedCase, isolate: bool = True, root: str | None = None) -> dict[str, Any]:
    """One configuration, in a fresh ``python -m hppf_ros.bench.speed`` unless not ``isolate``."""
    if not isolate:
        return measure(case, root)
    cmd = [sys.executable, "-m", "hppf_ros.bench.speed", json.dumps(dataclasses.asdict(case))]
    if root is not None:
        cmd.append(str(root))
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    for line in reversed(proc.stdout.splitlines()):
        if line.startswith(WORKER_MARK):
            return json.loads(line[len(WORKER_MARK):])
    raise RuntimeError(f"speed worker for {case} failed (exit {proc.returncode}):\n"
                       f"{proc.stderr[-3000:]}")


def _target(value: float | None, limit: float) -> dict[str, Any]:
    return {"target": limit, "measured": value,
            "met": None if value is None else bool(value <= limit)}


def targets(results: Sequence[dict[str, Any]]) -> dict[str, Any]:
    """The speed and memory goals against what was measured (``met`` None: not measured)."""
    def median_at(p: int) -> float | None:
        for r in results:
            if r["algorithm"] == "hppf" and r["cameras"] == 4 and r["particles"] == p:
                return r["median_ms"]
        return None

    peak = max((r["peak_rss_mb"] for r in results), default=None)
    return {"median_ms_200x4": _target(median_at(200), TARGETS["median_ms_200x4"]),
            "median_ms_1000x4": _target(median_at(1000), TARGETS["median_ms_1000x4"]),
            "peak_rss_mb": _target(peak, TARGETS["peak_rss_mb"])}


def add_ratios(results: list[dict[str, Any]], baseline: dict[str, Any] | None) -> None:
    """Per result: speed-up over the baseline and over the paper (4 cameras only)."""
    for r in results:
        if baseline is not None and r["cameras"] == baseline["cameras"] \
                and r["particles"] == baseline["particles"] \
                and r["algorithm"] == baseline["algorithm"]:
            r["speedup_vs_baseline"] = round(baseline["median_ms"] / r["median_ms"], 2)
            r["likelihood_speedup_vs_baseline"] = round(
                baseline["stages_ms"]["likelihood"]["median"]
                / max(r["stages_ms"]["likelihood"]["median"], 1e-9), 2)
        if r["cameras"] == 4:
            paper = PAPER_MS_PER_PARTICLE_4VIEWS * r["particles"]
            r["paper_ms"] = paper
            r["speedup_vs_paper"] = round(paper / r["median_ms"], 1)


def warm_up_case(particles: Sequence[int], cameras: Sequence[int],
                 algorithms: Sequence[str]) -> SpeedCase:
    """The short run that compiles (or loads) every numba loop the configurations use.

    Enough particles for the threaded builds (``PARALLEL_MIN_PARTICLES``; the
    refinement's few poses use the serial ones) and the most cameras asked for (the
    batched projection needs two or more).
    """
    from hppf_ros.likelihood.jit import PARALLEL_MIN_PARTICLES

    return SpeedCase(max(PARALLEL_MIN_PARTICLES, min(particles)), max(cameras), algorithms[0],
                     frames=2)


def run_speed(particles: Sequence[int], cameras: Sequence[int], algorithms: Sequence[str],
              frames: int, baseline_frames: int = BASELINE_FRAMES, with_baseline: bool = True,
              isolate: bool = True, root: str | None = None,
              log: Callable[[str], None] = print) -> dict[str, Any]:
    """A warm-up, every configuration, then the unbatched baseline; the bench's JSON document.

    The warm-up (:func:`warm_up_case`, its own subprocess) fills numba's on-disk cache, so
    that every configuration measures the tracker as it runs from its second start on: a
    process that compiles the loops holds ~110 MB more at its peak (measured 547 against
    435 MB at 200 x 4) and its first frames wait for the compiler. Its peak RSS is
    reported as ``warm_up.peak_rss_mb``, the first-start memory after an installation or
    an edit of a compiled module.
    """
    results = []
    cases = [SpeedCase(p, c, a, frames) for a in algorithms for c in cameras for p in particles]
    warm = warm_up_case(particles, cameras, algorithms)
    log(f"warm-up: {warm.algorithm} {warm.particles} particles x {warm.cameras} cameras, "
        f"{warm.frames} frames (compiles numba's loops when its cache is cold) ...")
    warmed = run_case(warm, isolate, root)
    log(f"    peak {warmed['peak_rss_mb']:.0f} MB")
    for i, case in enumerate(cases):
        log(f"[{i + 1}/{len(cases)}] {case.algorithm} {case.particles} particles x "
            f"{case.cameras} cameras, {case.frames} frames ...")
        r = run_case(case, isolate, root)
        log(f"    median {r['median_ms']:.1f} ms, p95 {r['p95_ms']:.1f} ms, "
            f"peak {r['peak_rss_mb']:.0f} MB")
        results.append(r)
    baseline = None
    if with_baseline:
        base_case = SpeedCase(PAPER_PARTICLES, 4, "hppf", baseline_frames, unbatched=True)
        log(f"baseline: hppf {base_case.particles} x 4 cameras, likelihood one particle at a "
            f"time, {baseline_frames} frames ...")
        baseline = run_case(base_case, isolate, root)
        log(f"    median {baseline['median_ms']:.1f} ms")
    add_ratios(results, baseline)
    return {"machine": machine_info(), "results": results, "baseline": baseline,
            "warm_up": {"particles": warm.particles, "cameras": warm.cameras,
                        "peak_rss_mb": warmed["peak_rss_mb"]},
            "paper": {"ms_per_particle_4views": PAPER_MS_PER_PARTICLE_4VIEWS,
                      "ms_per_frame_200x4": PAPER_MS_PER_FRAME,
                      "hardware": "2.4 GHz Pentium 4, unoptimised"},
            "targets": targets(results)}


def _worker(argv: Sequence[str]) -> int:
    parser = argparse.ArgumentParser(prog="python -m hppf_ros.bench.speed",
                                     description="one speed configuration (internal worker)")
    parser.add_argument("case", help="SpeedCase as JSON")
    parser.add_argument("root", nargs="?", default=None, help="sequence root (default cache)")
    args = parser.parse_args(argv)
    case = SpeedCase(**json.loads(args.case))
    print(WORKER_MARK + json.dumps(measure(case, args.root)), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(_worker(sys.argv[1:]))
