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

"""``hppf synth``: render a synthetic HumanEva-II sequence from a real mocap clip.

Example: ``hppf synth --clip cmu_07_01_walk --out data/synth`` writes ``data/synth/S2/``
in the real HumanEva-II layout (calibration, 60 Hz PNG frames of four cameras, background
frames, sync files, mocap ``.mat`` and ``.mp``), so the HumanEva reader and
``hppf humaneva2bag`` treat it exactly like the real data set. Ground truth comes out of
the mocap files through the toolbox conversion; see ``hppf_ros.data.synth.markers``.

``--absent 0:1.5,6:8`` takes the subject out of the capture volume for those windows of
sequence time (seconds from the first frame): the frames show the empty room and have no
ground truth (the subject not yet there at the start, or walking out and back in).

``--realistic`` images the scene as a real camera would (``hppf_ros.data.synth.imaging``):
the subject's shadow on the floor, motion blur, exposure and white-balance drift, shot and
read noise, JPEG compression; the sizes are in docs/synthetic-imaging.md.
"""

from __future__ import annotations

import argparse
import dataclasses
from pathlib import Path
from typing import Any


def absent_windows(text: str) -> tuple[tuple[float, float], ...]:
    """``"0:1.5,6:8"`` -> ``((0.0, 1.5), (6.0, 8.0))`` (seconds); argparse's type for --absent."""
    windows = []
    for part in (p.strip() for p in text.split(",")):
        try:
            a, b = (float(v) for v in part.split(":"))
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected START:END seconds, comma-separated (e.g. 0:1.5,6:8), got {part!r}"
            ) from None
        if not (0.0 <= a < b):
            raise argparse.ArgumentTypeError(f"window {part!r}: need 0 <= START < END")
        windows.append((a, b))
    return tuple(windows)


def register(subparsers: Any) -> None:
    """Add the ``synth`` subcommand."""
    p = subparsers.add_parser("synth", help="render a synthetic HumanEva-II sequence",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--clip", required=True,
                   help="clip npz path or shipped clip name (e.g. cmu_07_01_walk)")
    p.add_argument("--out", required=True, type=Path, help="dataset root to write into")
    p.add_argument("--subject", default="S2", help="subject folder name (default S2)")
    p.add_argument("--action", default="Combo", help="action name (default Combo)")
    p.add_argument("--trial", type=int, default=1, help="trial number (default 1)")
    p.add_argument("--seconds", type=float, default=None,
                   help="length in seconds (default: to the end of the clip)")
    p.add_argument("--start", type=float, default=0.0, help="start time in the clip, s")
    p.add_argument("--cameras", type=int, default=4, help="number of cameras (default 4)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--width", type=int, default=656, help="image width, px (default 656)")
    p.add_argument("--height", type=int, default=490, help="image height, px (default 490)")
    p.add_argument("--absent", type=absent_windows, default=(), metavar="A:B[,A:B...]",
                   help="windows of sequence time, s, with the subject out of view: empty "
                        "room, no ground truth (e.g. 0:1.5,6:8)")
    p.add_argument("--realistic", action="store_true",
                   help="realistic imaging: floor shadow, motion blur, exposure/white-balance "
                        "drift, shot+read noise, JPEG q75 (default: clean frames)")
    p.add_argument("--force", action="store_true",
                   help="replace an existing <out>/<subject> once the new one is complete "
                        "(only one hppf synth wrote)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Render and write the sequence; prints where it went and how long it took.

    The subject folder is marked as ours (``hppf_ros.data.outputs``) so that a later
    ``--force`` may replace it, and only it.
    """
    import numpy as np

    from hppf_ros.data.clips import load_clip
    from hppf_ros.data.outputs import check_output, mark_directory
    from hppf_ros.data.synth.imaging import ImagingParams
    from hppf_ros.data.synth.rig import RigSpec
    from hppf_ros.data.synth.writer import SynthParams, write_sequence

    # the data set root may be new (it is created); the subject folder is the output
    check_output(args.out / args.subject if args.out.is_dir() else args.out, force=args.force)
    clip = load_clip(args.clip)
    params = SynthParams(
        subject=args.subject, action=args.action, trial=args.trial,
        start_s=args.start, seconds=args.seconds, absent_s=args.absent,
        imaging=ImagingParams() if args.realistic else None,
        rig=dataclasses.replace(RigSpec(), n_cameras=args.cameras, width=args.width,
                                height=args.height),
    )
    result = write_sequence(clip, args.out, params, np.random.default_rng(args.seed),
                            force=args.force, progress=lambda m: print(m, flush=True))
    mark_directory(result.subject_dir)
    absent = f" (subject absent in {int(result.absent.sum())})" if result.absent.any() else ""
    print(f"wrote {result.subject_dir}: {result.n_frames} frames x {len(result.cameras)} "
          f"cameras{absent}, camera radius {result.radius_m:.2f} m, "
          f"{result.render_seconds:.1f} s")
    return 0
