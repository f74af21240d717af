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

"""``hppf humaneva2bag``: convert a HumanEva sequence into a rosbag2 bag (MCAP by default).

Example: ``hppf humaneva2bag ~/HumanEva-II --subject S2 --action Combo --trial 1
--out s2_combo1`` writes every third 60 Hz frame (20 frame sets per second) of C1..C4,
with the first 10 empty-room background frames of each camera on ``/<cam>/background``
(``--background-frames N``, ``all``, or 0 for none).
See ``hppf_ros.data.bag.humaneva2bag`` for what the bag holds.
"""

from __future__ import annotations

import argparse
import logging
import sys
from typing import Any


def register(subparsers: Any) -> None:
    """Add the ``humaneva2bag`` subcommand."""
    p = subparsers.add_parser(
        "humaneva2bag", help="convert a HumanEva sequence to a rosbag2 bag",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("root", help="HumanEva root (the directory holding S1, S2, ...)")
    p.add_argument("--subject", required=True, help="e.g. S2")
    p.add_argument("--action", required=True, help="e.g. Combo")
    p.add_argument("--trial", required=True, type=int, help="e.g. 1")
    p.add_argument("--out", required=True, help="bag directory to create")
    p.add_argument("--storage", default="mcap",
                   help="rosbag2 storage plugin: mcap (default) or sqlite3")
    p.add_argument("--step", type=int, default=3,
                   help="keep every STEP-th 60 Hz frame (default 3 = 20 frame sets/s)")
    p.add_argument("--cameras", default=None,
                   help="comma-separated cameras, e.g. C1,C2 (default: all of the sequence)")
    p.add_argument("--frames", type=_frame_range, default=(None, None), metavar="A:B",
                   help="inclusive synchronised frame ids, A: or :B allowed (default: all)")
    p.add_argument("--background-frames", type=_frame_count, default=10, metavar="N",
                   help="background frames per camera on /<cam>/background: N (default 10), "
                        "'all', or 0 for none")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --out bag (only a bag hppf_ros wrote)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(func=run)


def _frame_count(text: str) -> int | None:
    """``--background-frames``: a count >= 0, or ``all`` (None)."""
    if text.strip().lower() == "all":
        return None
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a frame count or 'all', got {text!r}") \
            from None
    if n < 0:
        raise argparse.ArgumentTypeError(f"expected a frame count >= 0 or 'all', got {n}")
    return n


def _frame_range(text: str) -> tuple[int | None, int | None]:
    """``--frames A:B``: the inclusive frame ids (None for an open end)."""
    from hppf_ros.data.bag.humaneva2bag import parse_frame_range

    try:
        return parse_frame_range(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def run(args: argparse.Namespace) -> int:
    """Convert; exit code 0 on success (errors are reported by ``hppf_ros.cli``)."""
    # Heavy imports here, so `hppf --help` stays fast.
    from hppf_ros.data.bag.humaneva2bag import convert_sequence
    from hppf_ros.data.humaneva.sequence import HumanEvaSequence
    from hppf_ros.data.outputs import check_output

    logging.basicConfig(level=logging.WARNING, format="%(levelname)s: %(message)s")
    check_output(args.out, inputs=[args.root], force=args.force)
    cameras = [c.strip() for c in args.cameras.split(",") if c.strip()] if args.cameras else None
    first, last = args.frames
    sequence = HumanEvaSequence(args.root, args.subject, args.action, args.trial,
                                cameras=cameras)
    report = convert_sequence(sequence, args.out, storage=args.storage, step=args.step,
                              first=first, last=last, force=args.force,
                              progress=not args.no_progress,
                              background_frames=args.background_frames)
    written = report.frames_written
    print(f"{report.path}: {len(written)} frame sets (frames {written[0]}..{written[-1]}, "
          f"step {args.step}), {report.ground_truth_frames} with ground truth, "
          f"{len(report.frames_skipped)} skipped, background frames "
          f"{report.background_frames or 'none'}, {report.storage}, {report.seconds:.1f} s",
          file=sys.stderr)
    if report.frames_skipped:
        print(f"skipped frames (unreadable images): "
              f"{[f for f, _ in report.frames_skipped]}", file=sys.stderr)
    return 0
