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

"""``hppf bench accuracy``: the paper's experiments on synthetic sequences from shipped clips.

Sequences: ``cmu_07_01_walk`` (the default demo sequence), ``cmu_02_03_jog`` and 3 s of
``cmu_02_05_punch`` (the gesture/punching stand-in for HumanEva's Combo and Gestures),
each rendered once in the HumanEva-II layout (four 656x490 cameras, fixed sequence seed
0) and read back with the HumanEva reader. Tracking starts at the first frame's ground
truth and runs at 20 fps; the seeds vary the tracker only.

Experiments (hppf.md section 6; the paper's tables 1-4):

* ``motion``: HPPF, 200 particles, all cameras, walking; APM clusters C in {20, 60, 80,
  100} x length D in {3, 15, 25}, one model per setting, trained on every shipped clip but
  the test clip (:mod:`.training`);
* ``particles``: budgets of 50, 100, 200, 500, 1000 HPPF particles; the APF and SIR get as
  many particles as the same likelihood-evaluation budget buys
  (``filters.particles_for_budget``); C = 80, D = 3;
* ``cameras``: {C1 C2 C3}, {C1 C2}, {C1}, {C2} at budget 200, every filter;
* ``sequences``: walking, jogging, punching at budget 200, all cameras, every filter;
* ``imaging``: the HPPF at budget 200 on walking, jogging and punching, clean and with
  realistic imaging (``<sequence>+realistic``: shadow, blur, drift, shot noise, JPEG,
  docs/synthetic-imaging.md; background frames under the same effects);
* ``long``: the HPPF at budget 200 over full-length (>= 15 s) sequences, beside the
  ``sequences`` runs: ``walking-long`` (six CMU 07 walks in a row, each from the sample
  of its first 1.2 s that goes on with the previous walk's gait phase, turning round over
  the first second after each join so the walk stays in the room) and ``punching-long``
  (the whole 15.4 s punch clip);
* ``turn``: the HPPF at budget 200 on ``walking-turn``, the first two walks of
  ``walking-long`` joined the same way: one 180-degree turn over 1 s (up to 0.24 rad of
  heading per 20 fps frame, where the heading's diffusion is 0.05), the motion update's
  hardest case for the torso.

Every cell runs ``seeds`` seeds; the JSON keeps every run (per-frame errors, total and per
joint group) and the aggregate (mean and standard deviation over seeds of each run's mean).
Identical runs shared by two experiments are run once. The full run is long: every
finished run is appended to ``runs.jsonl`` in the output folder at once, and a rerun skips
runs already there (resumable); ``--jobs`` runs cells in parallel processes.

``--quick``: walking only, 10 tracked frames, one seed, the three filters at budget 200
with four cameras and the HPPF with {C1 C2}, using the shipped APM (trained on the test
clip too: a regression check of the tracker, not a held-out result). Well under two
minutes; ``test/test_bench_accuracy.py`` bounds its HPPF error.

Goals reported against: <= 30 mm mean 3D error on walking with four cameras and 200
particles (HPPF); the HPPF at least 20 % below the APF at that budget; no frame above 100 mm;
realistic imaging <= 1.15 x the clean error per sequence; full-length runs <= 1.2 x the
short ones, with no 2 s stretch above 80 mm (issue 15).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable, Iterable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros.bench.machine import machine_info

#: Test sequences: name -> (clip, start s, seconds or None = whole clip).
SEQUENCES: dict[str, tuple[str, float, float | None]] = {
    "walking": ("cmu_07_01_walk", 0.0, None),
    "jogging": ("cmu_02_03_jog", 0.0, None),
    "punching": ("cmu_02_05_punch", 2.0, 3.0),
}
#: How a walk is joined to the next: turn at each join in deg, spread over s of the next
#: clip, s of the next clip searched for the previous one's gait phase
#: (``data.clips.concatenate_clips``): the walker turns round and walks on in step.
WALK_JOIN = (180.0, 1.0, 1.2)
#: Sequences of whole shipped clips: name -> (clips played in a row, *join settings as in
#: :data:`WALK_JOIN`).
CLIP_SEQUENCES: dict[str, tuple[tuple[str, ...], float, float, float]] = {
    "walking-long": (("cmu_07_01_walk", "cmu_07_02_walk", "cmu_07_03_walk", "cmu_07_05_walk",
                      "cmu_07_06_walk", "cmu_07_07_walk"), *WALK_JOIN),
    "punching-long": (("cmu_02_05_punch",), 0.0, 0.0, 0.0),
    "walking-turn": (("cmu_07_01_walk", "cmu_07_02_walk"), *WALK_JOIN),
}
#: The full-length (>= 15 s) ones: the ``long`` experiment, its goals and plot.
LONG_SEQUENCES: tuple[str, ...] = ("walking-long", "punching-long")
#: The turning walk (the first join of ``walking-long``, 4.8 s): the ``turn`` experiment.
TURN_SEQUENCES: tuple[str, ...] = ("walking-turn",)
#: Suffix of a sequence name that renders it with realistic imaging.
REALISTIC = "+realistic"
ALL_CAMERAS = ("C1", "C2", "C3", "C4")
CAMERA_SETS = (("C1", "C2", "C3"), ("C1", "C2"), ("C1",), ("C2",))
CLUSTERS = (20, 60, 80, 100)
LENGTHS = (3, 15, 25)
BUDGETS = (50, 100, 200, 500, 1000)
ALGORITHMS = ("hppf", "apf", "sir")
DEFAULT_C, DEFAULT_D, DEFAULT_P = 80, 3, 200
GOAL_MM = 30.0
GOAL_APF_MARGIN = 0.20
GOAL_REALISTIC_RATIO = 1.15
GOAL_LONG_RATIO = 1.2
GOAL_STRETCH_MM = 80.0
#: Window of the worst-stretch measure, tracked frames (2 s at 20 fps).
STRETCH_FRAMES = 40
QUICK_FRAMES = 10


@dataclasses.dataclass(frozen=True)
class RunSpec:
    """One tracking run. ``budget``: HPPF-equivalent particles (equal evaluations).

    ``apm``: ``"heldout"`` (trained without the test clip, per C and D) or ``"shipped"``.
    ``frames``: tracked frames after the initialisation frame (None: the whole sequence).
    """

    sequence: str
    cameras: tuple[str, ...]
    algorithm: str
    budget: int
    clusters: int = DEFAULT_C
    length: int = DEFAULT_D
    seed: int = 0
    frames: int | None = None
    apm: str = "heldout"

    @property
    def key(self) -> str:
        """Stable identifier (the resume key)."""
        return (f"{self.sequence}|{'+'.join(self.cameras)}|{self.algorithm}|B{self.budget}|"
                f"C{self.clusters}|D{self.length}|s{self.seed}|f{self.frames}|{self.apm}")

    @property
    def camera_set(self) -> str:
        """``"C1 C2 C3"``."""
        return " ".join(self.cameras)


@dataclasses.dataclass
class Plan:
    """The experiments: name -> the runs whose seeds are aggregated into its cells."""

    mode: str
    experiments: dict[str, list[RunSpec]]

    def runs(self) -> list[RunSpec]:
        """Every distinct run, in plan order."""
        seen: dict[str, RunSpec] = {}
        for specs in self.experiments.values():
            for s in specs:
                seen.setdefault(s.key, s)
        return list(seen.values())


def full_plan(seeds: int = 3, frames: int | None = None) -> Plan:
    """The paper's four experiments (see the module docstring)."""
    if seeds < 1:
        raise ValueError(f"seeds: need at least 1, got {seeds}")
    S = range(seeds)
    walk = "walking"
    exps = {
        "motion": [RunSpec(walk, ALL_CAMERAS, "hppf", DEFAULT_P, C, D, s, frames)
                   for C in CLUSTERS for D in LENGTHS for s in S],
        "particles": [RunSpec(walk, ALL_CAMERAS, a, P, seed=s, frames=frames)
                      for P in BUDGETS for a in ALGORITHMS for s in S],
        "cameras": [RunSpec(walk, cams, a, DEFAULT_P, seed=s, frames=frames)
                    for cams in CAMERA_SETS for a in ALGORITHMS for s in S],
        "sequences": [RunSpec(q, ALL_CAMERAS, a, DEFAULT_P, seed=s, frames=frames)
                      for q in SEQUENCES for a in ALGORITHMS for s in S],
        "imaging": [RunSpec(q + cond, ALL_CAMERAS, "hppf", DEFAULT_P, seed=s, frames=frames)
                    for q in SEQUENCES for cond in ("", REALISTIC) for s in S],
        "long": [RunSpec(q, ALL_CAMERAS, "hppf", DEFAULT_P, seed=s)
                 for q in LONG_SEQUENCES for s in S],
        "turn": [RunSpec(q, ALL_CAMERAS, "hppf", DEFAULT_P, seed=s)
                 for q in TURN_SEQUENCES for s in S],
    }
    return Plan("full", exps)


