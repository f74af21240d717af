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

"""``hppf demo``: the default synthetic walk, converted to a bag, tracked by ``tracker_node``.

Renders (or reuses) the default synthetic sequence, converts it with the ``humaneva2bag``
code, replays it with ``bag_player --lockstep`` into the installed ``tracker_node`` over
DDS, records the node's estimates and overlays, prints the error per joint group and the
frames per second, and writes a report folder (default ``report/``): ``demo.md``,
``demo.json``, ``error_over_time.png``, ``overlay_<cam>.png``, ``skeleton_3d.png``.
The pipeline is ``hppf_ros.demo``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``demo`` subcommand."""
    p = subparsers.add_parser("demo", help="track the default synthetic walk through the node",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--report", type=Path, default=Path("report"),
                   help="report folder (default: report/ in the current directory)")
    p.add_argument("--frames", type=int, default=None,
                   help="track only the first N frame sets after the first (default: all)")
    p.add_argument("--timeout", type=float, default=600.0,
                   help="give up the replay after this many seconds (default 600)")
    p.add_argument("--keep-bag", action="store_true",
                   help="keep the converted bag in the report folder")
    p.add_argument("--force", action="store_true",
                   help="replace an existing report folder (only one hppf demo wrote)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the demo; a failing stage is a ``DemoError`` naming it (reported by the cli)."""
    from hppf_ros.demo import DemoError, DemoOptions, run_demo, summary_text

    if args.frames is not None and args.frames < 1:
        raise DemoError("--frames must be >= 1")
    options = DemoOptions(report_dir=args.report, frames=args.frames, timeout_s=args.timeout,
                          keep_bag=args.keep_bag, force=args.force)
    result = run_demo(options, log=lambda m: print(m, file=sys.stderr, flush=True))
    print(summary_text(result))
    return 0
