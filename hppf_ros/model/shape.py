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

"""Per-subject body shape: 10 elliptical truncated cones plus the fixed body offsets.

Each part is a frustum in its own frame (see :mod:`hppf_ros.model.kinematics`): the axis
is the part's local +z, from the proximal end (z = 0) to the distal end (z = length); the
cross-section at height z is an ellipse with semi-axis ``r(z)`` along local x and
``aspect * r(z)`` along local y, ``r`` linear from ``radii[k, 0]`` to ``radii[k, 1]``.
One aspect per part (constant shape along the part, hppf.md section 1) keeps the surface
normal's tilt constant around a ring, which is what makes the contour generator of
:func:`hppf_ros.model.points.contour_points` closed-form.

Body size is constant while tracking: the shape is fitted once (:mod:`hppf_ros.model.fit`)
and stored with the fitted sequence.
"""

from __future__ import annotations

import dataclasses
import zipfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros.errors import HppfError
from hppf_ros.model.params import PARTITIONS

#: The 10 parts, in the order of every ``(..., 10, ...)`` array.
PART_NAMES: tuple[str, ...] = (
    "torso", "head",
    "left_upper_arm", "left_lower_arm", "right_upper_arm", "right_lower_arm",
    "left_thigh", "left_shin", "right_thigh", "right_shin",
)
PART_INDEX: dict[str, int] = {n: i for i, n in enumerate(PART_NAMES)}
N_PARTS = len(PART_NAMES)
#: The filter partition (hppf_ros.model.params.PARTITIONS) each part belongs to.
PART_PARTITION: tuple[str, ...] = (
    "torso", "head", "left_arm", "left_arm", "right_arm", "right_arm",
    "left_leg", "left_leg", "right_leg", "right_leg",
)

#: The parts each filter partition is scored by, from the model's part-to-partition map:
#: torso -> torso; head -> head; each arm -> its upper and lower arm; each leg -> its
#: thigh and shin. Every part belongs to exactly one partition, so the partition
#: likelihoods of a level are independent observations, as the per-partition resampling
#: assumes. (The torso partition's parameters also move every other part, but at level 1
#: the limbs are still at the previous frame's values: scoring them would blame the torso
#: for the limbs' motion.)
PARTITION_PARTS: dict[str, np.ndarray] = {
    name: np.flatnonzero(np.array(PART_PARTITION) == name) for name in PARTITIONS
}
for _v in PARTITION_PARTS.values():
    _v.setflags(write=False)
assert sorted(np.concatenate(list(PARTITION_PARTS.values()))) == list(range(N_PARTS))

# Anthropometry used by BodyShape.from_lengths. Limbs are round: the mid-length girth (m)
# of a nominal 1.75 m adult (mid-thigh ~0.5 m, calf ~0.36 m, upper arm ~0.3 m, forearm
# ~0.25 m) scaled by the subject's size (torso + head + left thigh + left shin against
# the nominal adult's, ``_NOMINAL_SIZE_M``), tapering distally by ``_LIMB_TAPER``
# (distal / proximal radius). Girth goes with the person, not with one bone: radii
# proportional to each bone's own length made a subject with short forearms thin-armed,
# and the earlier proportions fell short of these girths on the thigh and shin. Girths
# that fit the real limbs tracked the walk and the punch better (docs/likelihood.md): thinner
# limbs keep their interior points on the silhouette over a wider range of poses, so
# their likelihood peak is broader. The torso is wider than deep and the
# head deeper than wide: head 0.155 m wide x 0.19 m deep over a 0.2 m cranium-and-face
# height, as fractions of the head part's length.
_LIMB_GIRTH_M: dict[str, float] = {
    "upper_arm": 0.30, "lower_arm": 0.25, "thigh": 0.50, "shin": 0.36,
}
_LIMB_TAPER: dict[str, float] = {
    "upper_arm": 0.765, "lower_arm": 0.72, "thigh": 0.66, "shin": 0.625,
}
#: torso + head (thorax to head top) + thigh + shin of the nominal adult (``default``), m.
_NOMINAL_SIZE_M = 0.46 + 0.27 + 0.42 + 0.42
_HEAD_PROPORTIONS = (0.40, 0.45)
_HEAD_ASPECT = 0.8
#: Torso: lateral semi-axis 1.5 x hip half-width at the pelvis, 0.8 x shoulder half-width
#: at the top; depth = lateral / 1.5.
_TORSO_ASPECT = 1.5
_TORSO_BOTTOM_LATERAL = 1.5
_TORSO_TOP_LATERAL = 0.8
#: The head frustum starts this fraction of the thorax-to-head-top distance above the
#: thorax (the rest is the neck, which the model does not draw).
NECK_FRACTION = 0.25
#: ... and ends this fraction of it below the HumanEva ``head`` joint: the toolbox puts
#: that joint a fixed 316.1 mm from the thorax, some 6 cm above the top of a real head
#: (humaneva.md), so a frustum reaching it covers background above every subject's head:
#: the long head tips back to stay on the silhouette and pulls its joints low. Ending it
#: a crown below removes that bias (measured: docs/likelihood.md). The head's radii stay
#: those of the full-length head (its width and depth do not change with the convention).
CROWN_FRACTION = 0.19