def quick_plan(frames: int = QUICK_FRAMES) -> Plan:
    """A small regression subset: walking, ``frames`` frames, one seed, shipped APM."""
    run = dict(seed=0, frames=frames, apm="shipped")
    return Plan("quick", {
        "particles": [RunSpec("walking", ALL_CAMERAS, a, DEFAULT_P, **run) for a in ALGORITHMS],
        "cameras": [RunSpec("walking", ("C1", "C2"), "hppf", DEFAULT_P, **run)],
    })


# ------------------------------------------------------------------ running one spec


def test_clips(name: str) -> tuple[str, ...]:
    """The shipped clips a test sequence is made of (a held-out APM leaves them all out)."""
    base = name.removesuffix(REALISTIC)
    if base in SEQUENCES:
        return (SEQUENCES[base][0],)
    if base in CLIP_SEQUENCES:
        return CLIP_SEQUENCES[base][0]
    raise ValueError(f"sequence: expected one of {list(SEQUENCES) + list(CLIP_SEQUENCES)} "
                     f"(optionally +realistic), got {name!r}")


def sequence_root(name: str, cache_dir: str | Path | None = None) -> Path:
    """Dataset root of a test sequence (rendered once, then cached).

    Clean sequences have the parameters (hence the cache folders) they had before the
    realistic and long conditions existed.
    """
    from hppf_ros.data.synth.cache import DEFAULT_SEED, cached_sequence
    from hppf_ros.data.synth.imaging import ImagingParams
    from hppf_ros.data.synth.writer import SynthParams

    clips = test_clips(name)
    base = name.removesuffix(REALISTIC)
    imaging = ImagingParams() if name.endswith(REALISTIC) else None
    if base in SEQUENCES:
        clip, start, seconds = SEQUENCES[base]
        params = SynthParams() if (start, seconds) == (0.0, None) else \
            SynthParams(start_s=start, seconds=seconds)
    else:
        clip, params = clips[0], SynthParams()
        if len(clips) > 1:
            clip = str(joined_clip_path(base, cache_dir))
    return cached_sequence(clip, dataclasses.replace(params, imaging=imaging), DEFAULT_SEED,
                           cache_dir)


