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

"""The default synthetic sequence, rendered once and reused from a cache folder.

Demos and tests that need a full-size sequence (``cmu_07_01_walk``, four cameras, the
whole clip) call ``default_sequence()``. The folder name carries a hash of the generation
parameters, the seed, the package version and the synthesiser's own source files, so a
change to any of them renders afresh instead of reusing a stale cache. Rendering goes to a
temporary sibling that is renamed into place only when complete.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hppf_ros import __version__
from hppf_ros.data.clips import load_clip

if TYPE_CHECKING:
    from hppf_ros.data.synth.writer import SynthParams

DEFAULT_CLIP = "cmu_07_01_walk"
DEFAULT_SEED = 0


def default_cache_dir() -> Path:
    """``$HPPF_CACHE``, else ``cache/`` in the source checkout (git-ignored), else in cwd."""
    env = os.environ.get("HPPF_CACHE")
    if env:
        return Path(env)
    repo = Path(__file__).resolve().parents[3]
    if (repo / "setup.py").is_file() and (repo / "hppf_ros").is_dir():
        return repo / "cache"
    return Path.cwd() / "cache"


def cache_key(clip: str, seed: int, params: SynthParams) -> str:
    """Hash of everything that determines the rendered files.

    The parameters enter as :func:`~hppf_ros.data.synth.writer.params_record`, which leaves
    out an empty ``absent_s`` and ``imaging``: only a sequence with them gets a new
    parameter record. ``imaging.py`` is hashed only for sequences that use it, so tuning
    the realistic effects leaves the clean sequences' cache in place.
    """
    from hppf_ros.data.synth.writer import params_record

    h = hashlib.sha256()
    h.update(json.dumps({"clip": clip, "seed": seed, "version": __version__,
                         "params": params_record(params)}, sort_keys=True).encode())
    for src in sorted(Path(__file__).parent.glob("*.py")):
        if src.name == "imaging.py" and params.imaging is None:
            continue
        h.update(src.name.encode())
        h.update(src.read_bytes())
    return h.hexdigest()[:16]


def cached_sequence(clip: str, params: SynthParams, seed: int,
                    cache_dir: str | Path | None = None) -> Path:
    """Dataset root of a sequence (contains ``<subject>/``), rendering it if not cached."""
    from hppf_ros.data.synth.writer import write_sequence

    base = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    final = base / f"synth-{Path(clip).stem}-{cache_key(clip, seed, params)}"
    if (final / params.subject).is_dir():
        return final
    base.mkdir(parents=True, exist_ok=True)
    tmp = base / f".{final.name}.partial-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    try:
        write_sequence(load_clip(clip), tmp, params, np.random.default_rng(seed))
        try:
            tmp.rename(final)
        except OSError:
            if not (final / params.subject).is_dir():   # not a concurrent finisher: real error
                raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return final


def default_sequence(cache_dir: str | Path | None = None) -> Path:
    """Dataset root of the default sequence (``S2/``: cmu_07_01_walk, 4 cameras, 2.6 s)."""
    from hppf_ros.data.synth.writer import SynthParams

    return cached_sequence(DEFAULT_CLIP, SynthParams(), DEFAULT_SEED, cache_dir)
