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

"""``hppf bench speed|accuracy``: timing and accuracy benchmarks of the real tracker.

``hppf bench speed --particles 100,200,500,1000 --cameras 1,2,3,4 --json speed.json``
times each configuration in its own process on the default synthetic sequence and
compares with a baseline measured in the same run and with the paper (13 s per frame).

``hppf bench accuracy [--quick] --json accuracy.json --report DIR`` reproduces the paper's
tables 1-4 on synthetic sequences (resumable: runs are journalled in ``--out``).

``hppf bench init [--quick] --json init.json --markdown init.md`` starts the tracker from
the images alone (no ground truth) and measures locking, false detections in empty rooms
and re-acquisition after the subject returns.
See ``hppf_ros.bench.speed``, ``.accuracy`` and ``.init`` for what is measured.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any


def _int_list(text: str) -> list[int]:
    try:
        values = [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected comma-separated integers, got {text!r}") from None
    if not values or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected positive integers, got {text!r}")
    return values


def _str_list(text: str) -> list[str]:
    return [v.strip() for v in text.split(",") if v.strip()]


_FORCE_HELP = "replace existing outputs (only ones hppf_ros wrote)"


def _check_outputs(args: argparse.Namespace, options: tuple[str, ...]) -> None:
    """Refuse unsafe ``--json`` / ``--markdown`` / ``--report`` paths before the bench runs."""
    from hppf_ros.data.outputs import check_output

    for option in options:
        path = getattr(args, option)
        if path is not None:
            check_output(path, force=args.force, what=f"--{option}")


def register(subparsers: Any) -> None:
    """Add ``bench`` with its ``speed``, ``accuracy``, ``init`` and ``node`` subcommands."""
    p = subparsers.add_parser("bench", help="speed and accuracy benchmarks",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="bench", metavar="BENCH", required=True)

    s = sub.add_parser("speed", help="milliseconds per frame per configuration")
    s.add_argument("--particles", type=_int_list, default=[100, 200, 500, 1000],
                   help="comma-separated particle counts (default 100,200,500,1000)")
    s.add_argument("--cameras", type=_int_list, default=[1, 2, 3, 4],
                   help="comma-separated camera counts, first N of C1..C4 (default 1,2,3,4)")
    s.add_argument("--algorithm", type=_str_list, default=["hppf"],
                   help="comma-separated filters: hppf, apf, sir (default hppf)")
    s.add_argument("--frames", type=int, default=20,
                   help="tracked frames per configuration (default 20)")
    s.add_argument("--baseline-frames", type=int, default=3,
                   help="frames of the unbatched baseline (default 3)")
    s.add_argument("--no-baseline", action="store_true", help="skip the baseline")
    s.add_argument("--in-process", action="store_true",
                   help="no subprocess per configuration (peak memory is then cumulative)")
    s.add_argument("--json", type=Path, default=None, help="write the results here")
    s.add_argument("--markdown", type=Path, default=None, help="write a Markdown table here")
    s.add_argument("--force", action="store_true", help=_FORCE_HELP)
    s.set_defaults(func=run_speed)

    a = sub.add_parser("accuracy", help="the paper's experiments on synthetic sequences")
    a.add_argument("--quick", action="store_true",
                   help="small regression subset (one clip, 10 frames, one seed)")
    a.add_argument("--seeds", type=int, default=3, help="seeds per cell (default 3)")
    a.add_argument("--frames", type=int, default=None,
                   help="tracked frames per run (default: whole sequences)")
    a.add_argument("--only", type=_str_list, default=None,
                   help="comma-separated experiments: motion, particles, cameras, sequences, "
                        "imaging (clean vs hppf synth --realistic), long (>= 15 s sequences), "
                        "turn (a walk turning round)")
    a.add_argument("--out", type=Path, default=None,
                   help="folder journalling finished runs (runs.jsonl): rerun to resume")
    a.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")
    a.add_argument("--json", type=Path, default=None, help="write the results here")
    a.add_argument("--report", type=Path, default=None,
                   help="write Markdown tables and PNG plots into this folder")
    a.add_argument("--force", action="store_true", help=_FORCE_HELP)
    a.set_defaults(func=run_accuracy)

    i = sub.add_parser("init", help="starting and re-acquiring without ground truth")
    i.add_argument("--quick", action="store_true",
                   help="small regression subset (walking, one start, one seed, empty room)")
    i.add_argument("--seeds", type=int, default=5, help="seeds per start (default 5)")
    i.add_argument("--starts", type=int, default=3, help="start frame sets per clip (default 3)")
    i.add_argument("--jobs", type=int, default=1, help="parallel processes (default 1)")
    i.add_argument("--json", type=Path, default=None, help="write the results here")
    i.add_argument("--markdown", "--report", dest="markdown", type=Path, default=None,
                   help="write a Markdown table here")
    i.add_argument("--force", action="store_true", help=_FORCE_HELP)
    i.set_defaults(func=run_init)

    n = sub.add_parser("node", help="tracker_node against hppf track: rates, latency, memory")
    n.add_argument("--frames", type=int, default=40, help="frame sets of the bag (default 40)")
    n.add_argument("--repeat", type=int, default=1, help="runs on the same bag (default 1)")
    n.add_argument("--no-live", action="store_true", help="skip the live (rate 1) replay")
    n.add_argument("--json", type=Path, default=None, help="write the results here")
    n.add_argument("--force", action="store_true", help=_FORCE_HELP)
    n.set_defaults(func=run_node)


def run_speed(args: argparse.Namespace) -> int:
    """Run the speed bench, print the table, write JSON/Markdown."""
    from hppf_ros.bench import report, speed
    from hppf_ros.filters import ALGORITHMS

    bad = [a for a in args.algorithm if a not in ALGORITHMS]
    if bad or args.frames < 1:
        print(f"hppf bench speed: error: algorithms must be in {ALGORITHMS} and --frames "
              f">= 1 (got {args.algorithm}, {args.frames})", file=sys.stderr)
        return 2
    _check_outputs(args, ("json", "markdown"))
    result = speed.run_speed(args.particles, args.cameras, args.algorithm, args.frames,
                             baseline_frames=args.baseline_frames,
                             with_baseline=not args.no_baseline,
                             isolate=not args.in_process,
                             log=lambda m: print(m, file=sys.stderr))
    print(report.speed_text_table(result))
    for name, t in result["targets"].items():
        print(f"target {name}: {t['measured']} vs {t['target']}: "
              f"{'not measured' if t['met'] is None else ('met' if t['met'] else 'NOT met')}")
    _write_json_markdown(args, result, report.speed_markdown)
    return 0


def _write_json_markdown(args: argparse.Namespace, result: dict,
                         to_markdown: Callable[[dict], str]) -> None:
    """``--json`` and ``--markdown`` of a bench result, each written atomically and marked."""
    from hppf_ros.data.outputs import atomic_write_json, atomic_write_text, markdown

    if args.json:
        atomic_write_json(args.json, result)
    if args.markdown:
        atomic_write_text(args.markdown, markdown(to_markdown(result)))


def run_accuracy(args: argparse.Namespace) -> int:
    """Run (or resume) the accuracy bench; print the goals; write JSON and the report."""
    from hppf_ros.bench import accuracy
    from hppf_ros.bench.report import pm
    from hppf_ros.data.outputs import AtomicDirectory, atomic_write_json

    plan = accuracy.quick_plan() if args.quick else accuracy.full_plan(args.seeds, args.frames)
    if args.only:
        unknown = set(args.only) - set(plan.experiments)
        if unknown:
            print(f"hppf bench accuracy: error: unknown experiments {sorted(unknown)}; "
                  f"expected {list(plan.experiments)}", file=sys.stderr)
            return 2
        plan.experiments = {k: v for k, v in plan.experiments.items() if k in args.only}
    _check_outputs(args, ("json", "report"))
    result = accuracy.run_accuracy(plan, args.out, jobs=max(1, args.jobs),
                                   log=lambda m: print(m, file=sys.stderr, flush=True))
    for c in result["aggregate"]:
        print(f"{c['experiment']:9s} {c['sequence']:8s} {c['camera_set']:11s} "
              f"{c['algorithm']:4s} B{c['budget_particles']:<5d} P{c['particles']:<5d} "
              f"C{c['clusters']:<3d} D{c['length']:<2d} 3D {pm(c['abs_mean'], c['abs_std'])} mm "
              f"(rel {pm(c['rel_mean'], c['rel_std'])}), 2D {pm(c['px_mean'], c['px_std'])} px, "
              f">100 mm: {c['frames_over_100mm']}")
    for g in result["goals"]:
        print(f"goal: {g['goal']}: {g['reached']} (target {g['target']}) "
              f"{'met' if g['met'] else 'NOT met, gap ' + str(g['gap'])}")
    if args.json:
        atomic_write_json(args.json, result)
    if args.report:
        with AtomicDirectory(args.report, force=args.force) as folder:
            files = accuracy.write_report(result, folder)
        for path in files:
            print(f"wrote {args.report / path.relative_to(folder)}", file=sys.stderr)
    return 0


def run_init(args: argparse.Namespace) -> int:
    """Run the initialisation bench; print the goals; write JSON and Markdown."""
    from hppf_ros.bench import init

    if args.seeds < 1 or args.starts < 1 or args.jobs < 1:
        print(f"hppf bench init: error: --seeds, --starts and --jobs must be >= 1 (got "
              f"{args.seeds}, {args.starts}, {args.jobs})", file=sys.stderr)
        return 2
    _check_outputs(args, ("json", "markdown"))
    cases = init.quick_plan() if args.quick else init.full_plan(args.seeds, args.starts)
    result = init.run_init(cases, jobs=args.jobs,
                           log=lambda m: print(m, file=sys.stderr, flush=True))
    for g in result["goals"]:
        print(f"goal: {g['goal']}: {g['reached']} (target {g['target']}) "
              f"{'met' if g['met'] else 'NOT met, gap ' + str(g['gap'])}")
    _write_json_markdown(args, result, init.markdown_report)
    return 0


def run_node(args: argparse.Namespace) -> int:
    """Run the node bench (``hppf_ros.bench.node``), print one line per run, write JSON."""
    from hppf_ros.bench import node
    from hppf_ros.data.outputs import atomic_write_json

    _check_outputs(args, ("json",))
    result = node.run_node_bench(args.frames, args.repeat, live=not args.no_live)
    print(node.text(result))
    if args.json is not None:
        atomic_write_json(args.json, result)
    return 0