def joined_clip(name: str) -> Any:
    """The ``data.clips.Clip`` of a :data:`CLIP_SEQUENCES` entry, its clips joined."""
    from hppf_ros.data import clips as joining

    clips, turn_deg, turn_s, match_s = CLIP_SEQUENCES[name]
    return joining.concatenate_clips([joining.load_clip(c) for c in clips], name, turn_deg,
                                     turn_s, match_s)


def joined_clip_path(name: str, cache_dir: str | Path | None = None) -> Path:
    """:func:`joined_clip` saved once under the cache (the file the renderer reads).

    The file is named by a hash of what makes it: the clips, the join's settings and the
    code that joins them, so a change to any of them gives a new file.
    """
    from hppf_ros.data import clips as joining
    from hppf_ros.data.synth.cache import default_cache_dir

    key = hashlib.sha256(repr(CLIP_SEQUENCES[name]).encode()
                         + Path(joining.__file__).read_bytes()).hexdigest()[:12]
    path = (Path(cache_dir) if cache_dir is not None else default_cache_dir()) \
        / "clips" / f"{name}-{key}.npz"
    if not path.is_file():
        joining.save_clip(joined_clip(name), path)
    return path


def _heldout_without(clips: tuple[str, ...], clusters: int, length: int,
                     cache_dir: str | Path | None, log: Callable[[str], None]) -> Any:
    """An APM trained on every shipped clip but all of ``clips`` (cached like heldout_apm)."""
    from hppf_ros.bench.training import (
        PCA_COMPONENTS,
        RATE_HZ,
        fitted_clips,
        training_dir,
    )
    from hppf_ros.motion import ActionPrimitiveModel
    from hppf_ros.motion.training import train_model

    path = training_dir(cache_dir) / f"apm-C{clusters}-D{length}-s0-without-" \
        f"{'+'.join(c.removeprefix('cmu_') for c in clips)}.npz"
    if path.is_file():
        return ActionPrimitiveModel.load(path)
    fits = [f for f in fitted_clips(clips[0], cache_dir, log) if f.name not in clips]
    log(f"training APM C={clusters} D={length} on {len(fits)} clips (without {clips})")
    model = train_model(fits, clusters, length, 0, RATE_HZ, PCA_COMPONENTS)
    tmp = path.with_name(f".{path.stem}.partial.npz")
    model.save(tmp)
    tmp.replace(path)
    return model


