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


"""Body shape from stature alone: adult segment lengths as fractions of height.

Without ground-truth joints there is nothing to fit the shape to (``model.fit.fit_shape``)
until the tracker has run; the detector measures the subject's stature (the top of the
visual hull above the floor) and this module turns it into a :class:`BodyShape`.

Segment lengths are the fractions of stature ``H`` of Winter, *Biomechanics and Motor
Control of Human Movement* (4th ed., 2009, Fig. 4.1), after Drillis & Contini (1966),
*Body segment parameters*, Rep. 1166-03, New York University:

* upper arm (shoulder to elbow) 0.186 H, forearm (elbow to wrist) 0.146 H;
* thigh (hip to knee) 0.245 H, shank (knee to ankle) 0.246 H;
* heights above the floor: ankle 0.039 H, hip (greater trochanter) 0.530 H, shoulder
  0.818 H, top of the head 1.0 H.

The torso bone (HumanEva pelvis -> thorax, the hip-centre midpoint to the neck base) is
the hip-to-shoulder height difference ``(0.818 - 0.530) H``; the head bone (thorax to the
head joint) the rest, ``(1 - 0.818) H``. Winter's figure gives breadths at the body's
surface (bi-acromial 0.259 H, hip 0.191 H), not the joint centres the model needs, so
the hip half-width and the shoulder offset are the package's nominal adult's
(:meth:`BodyShape.default`, 1.75 m) scaled by ``H / 1.75``.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.errors import HppfError
from hppf_ros.model.shape import BodyShape

#: Stature of :meth:`BodyShape.default`, m.
NOMINAL_STATURE_M = 1.75
#: Segment lengths (fractions of stature) by bone (see the module docstring).
SEGMENT_FRACTIONS: dict[str, float] = {
    "torso": 0.818 - 0.530, "head": 1.0 - 0.818,
    "upper_arm": 0.186, "lower_arm": 0.146, "thigh": 0.245, "shin": 0.246,
}
#: Ankle joint height above the floor, fraction of stature.
ANKLE_HEIGHT_FRACTION = 0.039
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
    return out


def shape_from_stature(stature_m: float) -> BodyShape:
    """The tracker's body shape for an adult of ``stature_m`` metres (module docstring)."""
    nominal = BodyShape.default()
    scale = stature_m / NOMINAL_STATURE_M
    return BodyShape.from_lengths(bone_lengths(stature_m), nominal.hip_half_width * scale,
                                  np.asarray(nominal.shoulder_offset) * scale)
