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

"""Action primitive models for the accuracy bench: held-out training, cached on disk.

The paper trained its APM on HumanEva-I's training mocap and tested on HumanEva-II: the
test motion was never seen in training. The shipped model (``hppf train-apm --shipped``)
was trained on every shipped clip, the test clips included, so the bench trains its own:
every shipped clip **except the test clip**, one model per (C, D) setting. Fitting and
training are ``hppf train-apm``'s (:mod:`hppf_ros.motion.training`); fitted clips and
trained models are cached under ``<cache>/bench/`` in a folder whose name hashes the
package version and the model/motion sources, so a code change retrains instead of reusing a
stale model. Files are written to a temporary name and renamed, so a concurrent or
interrupted run never reads half a file.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Callable
from pathlib import Path

from hppf_ros import __version__

RATE_HZ = 20.0
PCA_COMPONENTS = 0.999


def _source_hash() -> str:
    import hppf_ros

    base = Path(hppf_ros.__file__).parent
    h = hashlib.sha256(__version__.encode())
    for sub in ("model", "motion"):
        for src in sorted((base / sub).glob("*.py")):
            h.update(src.name.encode())
            h.update(src.read_bytes())
    return h.hexdigest()[:12]


def training_dir(cache_dir: str | Path | None = None) -> Path:
    """``<cache>/bench/apm-<hash>`` (the synthetic-sequence cache's base folder)."""
    from hppf_ros.data.synth.cache import default_cache_dir

    base = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    return base / "bench" / f"apm-{_source_hash()}"


def _atomic(path: Path, write: Callable[[Path], None]) -> None:
    tmp = path.with_name(f".{path.stem}.partial-{os.getpid()}{path.suffix}")
    try:
        write(tmp)
        tmp.replace(path)
    finally:
        tmp.unlink(missing_ok=True)


def fitted_clips(exclude: str, cache_dir: str | Path | None = None,
                 log: Callable[[str], None] = print) -> list:
    """Every shipped clip but ``exclude`` fitted at 20 fps (``FittedSequence``, cached)."""
    from hppf_ros.data.clips import shipped_clips
    from hppf_ros.model.fit import FittedSequence
    from hppf_ros.motion.training import fit_clips

    folder = training_dir(cache_dir) / "fits"
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for path in shipped_clips():
        if path.stem == exclude:
            continue
        cached = folder / f"{path.stem}.npz"
        if not cached.is_file():
            (fit,), _ = fit_clips([path], RATE_HZ, log)
            _atomic(cached, fit.save)
        out.append(FittedSequence.load(cached))
    if not out:
        raise FileNotFoundError("no shipped clips to train on (hppf_ros/resources/mocap)")
    return out


def heldout_apm(clusters: int, length: int, exclude: str, seed: int = 0,
                cache_dir: str | Path | None = None, log: Callable[[str], None] = print):
    """An ``ActionPrimitiveModel`` (C, D) trained on every shipped clip but ``exclude``."""
    from hppf_ros.motion import ActionPrimitiveModel
    from hppf_ros.motion.training import train_model

    path = training_dir(cache_dir) / f"apm-C{clusters}-D{length}-s{seed}-without-{exclude}.npz"
    if path.is_file():
        return ActionPrimitiveModel.load(path)
    fits = fitted_clips(exclude, cache_dir, log)
    log(f"training APM C={clusters} D={length} on {len(fits)} clips (without {exclude})")
    model = train_model(fits, clusters, length, seed, RATE_HZ, PCA_COMPONENTS)
    path.parent.mkdir(parents=True, exist_ok=True)
    _atomic(path, model.save)
    return model
