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

"""Motion-model training: mocap clips fitted into the body model, then an APM trained on them.

Used by ``hppf train-apm`` (the shipped model) and by the accuracy bench's held-out models
(``hppf_ros.bench.training``), so both fit and train the same way: a clip is fitted at the
tracking rate (every 6th sample of a 120 Hz clip at 20 fps; hppf.md section 3), and the
:class:`~hppf_ros.motion.apm.ActionPrimitiveModel` learns from the fitted ``(T, 24)``
parameter sequences. It lives here and not with the command because nothing below
``hppf_ros.commands`` may import from it.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from pathlib import Path

from hppf_ros.data.clips import load_clip
from hppf_ros.model.fit import FittedSequence, fit_sequence
from hppf_ros.motion.apm import ActionPrimitiveModel


def fit_clip(clip: str | Path, rate_hz: float | None = 20.0) -> FittedSequence:
    """Fit a clip (shipped name or npz path) at ``rate_hz`` (None: every sample)."""
    c = load_clip(clip)
    idx = None if rate_hz is None else c.resampled_indices(rate_hz)
    return fit_sequence(c.joints15, c.fps, sample_indices=idx, name=c.name)


def fit_clips(paths: Sequence[str | Path], rate_hz: float,
              log: Callable[[str], None] = print) -> tuple[list[FittedSequence], float]:
    """Fit every clip at ``rate_hz`` (logs each one); the fitted sequences and the seconds."""
    fits = []
    start = time.perf_counter()
    for path in paths:
        t0 = time.perf_counter()
        fitted = fit_clip(path, rate_hz)
        log(f"  fitted {fitted.name}: {fitted.n_frames} frames at {fitted.fps:g} fps, "
            f"mean joint error {fitted.mean_error_mm:.1f} mm, {time.perf_counter() - t0:.1f} s")
        fits.append(fitted)
    return fits, time.perf_counter() - start


def train_model(fits: Sequence[FittedSequence], clusters: int, length: int, seed: int,
                rate_hz: float, pca_components: int | float) -> ActionPrimitiveModel:
    """An APM (C = ``clusters``, D = ``length``) trained on fitted clips sampled at ``rate_hz``.

    ``seed`` seeds the EM initialisation; ``pca_components`` is a component count or a
    fraction of the variance to keep. The clips' names are recorded in the model.
    """
    model = ActionPrimitiveModel(clusters=clusters, length=length,
                                 pca_components=pca_components, seed=seed)
    return model.fit([f.params for f in fits], rate_hz=rate_hz, names=[f.name for f in fits])
