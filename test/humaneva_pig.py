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

"""Test helper: Vicon Plug-in-Gait marker sets from joint centres (humaneva.md 3.2, 7.4).

Reader tests need mocap files the real reader cannot tell from Vicon
output: every PiG bone as four points ``XXXO, XXXP, XXXA, XXXL`` (origin, origin + s*z
proximal, + s*x anterior, + s*y left; s = segment length for femur, tibia, humerus and
radius so that ``LFEP`` is the hip, 100 mm otherwise) and the raw physical markers the
toolbox tests for validity and takes the shape parameters from. Segment axes: trunk,
head and clavicles take the heading (``anterior``, made horizontal) with z up; a limb's
z points from its origin to its proximal joint and x is the heading made orthogonal to z.
Raw markers sit at fixed, plausible offsets (mm, segment frame) from a joint centre.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

#: Joint centres the caller provides (mm, world frame), by their PiG origin names.
PIG_CENTRES: tuple[str, ...] = (
    "PELO", "TRXO", "HEDO", "LFEP", "LFEO", "LTIO", "RFEP", "RFEO", "RTIO",
    "LCLO", "LHUO", "LRAO", "RCLO", "RHUO", "RRAO",
)

# bone prefix -> (origin centre, proximal centre or None for a trunk-aligned segment)
_BONES: dict[str, tuple[str, str | None]] = {
    "PEL": ("PELO", None), "TRX": ("TRXO", None), "HED": ("HEDO", None),
    "LFE": ("LFEO", "LFEP"), "LTI": ("LTIO", "LFEO"),
    "RFE": ("RFEO", "RFEP"), "RTI": ("RTIO", "RFEO"),
    "LCL": ("LCLO", None), "LHU": ("LHUO", "LCLO"), "LRA": ("LRAO", "LHUO"),
    "RCL": ("RCLO", None), "RHU": ("RHUO", "RCLO"), "RRA": ("RRAO", "RHUO"),
}
_TRUNK_SCALE_MM = 100.0


def _left_right(name: str, bone: str, offset: tuple[float, float, float]
                ) -> dict[str, tuple[str, tuple[float, float, float]]]:
    x, y, z = offset
    return {"L" + name: ("L" + bone, (x, y, z)), "R" + name: ("R" + bone, (x, -y, z))}


# raw marker -> (bone whose origin and axes it hangs off, offset in that bone frame, mm)
RAW_MARKERS: dict[str, tuple[str, tuple[float, float, float]]] = {
    "CLAV": ("TRX", (60.0, 0.0, 10.0)), "STRN": ("TRX", (80.0, 0.0, -180.0)),
    "C7": ("TRX", (-80.0, 0.0, 40.0)), "T10": ("TRX", (-120.0, 0.0, -200.0)),
    "RBAK": ("TRX", (-110.0, -80.0, -120.0)),
    "LASI": ("PEL", (60.0, 125.0, 0.0)), "RASI": ("PEL", (60.0, -125.0, 0.0)),
    "LPSI": ("PEL", (-100.0, 45.0, 0.0)), "RPSI": ("PEL", (-100.0, -45.0, 0.0)),
    "LFHD": ("HED", (80.0, 60.0, 30.0)), "RFHD": ("HED", (80.0, -60.0, 30.0)),
    "LBHD": ("HED", (-80.0, 60.0, 30.0)), "RBHD": ("HED", (-80.0, -60.0, 30.0)),
    **_left_right("SHO", "CL", (0.0, 10.0, 40.0)),
    **_left_right("UPA", "HU", (-30.0, 40.0, 150.0)),
    **_left_right("ELB", "HU", (-40.0, 0.0, 0.0)),
    **_left_right("FRM", "RA", (0.0, 40.0, 120.0)),
    **_left_right("WRA", "RA", (0.0, 30.0, 0.0)),
    **_left_right("WRB", "RA", (0.0, -30.0, 0.0)),
    **_left_right("FIN", "RA", (0.0, 0.0, -80.0)),
    **_left_right("THI", "FE", (0.0, 80.0, 200.0)),
    **_left_right("KNE", "FE", (0.0, 50.0, 0.0)),
    **_left_right("TIB", "TI", (0.0, 50.0, 200.0)),
    **_left_right("ANK", "TI", (0.0, 40.0, 0.0)),
    **_left_right("HEE", "TI", (-60.0, 0.0, -40.0)),
    **_left_right("TOE", "TI", (150.0, 0.0, -60.0)),
}


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _bone_axes(centres: Mapping[str, np.ndarray], anterior: np.ndarray, bone: str
               ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Unit x (anterior), y (left), z (proximal/up) axes ``(T, 3)`` each."""
    origin, proximal = _BONES[bone]
    if proximal is None:
        z = np.broadcast_to(np.array([0.0, 0.0, 1.0]), anterior.shape)
    else:
        z = _unit(centres[proximal] - centres[origin])
    x = _unit(anterior - np.sum(anterior * z, axis=-1, keepdims=True) * z)
    y = np.cross(z, x)
    return x, y, z


def pig_markers(
    centres: Mapping[str, np.ndarray],
    anterior: np.ndarray,
    order: str = "PAL",
    raw_offsets: Mapping[str, tuple[str, tuple[float, float, float]]] | None = None,
) -> tuple[np.ndarray, list[str]]:
    """Plug-in-Gait points for ``T`` frames: ``(markers (T, P, 3) mm, labels)``.

    ``centres`` maps every name of :data:`PIG_CENTRES` to ``(T, 3)`` (or ``(3,)``) mm;
    ``anterior`` is the body's heading ``(T, 3)`` or ``(3,)``. Labels are the 13 quartets
    (``O`` then ``order``, which is ``"PAL"`` in real files; another permutation is only
    useful to test label-order checks) followed by the 39 raw markers of
    :data:`RAW_MARKERS` (or ``raw_offsets``).
    """
    if sorted(order) != ["A", "L", "P"]:
        raise ValueError(f"order must be a permutation of 'PAL', got {order!r}")
    missing = [n for n in PIG_CENTRES if n not in centres]
    if missing:
        raise ValueError(f"missing joint centres {missing}")
    c = {n: np.atleast_2d(np.asarray(centres[n], dtype=float)) for n in PIG_CENTRES}
    n_frames = max(v.shape[0] for v in c.values())
    c = {n: np.broadcast_to(v, (n_frames, 3)) for n, v in c.items()}
    ant = np.broadcast_to(np.atleast_2d(np.asarray(anterior, dtype=float)), (n_frames, 3))
    points: list[np.ndarray] = []
    labels: list[str] = []
    frames: dict[str, tuple[np.ndarray, ...]] = {}
    for bone, (origin, proximal) in _BONES.items():
        x, y, z = _bone_axes(c, ant, bone)
        frames[bone] = (c[origin], x, y, z)
        if proximal is None:
            s = np.full((n_frames, 1), _TRUNK_SCALE_MM)
        else:
            s = np.linalg.norm(c[proximal] - c[origin], axis=1, keepdims=True)
        o = c[origin]
        slot = {"P": o + s * z, "A": o + s * x, "L": o + s * y}
        points.append(o)
        labels.append(bone + "O")
        for k in order:
            points.append(slot[k])
            labels.append(bone + k)
    for name, (bone, off) in (raw_offsets or RAW_MARKERS).items():
        o, x, y, z = frames[bone]
        points.append(o + off[0] * x + off[1] * y + off[2] * z)
        labels.append(name)
    return np.stack(points, axis=1), labels
