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

"""Motion-capture trials: the toolbox's ``.mat`` cache of a Vicon ``.c3d`` (humaneva.md 3.1).

A trial is ``Markers`` (rows, points, 3) in mm plus the point labels from
``ParameterGroup`` -> group ``POINT`` -> parameter ``LABELS``. Labels are found the way the
toolbox's ``MarkerName2MarkerId`` does (MATLAB ``findstr``: either string contained in the
other, last matching group/parameter wins), because real label lists carry subject
prefixes (``S2:LASI``), ``*12`` placeholders and Plug-in-Gait outputs (``LHipAngles``).
Unlike the toolbox, a required name must resolve to exactly one point: several candidates
are narrowed to the one whose label equals the name after dropping a ``prefix:``, else
the file is rejected, naming the candidates. Which variant matched is recorded
(:class:`LabelMatch`) so that a converted bag can say how its ground truth was found.

v7.3 (HDF5) ``.mat`` files are not readable by SciPy (and h5py is not a dependency);
they are recognised from their header and rejected with the way out: re-save as v7 in
MATLAB or Octave (``save(f, '-v7')``).
"""

from __future__ import annotations

import dataclasses
import logging
import struct
import zlib
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import scipy.io

from hppf_ros.data.humaneva.errors import HumanEvaError

_LOG = logging.getLogger(__name__)

#: Rate written into fabricated files and assumed when ``VideoFrameRate`` is absent.
DEFAULT_RATE_HZ = 120.0


@dataclasses.dataclass(frozen=True)
class LabelMatch:
    """How one requested marker name was found.

    ``index`` is 0-based into the point axis of ``Markers``; ``variant`` is ``"exact"``
    (label == name), ``"prefixed"`` (``<subject>:<name>``) or ``"substring"`` (any other
    label accepted by the toolbox's rule).
    """

    name: str
    index: int
    label: str
    variant: str


@dataclasses.dataclass(frozen=True)
class MocapTrial:
    """One motion-capture trial; ``markers`` in mm, row ``r`` (1-based) is ``markers[r-1]``."""

    path: Path
    markers: np.ndarray
    labels: tuple[str, ...]
    rate_hz: float

    @property
    def n_rows(self) -> int:
        """Number of mocap rows (c3d frames)."""
        return int(self.markers.shape[0])

    def candidates(self, name: str) -> list[int]:
        """Point indices the toolbox would return for ``name`` (``findstr`` both ways)."""
        return [i for i, lab in enumerate(self.labels) if lab and (name in lab or lab in name)]

    def match(self, name: str) -> LabelMatch | None:
        """The unique point for ``name``, or None if no label matches.

        Raises :class:`HumanEvaError` if several labels match and none equals the name
        after dropping a subject prefix.
        """
        cands = self.candidates(name)
        if not cands:
            return None
        if len(cands) > 1:
            found = [self.labels[i] for i in cands]
            exact = [i for i in cands if self.labels[i] == name]
            if len(exact) != 1:
                exact = [i for i in cands if _strip_prefix(self.labels[i]) == name]
            if len(exact) != 1:
                raise HumanEvaError(
                    f"{self.path}: marker name {name!r} is ambiguous: labels {found} all match "
                    f"(expected exactly one label {name!r} or '<subject>:{name}')"
                )
            _LOG.info("%s: %r matches labels %s; using %r", self.path, name, found,
                      self.labels[exact[0]])
            cands = exact
        i = cands[0]
        label = self.labels[i]
        if label == name:
            variant = "exact"
        elif _strip_prefix(label) == name:
            variant = "prefixed"
        else:
            variant = "substring"
        return LabelMatch(name, i, label, variant)

    def resolve(self, names: Iterable[str | tuple[str, ...]]) -> dict[str, LabelMatch]:
        """Resolve required names; a tuple is a set of alternatives (lowest index wins).

        The result is keyed by the name, or by ``"A|B"`` for alternatives. Every missing
        or ambiguous name is reported at once, in one :class:`HumanEvaError`.
        """
        out: dict[str, LabelMatch] = {}
        missing: list[str] = []
        ambiguous: list[str] = []
        for entry in names:
            alternatives = (entry,) if isinstance(entry, str) else tuple(entry)
            found: list[LabelMatch] = []
            was_ambiguous = False
            for alt in alternatives:
                try:
                    m = self.match(alt)
                except HumanEvaError as exc:
                    ambiguous.append(str(exc).split(": ", 1)[1])
                    was_ambiguous = True
                    continue
                if m is not None:
                    found.append(m)
            if found:
                out["|".join(alternatives)] = min(found, key=lambda m: m.index)
            elif not was_ambiguous:
                missing.append(" or ".join(alternatives))
        if missing or ambiguous:
            parts = []
            if missing:
                parts.append(f"missing required marker labels {missing}")
            parts.extend(ambiguous)
            raise HumanEvaError(
                f"{self.path}: " + "; ".join(parts) + f" (file has {len(self.labels)} labels)"
            )
        for m in out.values():
            if m.index >= self.markers.shape[1]:
                raise HumanEvaError(
                    f"{self.path}: label {m.label!r} is point {m.index + 1} but Markers has only "
                    f"{self.markers.shape[1]} points"
                )
        return out


def _strip_prefix(label: str) -> str:
    return label.rsplit(":", 1)[-1].strip()


def mat_version(path: Path) -> str:
    """``"4"``, ``"5"`` (v5/v6/v7) or ``"7.3"`` from the MAT-file header."""
    with path.open("rb") as fh:
        head = fh.read(128)
    if len(head) < 128 or not head.startswith(b"MATLAB"):
        return "4"
    endian = head[126:128]
    order = "little" if endian == b"IM" else "big"
    version = int.from_bytes(head[124:126], order)
    return "7.3" if version == 0x0200 else "5"