def model_for(spec: RunSpec, cache_dir: str | Path | None = None,
              log: Callable[[str], None] = print) -> Any:
    """The APM a run uses."""
    if spec.apm == "shipped":
        from hppf_ros.motion import load_default

        return load_default()
    if spec.apm != "heldout":
        raise ValueError(f"apm: expected 'heldout' or 'shipped', got {spec.apm!r}")
    from hppf_ros.bench.training import heldout_apm

    clips = test_clips(spec.sequence)
    if len(clips) > 1:
        return _heldout_without(clips, spec.clusters, spec.length, cache_dir, log)
    return heldout_apm(spec.clusters, spec.length, clips[0], cache_dir=cache_dir, log=log)


def particles_for(spec: RunSpec, layers: int) -> int:
    """Particles the spec's filter gets for its budget."""
    from hppf_ros.filters import evaluations_per_frame, particles_for_budget

    budget = evaluations_per_frame("hppf", spec.budget)
    return particles_for_budget(spec.algorithm, budget, layers)


def run_spec(spec: RunSpec, cache_dir: str | Path | None = None) -> dict[str, Any]:
    """Track one run and score it; a JSON-ready dict (spec fields + errors)."""
    from hppf_ros.bench.run import open_sequence, score, track, tracking_frames
    from hppf_ros.config import TrackerConfig

    config = TrackerConfig(seed=spec.seed, algorithm=spec.algorithm)
    config.particles = particles_for(spec, config.filter.apf_layers)
    config.motion.clusters, config.motion.length = spec.clusters, spec.length
    apm = model_for(spec, cache_dir)
    sequence = open_sequence(sequence_root(spec.sequence, cache_dir), cameras=spec.cameras)
    frames = tracking_frames(sequence, spec.frames)
    scored = score(track(sequence, config, frames, apm=apm))
    out = dataclasses.asdict(spec)
    out["cameras"] = list(spec.cameras)
    out.update({"key": spec.key, "camera_set": spec.camera_set,
                "particles": config.particles, "clip": "+".join(test_clips(spec.sequence))})
    out.update(scored)
    return out


# ------------------------------------------------------------------ aggregation and goals


def _mean_std(values: Iterable[float | None]) -> tuple[float | None, float | None]:
    v = np.array([x for x in values if x is not None and math.isfinite(x)], float)
    if v.size == 0:
        return None, None
    # one seed has no spread: None (shown without "±"), not a misleading 0
    return round(float(v.mean()), 2), (round(float(v.std(ddof=1)), 2) if v.size > 1 else None)