class ShapeError(ValueError, HppfError):
    """A body shape file or dictionary is malformed."""


@dataclasses.dataclass(frozen=True)
class BodyShape:
    """Per-subject body dimensions, metres.

    * ``lengths`` (10,): frustum length of each part (PART_NAMES order). For the limbs and
      the torso it is the joint-to-joint bone length; the head frustum is shorter than the
      thorax-to-head-top distance by ``neck_length``.
    * ``radii`` (10, 2): local-x semi-axis at the proximal (z = 0) and distal (z = length)
      end; ``aspect`` (10,): local-y semi-axis / local-x semi-axis.
    * ``hip_half_width``: pelvis centre to each hip joint, along the body's lateral axis.
    * ``shoulder_offset`` (3,): left shoulder joint relative to the thorax (torso top), in
      the torso frame (x forward, y left, z up); the right one has y negated.
    * ``neck_length``: thorax to the head frustum's base along the head axis.
    * ``crown_length``: the head frustum's top to the HumanEva ``head`` joint, further along
      the head axis (see ``CROWN_FRACTION``; 0 in shapes saved before it existed).
    """

    lengths: np.ndarray
    radii: np.ndarray
    aspect: np.ndarray
    hip_half_width: float
    shoulder_offset: np.ndarray
    neck_length: float
    crown_length: float = 0.0

    def __post_init__(self) -> None:
        for name, shape in (("lengths", (N_PARTS,)), ("radii", (N_PARTS, 2)),
                            ("aspect", (N_PARTS,)), ("shoulder_offset", (3,))):
            arr = np.array(getattr(self, name), dtype=float)
            if arr.shape != shape:
                raise ShapeError(f"BodyShape.{name}: expected shape {shape}, got {arr.shape}")
            if not np.all(np.isfinite(arr)):
                raise ShapeError(f"BodyShape.{name}: non-finite values {arr}")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        for name in ("hip_half_width", "neck_length", "crown_length"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if np.any(self.lengths <= 0) or np.any(self.radii <= 0) or np.any(self.aspect <= 0):
            raise ShapeError("BodyShape: lengths, radii and aspects must be positive")
        if self.hip_half_width <= 0 or self.neck_length < 0 or self.crown_length < 0:
            raise ShapeError("BodyShape: hip_half_width must be > 0, neck_length and "
                             "crown_length >= 0")

    # -- construction -------------------------------------------------------------------
    @classmethod
    def from_lengths(cls, bones: Mapping[str, float], hip_half_width: float,
                     shoulder_offset: np.ndarray) -> BodyShape:
        """Shape from bone lengths (m) with radii from the module's anthropometry.

        ``bones`` holds ``torso`` (pelvis to thorax), ``head`` (thorax to head top) and the
        eight limb bones by part name (``left_upper_arm`` ...).
        """
        missing = [n for n in PART_NAMES if n not in bones]
        if missing:
            raise ShapeError(f"BodyShape.from_lengths: missing bone lengths {missing}")
        lengths = np.array([float(bones[n]) for n in PART_NAMES])
        neck = NECK_FRACTION * lengths[PART_INDEX["head"]]
        lengths[PART_INDEX["head"]] -= neck
        radii = np.empty((N_PARTS, 2))
        aspect = np.ones(N_PARTS)
        shoulder_offset = np.asarray(shoulder_offset, dtype=float)
        t = PART_INDEX["torso"]
        radii[t] = (_TORSO_BOTTOM_LATERAL * hip_half_width / _TORSO_ASPECT,
                    _TORSO_TOP_LATERAL * abs(shoulder_offset[1]) / _TORSO_ASPECT)
        aspect[t] = _TORSO_ASPECT
        h = PART_INDEX["head"]
        radii[h] = np.array(_HEAD_PROPORTIONS) * lengths[h]
        aspect[h] = _HEAD_ASPECT
        size = sum(float(bones[n]) for n in ("torso", "head", "left_thigh", "left_shin"))
        for k, name in enumerate(PART_NAMES):
            kind = name.split("_", 1)[-1]
            if kind in _LIMB_GIRTH_M:
                mid = _LIMB_GIRTH_M[kind] / (2 * np.pi) * size / _NOMINAL_SIZE_M
                proximal = 2 * mid / (1 + _LIMB_TAPER[kind])
                radii[k] = (proximal, _LIMB_TAPER[kind] * proximal)
        crown = CROWN_FRACTION * float(bones["head"])
        lengths[h] -= crown
        return cls(lengths, radii, aspect, hip_half_width, shoulder_offset, neck, crown)

    @classmethod
    def default(cls) -> BodyShape:
        """A nominal adult (1.75 m), for tests and when no fitted shape is available."""
        bones = {"torso": 0.46, "head": 0.27,
                 "left_upper_arm": 0.29, "right_upper_arm": 0.29,
                 "left_lower_arm": 0.25, "right_lower_arm": 0.25,
                 "left_thigh": 0.42, "right_thigh": 0.42,
                 "left_shin": 0.42, "right_shin": 0.42}
        return cls.from_lengths(bones, 0.09, np.array([-0.01, 0.185, -0.04]))

    def scaled(self, factor: float) -> BodyShape:
        """The same body ``factor`` times as large: every length, radius and offset (m).

        A person of another size with the same proportions; the aspects do not change.
        """
        f = float(factor)
        if not np.isfinite(f) or f <= 0:
            raise ShapeError(f"BodyShape.scaled: factor must be finite and > 0, got {factor}")
        return BodyShape(self.lengths * f, self.radii * f, self.aspect, self.hip_half_width * f,
                         self.shoulder_offset * f, self.neck_length * f, self.crown_length * f)

    # -- derived ------------------------------------------------------------------------
    def semi_axes(self) -> np.ndarray:
        """``(10, 2, 2)``: [part, end (proximal, distal), axis (x, y)] semi-axes in m."""
        return np.stack([self.radii, self.radii * self.aspect[:, None]], axis=-1)

    @property
    def head_top_distance(self) -> float:
        """Thorax to the HumanEva ``head`` joint, m."""
        return self.neck_length + float(self.lengths[PART_INDEX["head"]]) + self.crown_length

    def bone_lengths(self) -> np.ndarray:
        """``(10,)`` joint-to-joint bone lengths, m (PART_NAMES order).

        The frustum lengths, except the head's: thorax to the ``head`` joint (neck, head
        frustum and crown), the bone ``fit_shape`` measures.
        """
        out = self.lengths.copy()
        out[PART_INDEX["head"]] = self.head_top_distance
        return out

    # -- persistence --------------------------------------------------------------------
    def to_dict(self, prefix: str = "") -> dict[str, np.ndarray]:
        """Arrays for an npz (keys optionally prefixed, e.g. ``shape_``)."""
        return {
            f"{prefix}lengths": self.lengths.copy(),
            f"{prefix}radii": self.radii.copy(),
            f"{prefix}aspect": self.aspect.copy(),
            f"{prefix}hip_half_width": np.array(self.hip_half_width),
            f"{prefix}shoulder_offset": self.shoulder_offset.copy(),
            f"{prefix}neck_length": np.array(self.neck_length),
            f"{prefix}crown_length": np.array(self.crown_length),
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], prefix: str = "",
                  source: str = "shape") -> BodyShape:
        """Inverse of :meth:`to_dict`; ``source`` names the file in error messages."""
        keys = ("lengths", "radii", "aspect", "hip_half_width", "shoulder_offset",
                "neck_length")
        missing = [prefix + k for k in keys if prefix + k not in data]
        if missing:
            raise ShapeError(f"{source}: missing body shape keys {missing}")
        values = {k: np.asarray(data[prefix + k], dtype=float) for k in keys}
        if prefix + "crown_length" in data:
            values["crown_length"] = np.asarray(data[prefix + "crown_length"], dtype=float)
        try:
            return cls(**values)
        except ShapeError as exc:
            raise ShapeError(f"{source}: {exc}") from exc

    def save(self, path: str | Path) -> None:
        """Write the shape to an npz file."""
        np.savez(Path(path), **self.to_dict())

    @classmethod
    def load(cls, path: str | Path) -> BodyShape:
        """Read a shape written by :meth:`save` (or any npz holding its keys)."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (OSError, zipfile.BadZipFile, ValueError) as exc:
            raise ShapeError(f"{path}: cannot read body shape: {exc}") from exc
        return cls.from_dict(data, source=str(path))
