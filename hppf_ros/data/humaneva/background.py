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

"""Empty-scene background recordings and their per-pixel statistics (humaneva.md 6).

Each camera has a few background recordings ``Background_<n>_(<CAM>)`` (HE-I: AVIs at the
data set root; HE-II: image directories per subject). The toolbox's reference background
subtraction models recording ``f`` as one diagonal Gaussian per pixel: the mean and the
population variance (``E[x^2] - E[x]^2``) of the frames as floats in [0, 1], a variance of
exactly 0 replaced by 1e-3, cached as ``Background_(<CAM>).mat`` with cell arrays
``bg_means`` / ``bg_vars``. This module computes, reads and writes those statistics.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Iterator, Sequence
from pathlib import Path

import numpy as np
import scipy.io

from hppf_ros.data.humaneva.errors import HumanEvaError
from hppf_ros.data.humaneva.images import ImageDirectory, VideoFile, open_images
from hppf_ros.data.humaneva.mocap import read_mat

#: Variance given to pixels that never changed (e.g. saturated), as the toolbox does.
ZERO_VARIANCE_REPLACEMENT = 1e-3


@dataclasses.dataclass(frozen=True)
class BackgroundStats:
    """Per recording: ``means[f]``, ``variances[f]`` ``(H, W, 3)`` float64, images in [0, 1]."""

    means: list[np.ndarray]
    variances: list[np.ndarray]
    source: str

    @property
    def n_sets(self) -> int:
        """Number of background recordings (mixture components)."""
        return len(self.means)


class BackgroundFrames(Sequence[np.ndarray]):
    """All frames of a camera's background recordings, in recording order, read lazily.

    Real recordings hold hundreds of frames per camera, so frames are decoded on access
    rather than held in memory. Items are ``(H, W, 3)`` uint8 RGB.
    """

    def __init__(self, sources: Sequence[ImageDirectory | VideoFile]):
        self.sources = list(sources)
        self._index = [(i, k) for i, s in enumerate(self.sources) for k in s.ordinals()]

    def __len__(self) -> int:
        return len(self._index)

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(len(self)))]
        s, k = self._index[i]
        return self.sources[s].read(k)

    def __iter__(self) -> Iterator[np.ndarray]:
        for s, k in self._index:
            yield self.sources[s].read(k)


def open_background(paths: Sequence[Path]) -> BackgroundFrames:
    """The background recordings at ``paths`` (videos or image directories)."""
    return BackgroundFrames([open_images(p) for p in paths])


def compute_stats(frames: BackgroundFrames) -> BackgroundStats:
    """Mean and population variance per recording, as ``BackgroundSubtraction.m``."""
    means, variances = [], []
    for source in frames.sources:
        total = total_sq = None
        n = 0
        for k in source.ordinals():
            img = source.read(k).astype(np.float64) / 255.0
            if total is None:
                total, total_sq = img.copy(), img**2
            else:
                if img.shape != total.shape:
                    raise HumanEvaError(
                        f"{source.where(k)}: image size {img.shape[1]}x{img.shape[0]} differs "
                        f"from the recording's {total.shape[1]}x{total.shape[0]}"
                    )
                total += img
                total_sq += img**2
            n += 1
        if total is None:
            raise HumanEvaError(f"{source.path}: background recording has no frames")
        mean = total / n
        var = total_sq / n - mean**2
        var[var == 0.0] = ZERO_VARIANCE_REPLACEMENT
        means.append(mean)
        variances.append(var)
    if not means:
        raise HumanEvaError("no background recordings to compute statistics from")
    return BackgroundStats(means, variances, ", ".join(str(s.path) for s in frames.sources))


def _cell_list(x: object, what: str, path: Path) -> list[np.ndarray]:
    arr = np.asarray(x, dtype=object) if not isinstance(x, np.ndarray) else x
    if arr.dtype != object:  # a single H x W x 3 array saved without a cell
        items = [arr]
    else:
        items = list(arr.ravel(order="F"))
    out = []
    for i, item in enumerate(items):
        a = np.asarray(item, dtype=np.float64)
        if a.ndim == 2:
            a = a[:, :, None]
        if a.ndim != 3:
            raise HumanEvaError(f"{path}: {what}{{{i + 1}}} has shape {a.shape}, expected HxWx3")
        out.append(a)
    return out


def load_stats(path: str | Path) -> BackgroundStats:
    """Read a toolbox ``Background_(<CAM>).mat`` (``bg_means``, ``bg_vars`` cell arrays)."""
    path = Path(path)
    data = read_mat(path, "background statistics")
    missing = [k for k in ("bg_means", "bg_vars") if k not in data]
    if missing:
        raise HumanEvaError(f"{path}: missing variables {missing} (expected bg_means, bg_vars)")
    means = _cell_list(data["bg_means"], "bg_means", path)
    variances = _cell_list(data["bg_vars"], "bg_vars", path)
    if len(means) != len(variances) or any(
            m.shape != v.shape for m, v in zip(means, variances, strict=False)):
        raise HumanEvaError(f"{path}: bg_means and bg_vars do not match in number or shape")
    return BackgroundStats(means, variances, str(path))


def write_stats(path: str | Path, stats: BackgroundStats) -> None:
    """Write statistics the way the toolbox caches them (1xF cells ``bg_means``, ``bg_vars``)."""
    def cells(items: list[np.ndarray]) -> np.ndarray:
        c = np.empty((1, len(items)), dtype=object)
        for i, a in enumerate(items):
            c[0, i] = a
        return c

    scipy.io.savemat(str(path), {"bg_means": cells(stats.means),
                                 "bg_vars": cells(stats.variances)}, do_compression=True)
