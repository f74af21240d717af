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

"""Action primitive model files: one npz, plain arrays only (no pickle).

Layout: metadata keys (``format``, ``format_version``, ``bfvs``, ``clusters``, ``length``,
``pca_components``, ``seed``, ``prior_count``, ``rate_hz``, ``package_version``,
``training_names``, ``n_aps``) and, per BFV kind, ``<bfv>.<field>`` for each field of
:attr:`KindModel.STORED`. Symmetric covariances are stored as their upper triangle
(``<bfv>.<field>`` holds ``(C, m (m + 1) / 2)``), which halves the shipped file; Cholesky
factors are recomputed on load. The file is written to a temporary sibling and renamed, so a
failed save leaves no half-written model behind.
"""

from __future__ import annotations

import os
import tempfile
import zipfile
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros.motion.stats import APMError, KindModel

FORMAT = "hppf_apm"
FORMAT_VERSION = 1
_SYMMETRIC = ("cov", "nbfv_cov", "diff_cov")
#: Metadata keys and how to turn the stored 0-d/1-d arrays back into Python values.
_META: dict[str, Any] = {
    "clusters": int, "length": int, "seed": int, "prior_count": float, "rate_hz": float,
    "package_version": str,
    "training_names": lambda a: [str(x) for x in a],
    "n_aps": lambda a: [int(x) for x in a],
    "pca_components": lambda a: a.item(),
}


def _pack(cov: np.ndarray) -> np.ndarray:
    iu = np.triu_indices(cov.shape[-1])
    return cov[:, iu[0], iu[1]]


def _unpack(packed: np.ndarray, what: str) -> np.ndarray:
    if packed.ndim != 2:
        raise APMError(f"{what}: expected (C, m (m + 1) / 2) packed covariances, "
                       f"got shape {packed.shape}")
    c, n = packed.shape
    m = int(round((np.sqrt(8 * n + 1) - 1) / 2))
    if m * (m + 1) // 2 != n:
        raise APMError(f"{what}: {n} values are not the upper triangle of a square matrix")
    iu = np.triu_indices(m)
    out = np.zeros((c, m, m))
    out[:, iu[0], iu[1]] = packed
    out[:, iu[1], iu[0]] = packed
    return out


def write_model(path: str | Path, kinds: dict[str, KindModel], meta: dict[str, Any]) -> None:
    """Write kinds and metadata (keys of ``_META``) to ``path`` (an ``.npz``)."""
    path = Path(path)
    arrays: dict[str, np.ndarray] = {
        "format": np.array(FORMAT), "format_version": np.array(FORMAT_VERSION),
        "bfvs": np.array(list(kinds)),
    }
    for key in _META:
        arrays[key] = np.array(meta[key])
    for name, kind in kinds.items():
        for field, value in kind.arrays().items():
            arrays[f"{name}.{field}"] = _pack(value) if field in _SYMMETRIC else value
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            np.savez_compressed(fh, **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def read_model(path: str | Path) -> tuple[dict[str, KindModel], dict[str, Any]]:
    """Read a file written by :func:`write_model`; errors name the file and the key."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, zipfile.BadZipFile, ValueError, EOFError) as exc:
        raise APMError(f"{path}: cannot read action primitive model: {exc}") from exc
    if str(data.get("format", "")) != FORMAT:
        raise APMError(f"{path}: not an action primitive model file (no format={FORMAT!r})")
    if int(data["format_version"]) != FORMAT_VERSION:
        raise APMError(f"{path}: format version {int(data['format_version'])}, this "
                       f"package reads version {FORMAT_VERSION}")
    names = [str(n) for n in data.get("bfvs", [])]
    needed = list(_META) + [f"{n}.{f}" for n in names for f in KindModel.STORED]
    missing = [k for k in needed if k not in data]
    if missing:
        raise APMError(f"{path}: action primitive model is missing keys {missing}")
    meta = {key: conv(data[key]) for key, conv in _META.items()}
    kinds: dict[str, KindModel] = {}
    for name in names:
        fields = {}
        for field in KindModel.STORED:
            value = data[f"{name}.{field}"]
            fields[field] = (_unpack(value, f"{path}: {name}.{field}") if field in _SYMMETRIC
                             else value)
        try:
            kinds[name] = KindModel(name=name, **fields)
        except APMError as exc:
            raise APMError(f"{path}: {exc}") from None
    return kinds, meta