#: What SciPy raises on an empty, truncated or corrupt ``.mat`` (MatReadError is an
#: ``Exception`` only; zlib and struct errors come from cut-off compressed elements).
_MAT_READ_ERRORS = (scipy.io.matlab.MatReadError, ValueError, TypeError, OSError,
                    NotImplementedError, EOFError, IndexError, zlib.error, struct.error)


def read_mat(path: Path, what: str, **options: Any) -> dict[str, Any]:
    """``scipy.io.loadmat(path, **options)``; an unreadable file is a :class:`HumanEvaError`.

    ``what`` says what the file should hold (``"mocap"``), for the message.
    """
    if path.is_file() and path.stat().st_size == 0:
        raise HumanEvaError(f"{path}: empty MATLAB {what} file (0 bytes)")
    try:
        return scipy.io.loadmat(str(path), **options)
    except _MAT_READ_ERRORS as exc:
        raise HumanEvaError(f"{path}: not a readable MATLAB {what} file (truncated or "
                            f"corrupt: {exc})") from exc


def load_mocap(path: str | Path) -> MocapTrial:
    """Read a toolbox mocap ``.mat`` (``Markers`` + ``ParameterGroup`` POINT:LABELS)."""
    path = Path(path)
    if not path.is_file():
        raise HumanEvaError(f"{path}: mocap .mat file not found")
    if mat_version(path) == "7.3":
        raise HumanEvaError(
            f"{path}: is a MATLAB v7.3 (HDF5) file, which this reader cannot load (SciPy "
            f"reads v5/v7 only); re-save it as v7 in MATLAB or Octave: load it, then "
            f"save(file, '-v7')"
        )
    data = read_mat(path, "mocap", struct_as_record=False, squeeze_me=False,
                    chars_as_strings=True)
    variables = sorted(k for k in data if not k.startswith("__"))
    if "Markers" not in data:
        raise HumanEvaError(
            f"{path}: no variable 'Markers' (expected Markers (rows, points, 3) in mm; "
            f"has {variables})"
        )
    markers = np.asarray(data["Markers"])
    if markers.ndim != 3 or markers.shape[2] != 3 or not np.issubdtype(markers.dtype, np.number):
        raise HumanEvaError(
            f"{path}: Markers has shape {markers.shape} dtype {markers.dtype}; "
            f"expected numeric (rows, points, 3)"
        )
    if "ParameterGroup" not in data:
        raise HumanEvaError(
            f"{path}: no variable 'ParameterGroup' (needed for the POINT:LABELS marker names; "
            f"has {variables})"
        )
    labels = _point_labels(data["ParameterGroup"], path)
    if len(labels) != markers.shape[1]:
        _LOG.warning(
            "%s: %d labels for %d points in Markers", path, len(labels), markers.shape[1]
        )
    rate = DEFAULT_RATE_HZ
    if "VideoFrameRate" in data and np.size(data["VideoFrameRate"]) >= 1:
        rate = float(np.asarray(data["VideoFrameRate"], dtype=float).ravel()[0])
    return MocapTrial(path, markers.astype(float, copy=False), tuple(labels), rate)


def _point_labels(groups: Any, path: Path) -> list[str]:
    """POINT:LABELS as the toolbox finds them (last group/parameter whose name matches)."""
    group = None
    for g in _items(groups):
        if _findstr(_text(_field(g, "name")), "POINT"):
            group = g
    if group is None:
        raise HumanEvaError(f"{path}: ParameterGroup has no group named 'POINT'")
    params = [p for p in _items(_field(group, "Parameter")) if _findstr(_text(_field(p, "name")),
                                                                          "LABELS")]
    if not params:
        raise HumanEvaError(f"{path}: ParameterGroup POINT has no parameter 'LABELS'")
    return [s.rstrip() for s in _strings(_field(params[-1], "data"))]


def _findstr(a: str, b: str) -> bool:
    return bool(a) and (a in b or b in a)


def _field(struct: Any, name: str) -> Any:
    if hasattr(struct, "_fieldnames"):
        return getattr(struct, name, None)
    if isinstance(struct, np.void) and struct.dtype.names and name in struct.dtype.names:
        return struct[name]
    return None


def _items(x: Any) -> list[Any]:
    """Elements of a MATLAB struct array (any shape) as a flat list."""
    if x is None:
        return []
    if isinstance(x, np.ndarray):
        return list(x.ravel(order="F"))
    return [x]


def _strings(x: Any) -> list[str]:
    """All strings inside a MATLAB cell/char value, in MATLAB (column-major) order."""
    if x is None:
        return []
    if isinstance(x, str):
        return [x]
    if isinstance(x, bytes):
        return [x.decode("latin-1")]
    if isinstance(x, np.ndarray):
        if x.dtype.kind in "US":
            return [str(s) for s in x.ravel(order="F")]
        out: list[str] = []
        for e in x.ravel(order="F"):
            out.extend(_strings(e))
        return out
    return [str(x)]


def _text(x: Any) -> str:
    parts = _strings(x)
    return parts[0].strip() if parts else ""


def describe_matches(matches: Sequence[LabelMatch]) -> dict[str, Any]:
    """Summary of how labels were matched: counts per variant, non-exact labels, prefixes."""
    counts = {"exact": 0, "prefixed": 0, "substring": 0}
    unusual: dict[str, str] = {}
    prefixes: set[str] = set()
    for m in matches:
        counts[m.variant] += 1
        if m.variant != "exact":
            unusual[m.name] = m.label
        if m.variant == "prefixed":
            prefixes.add(m.label.rsplit(":", 1)[0] + ":")
    return {"counts": counts, "non_exact": unusual, "prefixes": sorted(prefixes)}