def aggregate(plan: Plan, runs: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """Per experiment cell (a spec without its seed): mean/std over the seeds that ran."""
    cells: list[dict[str, Any]] = []
    for exp, specs in plan.experiments.items():
        groups: dict[str, list[RunSpec]] = {}
        for s in specs:
            groups.setdefault(dataclasses.replace(s, seed=0).key, []).append(s)
        for members in groups.values():
            done = [runs[s.key] for s in members if s.key in runs]
            if not done:
                continue
            s0 = members[0]
            cell: dict[str, Any] = {
                "experiment": exp, "sequence": s0.sequence, "clip": done[0]["clip"],
                "camera_set": s0.camera_set, "algorithm": s0.algorithm,
                "budget_particles": s0.budget, "particles": done[0]["particles"],
                "clusters": s0.clusters, "length": s0.length, "apm": s0.apm,
                "frames": done[0]["frames"], "n_seeds": len(done),
                "max_frame_mm": max((r["max_frame_3d_mm"] or 0.0) for r in done),
                "frames_over_100mm": sum(r["frames_over_100mm"] for r in done),
                "worst_2s_mm": worst_stretch_mm(done),
            }
            for name, field in (("abs", "error_3d_abs_mm"), ("rel", "error_3d_rel_mm"),
                                ("px", "error_2d_px")):
                cell[f"{name}_mean"], cell[f"{name}_std"] = _mean_std(r[field] for r in done)
            cell["groups_mm"] = {g: _mean_std(r["per_group_3d_mm"][g] for r in done)[0]
                                 for g in done[0]["per_group_3d_mm"]}
            cells.append(cell)
    return cells


def worst_stretch_mm(runs: Sequence[dict[str, Any]],
                     window: int = STRETCH_FRAMES) -> float | None:
    """Highest mean error (mm) over ``window`` consecutive tracked frames in any run.

    None when no run is that long. Frames without ground truth (None) are skipped.
    """
    worst = None
    for r in runs:
        v = np.array([np.nan if x is None else x for x in r["per_frame_3d_mm"]], float)
        if v.size < window:
            continue
        ok = np.isfinite(v)
        sums = np.convolve(np.where(ok, v, 0.0), np.ones(window), "valid")
        counts = np.convolve(ok.astype(float), np.ones(window), "valid")
        with np.errstate(invalid="ignore", divide="ignore"):
            m = float(np.nanmax(sums / counts))
        worst = m if worst is None else max(worst, m)
    return None if worst is None else round(worst, 1)


def _find(cells: Sequence[dict[str, Any]], **match: Any) -> dict[str, Any] | None:
    for c in cells:
        if all(c.get(k) == v for k, v in match.items()):
            return c
    return None


def goals(cells: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """The three goals, reached or not, with the gap (from the 200-budget walking cells).

    Only the default motion model (C = 80, D = 3) counts: the motion-model table's other
    cells share sequence, cameras and budget and would otherwise be picked first.
    """
    where = dict(sequence="walking", camera_set=" ".join(ALL_CAMERAS),
                 budget_particles=DEFAULT_P, clusters=DEFAULT_C, length=DEFAULT_D)
    hppf = _find(cells, algorithm="hppf", **where)
    apf = _find(cells, algorithm="apf", **where)
    out = []
    if hppf is not None:
        e = hppf["abs_mean"]
        out.append({"goal": "mean 3D error, walking, 4 cameras, 200 particles (HPPF)",
                    "target": f"≤ {GOAL_MM:.0f} mm", "reached": f"{e:.1f} mm",
                    "met": bool(e <= GOAL_MM), "gap": f"{max(0.0, e - GOAL_MM):.1f} mm"})
        out.append({"goal": "no frame lost (none above 100 mm), same runs",
                    "target": "0 frames", "reached": f"{hppf['frames_over_100mm']} frames "
                    f"(worst {hppf['max_frame_mm']:.0f} mm)",
                    "met": hppf["frames_over_100mm"] == 0,
                    "gap": f"{hppf['frames_over_100mm']} frames"})
    if hppf is not None and apf is not None:
        gain = 1.0 - hppf["abs_mean"] / apf["abs_mean"]
        out.append({"goal": "HPPF below the APF at the same budget (walking, 200, 4 cameras)",
                    "target": f"≥ {GOAL_APF_MARGIN:.0%} lower",
                    "reached": f"{gain:+.1%} (HPPF {hppf['abs_mean']:.1f} mm, APF "
                               f"{apf['abs_mean']:.1f} mm)",
                    "met": bool(gain >= GOAL_APF_MARGIN),
                    "gap": f"{max(0.0, GOAL_APF_MARGIN - gain):.1%}"})
    out += condition_goals(cells)
    return out


def condition_goals(cells: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """Issue 15's goals on the ``imaging`` and ``long`` cells, reached or not, with the gap."""
    out = []
    for q in SEQUENCES:
        clean = _find(cells, experiment="imaging", sequence=q)
        real = _find(cells, experiment="imaging", sequence=q + REALISTIC)
        if clean is None or real is None:
            continue
        ratio = real["abs_mean"] / clean["abs_mean"]
        out.append({"goal": f"realistic imaging vs clean, {q} (HPPF, 200, 4 cameras)",
                    "target": f"≤ {GOAL_REALISTIC_RATIO:.2f} x",
                    "reached": f"{ratio:.2f} x ({real['abs_mean']:.1f} vs "
                               f"{clean['abs_mean']:.1f} mm)",
                    "met": bool(ratio <= GOAL_REALISTIC_RATIO),
                    "gap": f"{max(0.0, ratio - GOAL_REALISTIC_RATIO):.2f} x"})
    for q in LONG_SEQUENCES:
        long = _find(cells, experiment="long", sequence=q)
        short = _find(cells, experiment="imaging", sequence=q.removesuffix("-long"))
        if long is None:
            continue
        stretch = long["worst_2s_mm"]
        if short is not None:
            ratio = long["abs_mean"] / short["abs_mean"]
            out.append({"goal": f"full length vs short, {q} ({long['frames']} frames)",
                        "target": f"≤ {GOAL_LONG_RATIO:.1f} x",
                        "reached": f"{ratio:.2f} x ({long['abs_mean']:.1f} vs "
                                   f"{short['abs_mean']:.1f} mm)",
                        "met": bool(ratio <= GOAL_LONG_RATIO),
                        "gap": f"{max(0.0, ratio - GOAL_LONG_RATIO):.2f} x"})
        if stretch is not None:
            out.append({"goal": f"no 2 s stretch above {GOAL_STRETCH_MM:.0f} mm, {q}",
                        "target": f"≤ {GOAL_STRETCH_MM:.0f} mm", "reached": f"{stretch:.1f} mm",
                        "met": bool(stretch <= GOAL_STRETCH_MM),
                        "gap": f"{max(0.0, stretch - GOAL_STRETCH_MM):.1f} mm"})
    return out


# ------------------------------------------------------------------ the bench


def _read_done(path: Path) -> dict[str, dict[str, Any]]:
    done: dict[str, dict[str, Any]] = {}
    if path.is_file():
        for n, line in enumerate(path.read_text().splitlines(), 1):
            if not line.strip():
                continue
            try:
                r = json.loads(line)
            except json.JSONDecodeError:
                print(f"{path}:{n}: unreadable line skipped (an interrupted write)")
                continue
            done[r["key"]] = r
    return done


def _prepare(specs: Sequence[RunSpec], cache_dir: str | Path | None,
             log: Callable[[str], None]) -> None:
    """Render sequences and train APMs once, before parallel runs share them."""
    for name in dict.fromkeys(s.sequence for s in specs):
        t0 = time.perf_counter()
        root = sequence_root(name, cache_dir)
        log(f"sequence {name}: {root} ({time.perf_counter() - t0:.1f} s)")
    for s in {(s.clusters, s.length, s.sequence, s.apm): s for s in specs}.values():
        model_for(s, cache_dir, log)


def run_accuracy(plan: Plan, out_dir: str | Path | None = None, jobs: int = 1,
                 cache_dir: str | Path | None = None,
                 log: Callable[[str], None] = print) -> dict[str, Any]:
    """Run (or resume) a plan; returns the JSON document (runs, aggregate, goals)."""
    started = time.perf_counter()
    journal = Path(out_dir) / "runs.jsonl" if out_dir is not None else None
    done = _read_done(journal) if journal is not None else {}
    todo = [s for s in plan.runs() if s.key not in done]
    log(f"{plan.mode}: {len(plan.runs())} runs, {len(plan.runs()) - len(todo)} already done")
    if journal is not None:
        journal.parent.mkdir(parents=True, exist_ok=True)
    _prepare(todo, cache_dir, log)

    def record(i: int, r: dict[str, Any]) -> None:
        done[r["key"]] = r
        if journal is not None:
            with journal.open("a", encoding="utf-8") as fh:
                fh.write(json.dumps(r) + "\n")
        log(f"[{i}/{len(todo)}] {r['key']}: {r['error_3d_abs_mm']} mm abs, "
            f"{r['error_2d_px']} px, {r['frames_over_100mm']} frames > 100 mm, "
            f"{r['seconds']:.0f} s")

    if jobs > 1 and len(todo) > 1:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(run_spec, s, cache_dir) for s in todo]
            for i, fut in enumerate(as_completed(futures), 1):
                record(i, fut.result())
    else:
        for i, s in enumerate(todo, 1):
            record(i, run_spec(s, cache_dir))
    runs = [done[s.key] for s in plan.runs() if s.key in done]
    cells = aggregate(plan, done)
    return {"mode": plan.mode, "machine": machine_info(),
            "note": ("shipped APM (trained on all shipped clips, the test clip included)"
                     if plan.mode == "quick" else
                     "APM per setting trained on every shipped clip except the test clip"),
            "seconds": round(time.perf_counter() - started, 1),
            "runs": runs, "aggregate": cells, "goals": goals(cells)}


def write_report(result: dict[str, Any], folder: str | Path) -> list[Path]:
    """Markdown (tables 1-4, goals) and PNG plots into ``folder``; returns the files."""
    from hppf_ros.bench import report

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    cells = result["aggregate"]
    plots: list[Path] = []
    walk = [r for r in result["runs"] if r["sequence"] == "walking" and r["algorithm"] == "hppf"
            and r["budget"] == DEFAULT_P and r["cameras"] == list(ALL_CAMERAS)
            and r["clusters"] == DEFAULT_C and r["length"] == DEFAULT_D]
    if walk:
        r = walk[0]
        series = dict(r["per_frame_group_3d_mm"])
        series["all joints"] = r["per_frame_3d_mm"]
        plots.append(report.plot_error_over_time(
            series, folder / "error_over_time.png",
            f"HPPF, walking, 4 cameras, 200 particles, seed {r['seed']}"))
    long = {r["sequence"]: r["per_frame_3d_mm"] for r in result["runs"]
            if r["sequence"] in LONG_SEQUENCES and r["seed"] == 0}
    if long:
        plots.append(report.plot_error_over_time(
            long, folder / "error_over_time_long.png",
            "HPPF, full-length sequences, 4 cameras, 200 particles, seed 0"))
    particles = [c for c in cells if c["experiment"] == "particles"]
    if len({c["budget_particles"] for c in particles}) > 1:
        plots.append(report.plot_error_vs_particles(particles, folder / "error_vs_particles.png"))
    cams = [c for c in cells if c["experiment"] == "cameras"]
    if cams:
        plots.append(report.plot_camera_bars(cams, folder / "error_per_camera_set.png"))
    result = dict(result, plots=[str(p) for p in plots])
    md = folder / "accuracy.md"
    md.write_text(report.accuracy_markdown(result), encoding="utf-8")
    return [md, *plots]
