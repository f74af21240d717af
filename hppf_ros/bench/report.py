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

"""Markdown tables laid out like the paper's, and PNG plots (matplotlib, Agg backend).

One writer per kind of result, all pure functions of the JSON documents the benches and
the demo produce, so a report can be rebuilt from a saved JSON without re-running
anything (``hppf bench accuracy --report DIR --from RESULTS.json``).

Paper layouts (hppf.md section 6): table 1 motion model (rows C, columns D), table 2
particles (rows P), table 3 cameras (rows camera sets, relative and absolute 3D error),
table 4 sequences (rows sequences, 3D and 2D error). Errors are "mean +- std over seeds".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros.bench.machine import describe


def _matplotlib() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


# ------------------------------------------------------------------ Markdown primitives


def markdown_table(headers: Sequence[str], rows: Sequence[Sequence[Any]]) -> str:
    """A GitHub Markdown table; cells are ``str()``-ed, ``None`` shows as an en dash."""
    def cell(v: Any) -> str:
        return "–" if v is None else str(v)

    lines = ["| " + " | ".join(headers) + " |",
             "|" + "|".join("---" for _ in headers) + "|"]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in rows]
    return "\n".join(lines)


def pm(mean: float | None, std: float | None, digits: int = 1) -> str | None:
    """``"114.1 ± 3.2"`` (std omitted when unknown, None when there is no mean)."""
    if mean is None or not math.isfinite(mean):
        return None
    if std is None or not math.isfinite(std):
        return f"{mean:.{digits}f}"
    return f"{mean:.{digits}f} ± {std:.{digits}f}"


def _num(v: float | None, digits: int = 1) -> str | None:
    return None if v is None else f"{v:.{digits}f}"


def _yes(v: bool | None) -> str:
    return "not measured" if v is None else ("**met**" if v else "**not met**")


# ------------------------------------------------------------------ speed


def speed_markdown(result: Mapping[str, Any]) -> str:
    """The speed bench as Markdown: configuration table, baseline, paper ratio, targets."""
    rows = []
    for r in result["results"]:
        st = r["stages_ms"]
        rows.append([r["algorithm"], r["particles"], r["cameras"], _num(r["median_ms"]),
                     _num(r["p95_ms"]), _num(st["observation"]["median"]),
                     _num(st["motion"]["median"]), _num(st["likelihood"]["median"]),
                     _num(st["resampling"]["median"]), _num(st["estimate"]["median"]),
                     f"{r['evaluations_per_s']:.0f}", f"{r['peak_rss_mb']:.0f}",
                     _num(r.get("speedup_vs_baseline"), 2), _num(r.get("speedup_vs_paper"), 1)])
    out = ["# Speed", "", f"Machine: {describe(result['machine'])}", "",
           "Per frame, milliseconds (median over the timed frames unless noted); "
           "evaluations/s = (particle, part) likelihood values per second of frame time.", "",
           markdown_table(["algorithm", "particles", "cameras", "median ms", "p95 ms",
                           "observe", "motion", "likelihood", "resample", "estimate",
                           "evals/s", "peak MB", "x baseline", "x paper"], rows)]
    base = result.get("baseline")
    if base:
        out += ["", f"Baseline (same run): the same tracker with the likelihood evaluated one "
                f"particle at a time, {base['algorithm']} {base['particles']} particles x "
                f"{base['cameras']} cameras, {base['frames']} frames: median "
                f"{base['median_ms']:.0f} ms per frame (likelihood "
                f"{base['stages_ms']['likelihood']['median']:.0f} ms)."]
    paper = result.get("paper", {})
    out += ["", f"Paper: {paper.get('ms_per_particle_4views', 65):g} ms per particle per frame "
            f"with four views ({paper.get('ms_per_frame_200x4', 13000) / 1000:g} s per frame at "
            f"200 particles), {paper.get('hardware', '')}."]
    t = result.get("targets", {})
    if t:
        out += ["", "## Targets", "",
                markdown_table(["target", "limit", "measured", "status"], [
                    [what, f"≤ {t[key]['target']:g} {unit}", _num(t[key]["measured"], digits),
                     _yes(t[key]["met"])]
                    for key, what, unit, digits in (
                        ("median_ms_200x4", "median at 200 particles x 4 cameras (hppf)",
                         "ms", 1),
                        ("median_ms_1000x4", "median at 1000 particles x 4 cameras (hppf)",
                         "ms", 1),
                        ("peak_rss_mb", "peak resident memory, any configuration", "MB", 0))
                ])]
    return "\n".join(out) + "\n"


def speed_text_table(result: Mapping[str, Any]) -> str:
    """Plain-text table for the terminal."""
    head = (f"{'alg':5s} {'P':>5s} {'cams':>4s} {'median':>8s} {'p95':>8s} {'observe':>8s} "
            f"{'likelih':>8s} {'evals/s':>9s} {'peakMB':>7s} {'xbase':>6s} {'xpaper':>7s}")
    lines = [head]
    for r in result["results"]:
        st = r["stages_ms"]
        lines.append(
            f"{r['algorithm']:5s} {r['particles']:5d} {r['cameras']:4d} {r['median_ms']:8.1f} "
            f"{r['p95_ms']:8.1f} {st['observation']['median']:8.1f} "
            f"{st['likelihood']['median']:8.1f} {r['evaluations_per_s']:9.0f} "
            f"{r['peak_rss_mb']:7.0f} {_num(r.get('speedup_vs_baseline'), 2) or '-':>6s} "
            f"{_num(r.get('speedup_vs_paper'), 1) or '-':>7s}")
    return "\n".join(lines)


# ------------------------------------------------------------------ accuracy


def _cell_row(c: Mapping[str, Any]) -> list[Any]:
    return [pm(c["abs_mean"], c["abs_std"]), pm(c["rel_mean"], c["rel_std"]),
            pm(c["px_mean"], c["px_std"]), _num(c["max_frame_mm"], 0), c["frames_over_100mm"],
            c["n_seeds"]]


_ERR_HEADERS = ["3D abs mm", "3D rel mm", "2D px", "worst frame mm", "frames > 100 mm",
                "seeds"]


def accuracy_markdown(result: Mapping[str, Any]) -> str:
    """Tables 1-4 of the paper from the aggregated accuracy results, plus the goals."""
    agg = result["aggregate"]
    out = ["# Accuracy", "", f"Machine: {describe(result['machine'])}", "",
           f"Mode: {result['mode']}; {result.get('note', '')}", "",
           "Errors: mean ± standard deviation over seeds of each run's mean error "
           "(HumanEva paper metric, 15 joints; relative = pelvis-aligned).", ""]
    by_exp: dict[str, list[dict[str, Any]]] = {}
    for c in agg:
        by_exp.setdefault(c["experiment"], []).append(c)

    if "motion" in by_exp:
        cells = by_exp["motion"]
        Cs = sorted({c["clusters"] for c in cells})
        Ds = sorted({c["length"] for c in cells})
        look = {(c["clusters"], c["length"]): c for c in cells}
        first = cells[0]
        rows = [[f"C = {C}"] + [pm(look[(C, D)]["abs_mean"], look[(C, D)]["abs_std"])
                                if (C, D) in look else None for D in Ds] for C in Cs]
        out += [f"## Table 1: motion model (HPPF, {first['particles']} particles, "
                f"{first['camera_set']}, {first['clip']}), 3D absolute error mm", "",
                markdown_table(["clusters"] + [f"D = {D}" for D in Ds], rows), ""]
    if "particles" in by_exp:
        cells = by_exp["particles"]
        algs = [a for a in ("hppf", "apf", "sir") if any(c["algorithm"] == a for c in cells)]
        Ps = sorted({c["budget_particles"] for c in cells})
        look = {(c["budget_particles"], c["algorithm"]): c for c in cells}
        rows = []
        for P in Ps:
            row: list[Any] = [P]
            for a in algs:
                c = look.get((P, a))
                row.append(None if c is None else
                           f"{pm(c['abs_mean'], c['abs_std'])} ({c['particles']})")
            rows.append(row)
        first = cells[0]
        out += [f"## Table 2: particles at equal likelihood budgets ({first['camera_set']}, "
                f"{first['clip']}, C = {first['clusters']}, D = {first['length']}), "
                "3D absolute error mm (particles actually used)", "",
                "Budget = the HPPF's per-frame evaluations at P particles; the APF and SIR "
                "get as many particles as that budget buys.", "",
                markdown_table(["P (budget)"] + [a.upper() for a in algs], rows), ""]
    if "cameras" in by_exp:
        cells = by_exp["cameras"]
        rows = [[c["camera_set"], c["algorithm"].upper()] + _cell_row(c) for c in cells]
        first = cells[0]
        out += [f"## Table 3: cameras ({first['particles']} particles, {first['clip']})", "",
                markdown_table(["cameras", "filter"] + _ERR_HEADERS, rows), ""]
    if "sequences" in by_exp:
        cells = by_exp["sequences"]
        rows = [[c["clip"], c["algorithm"].upper()] + _cell_row(c) for c in cells]
        first = cells[0]
        out += [f"## Table 4: sequences ({first['particles']} particles, "
                f"{first['camera_set']}, C = {first['clusters']}, D = {first['length']})", "",
                markdown_table(["sequence", "filter"] + _ERR_HEADERS, rows), ""]
    if "imaging" in by_exp:
        cells = by_exp["imaging"]
        look = {c["sequence"]: c for c in cells}
        rows = []
        for c in cells:
            if c["sequence"].endswith("+realistic"):
                continue
            real = look.get(c["sequence"] + "+realistic")
            ratio = None if real is None else f"{real['abs_mean'] / c['abs_mean']:.2f}"
            rows.append([c["clip"], pm(c["abs_mean"], c["abs_std"]),
                         None if real is None else pm(real["abs_mean"], real["abs_std"]),
                         ratio, None if real is None else real["frames_over_100mm"],
                         c["n_seeds"]])
        out += ["## Table 5: realistic imaging (HPPF, 200 particles, 4 cameras), 3D absolute "
                "error mm", "",
                "Realistic: floor shadow, motion blur, exposure and white-balance drift, "
                "shot + read noise, JPEG q75 (docs/synthetic-imaging.md).", "",
                markdown_table(["sequence", "clean", "realistic", "ratio",
                                "realistic frames > 100 mm", "seeds"], rows), ""]
    if "long" in by_exp or "turn" in by_exp:
        rows = [[c["sequence"], c["clip"], c["frames"], pm(c["abs_mean"], c["abs_std"]),
                 _num(c.get("worst_2s_mm")), _num(c["max_frame_mm"], 0),
                 c["frames_over_100mm"], c["n_seeds"]]
                for c in by_exp.get("long", []) + by_exp.get("turn", [])]
        out += ["## Table 6: full-length sequences and the turning walk (HPPF, 200 particles, "
                "4 cameras)", "",
                markdown_table(["sequence", "clips", "frames", "3D abs mm", "worst 2 s mm",
                                "worst frame mm", "frames > 100 mm", "seeds"], rows), ""]
    goals = result.get("goals")
    if goals:
        out += ["## Goals", "", markdown_table(
            ["goal", "target", "reached", "status", "gap"],
            [[g["goal"], g["target"], g["reached"], _yes(g["met"]), g.get("gap")]
             for g in goals]), ""]
    if result.get("plots"):
        out += ["## Plots", ""] + [f"![{Path(p).stem}]({Path(p).name})" for p in result["plots"]]
    return "\n".join(out) + "\n"


# ------------------------------------------------------------------ plots


def _save(plt: Any, fig: Any, path: str | Path) -> Path:
    """Lay out, write and close a figure; the path written."""
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path


def plot_error_over_time(series: Mapping[str, Sequence[float | None]], path: str | Path,
                         title: str, fps: float = 20.0) -> Path:
    """Line plot of per-frame errors (mm), one line per named series (e.g. joint groups)."""
    plt = _matplotlib()
    fig, ax = plt.subplots(figsize=(8, 4), dpi=100)
    for name, values in series.items():
        v = np.array([np.nan if x is None else x for x in values], float)
        ax.plot(np.arange(1, v.size + 1) / fps, v, label=name, lw=1.5)
    ax.axhline(100.0, color="grey", ls=":", lw=1, label="100 mm (lost)")
    ax.set_xlabel("time since initialisation (s)")
    ax.set_ylabel("3D joint error (mm)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(plt, fig, path)


def plot_error_vs_particles(cells: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """3D error against the particle budget, one line per filter, std as error bars."""
    plt = _matplotlib()
    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    for alg in ("hppf", "apf", "sir"):
        sel = sorted((c for c in cells if c["algorithm"] == alg),
                     key=lambda c: c["budget_particles"])
        if not sel:
            continue
        ax.errorbar([c["budget_particles"] for c in sel], [c["abs_mean"] for c in sel],
                    yerr=[c["abs_std"] or 0.0 for c in sel], marker="o", capsize=3,
                    label=alg.upper())
    ax.set_xscale("log")
    ax.set_xlabel("budget (HPPF particles; equal likelihood evaluations)")
    ax.set_ylabel("3D absolute error (mm)")
    ax.set_title("Error against particles")
    ax.grid(alpha=0.3)
    ax.legend()
    return _save(plt, fig, path)


def plot_camera_bars(cells: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Bars of absolute and relative 3D error per camera set (and filter)."""
    plt = _matplotlib()
    labels = [f"{c['camera_set']}\n{c['algorithm'].upper()}" for c in cells]
    x = np.arange(len(cells))
    fig, ax = plt.subplots(figsize=(max(5, 1.2 * len(cells)), 4), dpi=100)
    ax.bar(x - 0.2, [c["abs_mean"] for c in cells], 0.4,
           yerr=[c["abs_std"] or 0 for c in cells], capsize=3, label="absolute")
    ax.bar(x + 0.2, [c["rel_mean"] for c in cells], 0.4,
           yerr=[c["rel_std"] or 0 for c in cells], capsize=3, label="relative")
    ax.set_xticks(x, labels, fontsize=8)
    ax.set_ylabel("3D error (mm)")
    ax.set_title("Error per camera set")
    ax.grid(alpha=0.3, axis="y")
    ax.legend()
    return _save(plt, fig, path)


