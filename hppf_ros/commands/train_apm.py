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

"""``hppf train-apm``: train an action primitive model from mocap clips.

Each clip is fitted into the 24-parameter body model at the tracking rate (default 20 fps,
every 6th sample of a 120 Hz clip; hppf.md section 3), then the 14 BFV kinds are trained
and the model is saved as an npz. The shipped model was made with

    hppf train-apm --shipped --out hppf_ros/resources/apm/default.npz -C 80 -D 3 --seed 0 --force

Clips are clip npz files (``resources/mocap/README.md`` format) or shipped clip names
(``cmu_07_01_walk`` or ``07_01``).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from hppf_ros.config import MotionConfig


def register(subparsers: Any) -> None:
    """Add the ``train-apm`` subcommand."""
    defaults = MotionConfig()
    p = subparsers.add_parser(
        "train-apm", help="train an action primitive motion model from mocap clips",
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    src = p.add_mutually_exclusive_group(required=True)
    src.add_argument("--clips", nargs="+", metavar="CLIP", help="clip npz files or names")
    src.add_argument("--shipped", action="store_true", help="every clip shipped in the package")
    p.add_argument("--out", required=True, help="model file to write (.npz)")
    p.add_argument("-C", "--clusters", type=int, default=defaults.clusters,
                   help=f"clusters per BFV kind (default {defaults.clusters})")
    p.add_argument("-D", "--length", type=int, default=defaults.length,
                   help=f"AP length D, BFVs matched before the next one (default "
                        f"{defaults.length})")
    p.add_argument("--seed", type=int, default=0, help="EM initialisation seed (default 0)")
    p.add_argument("--rate", type=float, default=20.0,
                   help="tracking rate the clips are sampled at, Hz (default 20)")
    p.add_argument("--pca", type=float, default=0.999,
                   help="PCA: fraction of variance kept (< 1) or component count (>= 1)")
    p.add_argument("--force", action="store_true",
                   help="replace an existing --out model (only one hppf_ros wrote)")
    p.set_defaults(func=run)


def clip_paths(clips: Sequence[str] | None, shipped: bool) -> list[Path]:
    """Resolve ``--clips`` / ``--shipped`` into clip files (errors name the clip)."""
    from hppf_ros.data.clips import ClipError, resolve_clip, shipped_clips

    if shipped:
        paths = shipped_clips()
        if not paths:
            raise ClipError("no shipped clips found in hppf_ros/resources/mocap")
        return paths
    return [resolve_clip(c) for c in clips or []]


def train(paths: Sequence[Path], clusters: int, length: int, seed: int, rate_hz: float,
          pca_components: int | float, log: Callable[[str], None] = print) -> Any:
    """Fit the clips and train an :class:`ActionPrimitiveModel` on them (logs progress)."""
    from hppf_ros.motion.training import fit_clips, train_model

    log(f"fitting {len(paths)} clip(s) at {rate_hz:g} fps")
    fits, fit_s = fit_clips(paths, rate_hz, log)
    log(f"fit: {sum(f.n_frames for f in fits)} frames in {fit_s:.1f} s")
    t0 = time.perf_counter()
    model = train_model(fits, clusters, length, seed, rate_hz, pca_components)
    log(f"training (C={clusters}, D={length}, seed {seed}): {time.perf_counter() - t0:.1f} s")
    for name, kind in model.kinds_.items():
        n_aps = model.n_aps_[name]
        note = ""
        if n_aps < clusters:
            note = f" (fewer APs than C={clusters}: {min(n_aps, clusters)} mixture components)"
        if kind.n_clusters < min(n_aps, clusters):
            note += f" ({min(n_aps, clusters) - kind.n_clusters} empty clusters dropped)"
        log(f"  {name:16s} {n_aps:6d} APs  {kind.n_clusters:4d} clusters  "
            f"{kind.pca_components.shape[0]:3d} PCA components{note}")
    return model


def run(args: argparse.Namespace) -> int:
    """Train and save (the model file is written atomically by ``motion.io``)."""
    from hppf_ros.data.outputs import check_output

    out = check_output(args.out, force=args.force)
    pca: int | float = int(args.pca) if args.pca >= 1 else float(args.pca)
    paths = clip_paths(args.clips, args.shipped)
    model = train(paths, args.clusters, args.length, args.seed, args.rate, pca)
    model.save(out)
    print(f"wrote {out} ({out.stat().st_size / 1e6:.2f} MB)")
    return 0
