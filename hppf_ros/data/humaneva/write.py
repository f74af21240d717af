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

"""Writers for the HumanEva mocap formats, used by the synthetic-sequence generator.

The files must be indistinguishable in structure from what the HumanEva toolbox caches
from a Vicon ``.c3d`` (humaneva.md 7.4), so that the same reader serves real and synthetic
data. ``write_mp`` lives in :mod:`~hppf_ros.data.humaneva.mp` next to its reader and is
re-exported here.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np
import scipy.io

from hppf_ros.data.humaneva.errors import HumanEvaError
from hppf_ros.data.humaneva.mocap import DEFAULT_RATE_HZ
from hppf_ros.data.humaneva.mp import write_mp

__all__ = ["write_mocap_mat", "write_mp"]

_PARAM_FIELDS = ("name", "datatype", "dim", "data", "description")
_GROUP_FIELDS = ("name", "description", "Parameter")


def _cell(value: object) -> np.ndarray:
    """A MATLAB 1x1 cell holding ``value`` (readc3d wraps every name this way)."""
    c = np.empty((1, 1), dtype=object)
    c[0, 0] = value
    return c


def _struct_array(fields: Sequence[str], rows: Sequence[tuple]) -> np.ndarray:
    arr = np.empty((1, len(rows)), dtype=[(f, object) for f in fields])
    for i, row in enumerate(rows):
        arr[0, i] = row
    return arr


def write_mocap_mat(
    path: str | Path,
    markers_mm: np.ndarray,
    labels: Sequence[str],
    rate_hz: float = DEFAULT_RATE_HZ,
) -> None:
    """Write a toolbox-style mocap ``.mat`` (format 5).

    ``markers_mm`` is ``(rows, points, 3)`` in mm (missing points as exact zeros, as in
    c3d); ``labels`` names the points in order. Variables: ``Markers``, ``VideoFrameRate``
    and ``ParameterGroup`` (1xG struct array; group ``POINT`` with ``LABELS`` as a 1xN cell
    of strings, datatype -1, plus ``USED``, ``UNITS`` and ``RATE``).
    """
    markers = np.asarray(markers_mm, dtype=float)
    labels = [str(s) for s in labels]
    if markers.ndim != 3 or markers.shape[2] != 3:
        raise HumanEvaError(f"{path}: markers must be (rows, points, 3), got {markers.shape}")
    if markers.shape[1] != len(labels):
        raise HumanEvaError(
            f"{path}: {len(labels)} labels for {markers.shape[1]} marker points"
        )
    n = len(labels)
    label_cells = np.empty((1, n), dtype=object)
    for i, s in enumerate(labels):
        label_cells[0, i] = s
    width = max([4, *map(len, labels)])
    point_params = _struct_array(_PARAM_FIELDS, [
        (_cell("LABELS"), np.array([[-1.0]]), np.array([[width, n]], dtype=float),
         label_cells, _cell("Point labels")),
        (_cell("USED"), np.array([[2.0]]), np.zeros((0, 0)), np.array([[float(n)]]),
         _cell("Number of points used")),
        (_cell("UNITS"), np.array([[-1.0]]), np.array([[2.0]]), _cell("mm"),
         _cell("Units used")),
        (_cell("RATE"), np.array([[4.0]]), np.zeros((0, 0)), np.array([[float(rate_hz)]]),
         _cell("Point rate")),
    ])
    groups = _struct_array(_GROUP_FIELDS, [
        (_cell("POINT"), _cell("3-D point parameters"), point_params),
    ])
    scipy.io.savemat(
        str(path),
        {
            "Markers": markers,
            "VideoFrameRate": np.array([[float(rate_hz)]]),
            "ParameterGroup": groups,
        },
        format="5",
        do_compression=True,
    )