def plot_skeletons_3d(gt_m: np.ndarray, est_m: np.ndarray, path: str | Path,
                      title: str) -> Path:
    """3D skeleton of estimate (red) against ground truth (black), 15 joints in metres."""
    from hppf_ros.joints import BONES

    plt = _matplotlib()
    fig = plt.figure(figsize=(6, 6), dpi=100)
    ax = fig.add_subplot(projection="3d")
    for pose, colour, name in ((gt_m, "k", "ground truth"), (est_m, "tab:red", "estimate")):
        for k, (a, b) in enumerate(BONES):
            ax.plot(*zip(pose[a], pose[b], strict=True), color=colour, lw=2,
                    label=name if k == 0 else None)
        ax.scatter(*pose.T, color=colour, s=12)
    both = np.concatenate([gt_m, est_m])
    centre = 0.5 * (both.min(axis=0) + both.max(axis=0))
    half = 0.55 * float(np.max(both.max(axis=0) - both.min(axis=0)))
    for setter, c in zip((ax.set_xlim, ax.set_ylim, ax.set_zlim), centre, strict=True):
        setter(c - half, c + half)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title)
    ax.legend()
    return _save(plt, fig, path)


def save_image(rgb: np.ndarray, path: str | Path) -> Path:
    """Write an ``(H, W, 3)`` uint8 RGB image as PNG."""
    import cv2

    path = Path(path)
    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1])):
        raise OSError(f"{path}: could not write PNG")
    return path
