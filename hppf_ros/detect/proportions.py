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


"""Body shape from stature alone: segment lengths as fractions of the body's length.

Without ground-truth joints there is nothing to fit the shape to (``model.fit.fit_shape``)
until the tracker has run; the detector measures the top of the visual hull above the
floor and this module turns it into a :class:`BodyShape`.

The fractions are in the package's own joint convention (HumanEva's 15 joints, as
``fit_shape`` places them), not anatomical landmarks: Winter's stature fractions (2009,
Fig. 4.1) describe the skin's landmarks, and in this convention they put the shoulders
0.13 m too low and the forearm 0.04 m too long (docs/detection.md). ``stature_m`` here is
the body's *length* ``L``: shin + thigh + torso (pelvis to thorax) + thorax to the
``head`` joint in the clip's own convention (its head end; HumanEva's head joint, the
bone the shape gets, is a constant :data:`HEAD_BONE_M` from the thorax). Every fraction
of :data:`SEGMENT_FRACTIONS`, the hip half-width and the shoulder offset is the mean,
over the shipped CMU mocap subjects 02, 05, 06, 09 and 13 (``fit_shape`` of each
subject's clips), of that quantity over the subject's ``L``; subject 07 is left out
because the default synthetic sequence renders it. Left and right limbs share their mean.

The hull's top is the drawn head's top: the ``head`` joint stands ``crown_length`` (a
fraction :data:`~hppf_ros.model.shape.CROWN_FRACTION` of the head bone) above it, and while
walking the head joint is :data:`WALKING_HEAD_FRACTION` of ``L`` above the ankles (the same
subjects' walks, median) and the ankles ``ANKLE_HEIGHT_FRACTION`` of the top above the
floor, so ``L = top (1 - ANKLE_HEIGHT_FRACTION) / HULL_TOP_FRACTION``.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.errors import HppfError
from hppf_ros.model.shape import CROWN_FRACTION, BodyShape

#: Bone length over the body's length ``L`` (module docstring), by bone kind.
SEGMENT_FRACTIONS: dict[str, float] = {
    "torso": 0.2819, "head": 0.1791,
    "upper_arm": 0.1932, "lower_arm": 0.1168, "thigh": 0.2592, "shin": 0.2797,
}
#: The ``head`` bone (thorax joint to HumanEva's ``head`` joint) the shape gets, m: not a
#: fraction of ``L``. The HumanEva toolbox puts the head joint a constant 316.103 mm from
#: the torso marker TRXO (``data.humaneva.body_pose.HEAD_LENGTH_MM``) and the thorax joint
#: a few mm from TRXO (``data.synth.markers``), so every subject's ground truth has the
#: same head bone (``fit_shape``: 311 mm for both rendered CMU subjects, 02 and 07; the
#: fraction gave 277-290 mm). ``SEGMENT_FRACTIONS["head"]`` is the clip's own neck to
#: head top, which only defines ``L`` (the hull top's height).
HEAD_BONE_M = 0.311
#: Hip half-width and shoulder offset (thorax frame: forward, lateral, up) over ``L``.
HIP_HALF_WIDTH_FRACTION = 0.0575
SHOULDER_OFFSET_FRACTION = (-0.0045, 0.1163, 0.0383)
#: Ankle joint height above the floor, fraction of the hull's top.
ANKLE_HEIGHT_FRACTION = 0.039
#: Head joint height above the ankles while walking, over ``L`` (median over the walks).
WALKING_HEAD_FRACTION = 0.9696
#: The hull's top (the drawn head's top while walking) over ``L``.
HULL_TOP_FRACTION = WALKING_HEAD_FRACTION - CROWN_FRACTION * SEGMENT_FRACTIONS["head"]
#: Statures (m) a detection may report: outside, the hull is not an adult standing.
STATURE_RANGE_M = (1.2, 2.2)


class ProportionError(ValueError, HppfError):
    """A stature outside :data:`STATURE_RANGE_M`."""


def bone_lengths(stature_m: float) -> dict[str, float]:
    """Bone length (m) by part name (``BodyShape.from_lengths`` keys) for ``stature_m``."""
    low, high = STATURE_RANGE_M
    if not low <= stature_m <= high:
        raise ProportionError(f"stature {stature_m:.3f} m: expected {low}-{high} m")
    out = {}
    for kind, fraction in SEGMENT_FRACTIONS.items():
        sides = ("",) if kind in ("torso", "head") else ("left_", "right_")
        for side in sides:
            out[side + kind] = fraction * stature_m
    out["head"] = HEAD_BONE_M
    return out


def shape_from_stature(stature_m: float) -> BodyShape:
    """The tracker's body shape for an adult of body length ``stature_m`` (module docstring)."""
    return BodyShape.from_lengths(bone_lengths(stature_m), HIP_HALF_WIDTH_FRACTION * stature_m,
                                  np.asarray(SHOULDER_OFFSET_FRACTION) * stature_m)


def stature_from_hull_top(top_m: float) -> float:
    """The body's length ``L`` (m) of a walker whose hull reaches ``top_m`` (docstring).

    The hull's top is measured from the floor, the walking head height from the ankles:
    the ankles' height (:data:`ANKLE_HEIGHT_FRACTION` of the top) comes off first.
    """
    return top_m * (1.0 - ANKLE_HEIGHT_FRACTION) / HULL_TOP_FRACTION
