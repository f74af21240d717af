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

"""``hppf fit-mocap``: fit a mocap clip into the 24-parameter body model.

Example: ``hppf fit-mocap --clip cmu_07_01_walk --rate 20 --out fit.npz`` fits the body
shape once and every sixth 120 Hz sample, prints the per-joint fit error (mm) and writes
the :class:`~hppf_ros.model.fit.FittedSequence` (shape, parameters, errors, sample
indices, fps) that trains the motion model and initialises tracking.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from hppf_ros.model.fit import FittedSequence
from hppf_ros.motion.training import fit_clip


def error_table(fitted: FittedSequence) -> str:
    """Per-joint mean and maximum fit error in mm, and the overall mean, as text."""
    per_joint = 1000 * fitted.errors
    lines = [f"{fitted.name}: {fitted.n_frames} frames at {fitted.fps:g} fps",
             f"{'joint':<16}{'mean mm':>10}{'max mm':>10}"]
    for k, (name, mean) in enumerate(fitted.joint_errors_mm().items()):
        lines.append(f"{name:<16}{mean:>10.1f}{per_joint[:, k].max():>10.1f}")
    lines.append(f"{'mean':<16}{fitted.mean_error_mm:>10.1f}{per_joint.max():>10.1f}")
    return "\n".join(lines)


def register(subparsers: Any) -> None:
    """Add the ``fit-mocap`` subcommand."""
    p = subparsers.add_parser(
        "fit-mocap", help="fit a mocap clip into the body model, print the fit error",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--clip", required=True,
                   help="shipped clip name (cmu_07_01_walk, 07_01) or a clip npz path")
    p.add_argument("--rate", type=float, default=20.0,
                   help="fitting rate in Hz (default 20; 0 = every mocap sample)")
    p.add_argument("--out", type=Path, default=None,
                   help="write the fitted sequence to this npz")
    p.add_argument("--json", type=Path, default=None, help="write the error table as JSON here")
    p.add_argument("--force", action="store_true",
                   help="replace existing --out / --json files (only ones hppf_ros wrote)")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Fit, print the table, save (outputs are checked before the fit)."""
    from hppf_ros.data.outputs import atomic_file, atomic_write_json, check_output
    from hppf_ros.model.fit import FitError

    if args.rate < 0:
        raise FitError(f"--rate must be >= 0 Hz, got {args.rate}")
    out = args.out
    if out is not None and out.suffix != ".npz":  # numpy.savez would append it
        out = out.with_name(out.name + ".npz")
    for path, what in ((out, "--out"), (args.json, "--json")):
        if path is not None:
            check_output(path, force=args.force, what=what)
    fitted = fit_clip(args.clip, args.rate or None)
    print(error_table(fitted))
    if out is not None:
        with atomic_file(out) as tmp:
            fitted.save(tmp)
        print(f"wrote {out}")
    if args.json is not None:
        atomic_write_json(args.json, {
            "clip": fitted.name, "fps": fitted.fps, "frames": fitted.n_frames,
            "mean_error_mm": fitted.mean_error_mm,
            "joint_error_mm": fitted.joint_errors_mm(),
        }, indent=2)
        print(f"wrote {args.json}")
    return 0
