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

"""Synthetic Vicon Plug-in-Gait markers whose toolbox conversion gives the clip's joints.

HumanEva's ground truth is not stored: the toolbox computes it from Plug-in-Gait "bone"
quartets (humaneva.md 3.2, 3.8). To make a synthetic sequence's ground truth come out of
the same reader and conversion as real data, the quartets are constructed here by
inverting 3.8, per mocap row (all lengths in mm):

* legs: ``LFEP`` = hip, ``LFEO`` = knee, ``LTIO`` = ankle, each segment's proximal point
  P at origin + length * z (so ``LTIP`` = knee); 3.8 then returns hip, knee and ankle
  exactly. Arms alike with ``LCLO`` = shoulder, ``LHUO`` = elbow, ``LRAO`` = wrist and
  ``LShoulderOffset = RShoulderOffset = 0`` in the ``.mp`` file, which makes the toolbox's
  arm adjustment the identity (any other offset rotates the humerus away from the elbow).
* pelvis: ``torsoDistal = PELO - 50 x_pel`` is the clip's pelvis (hip midpoint), so
  ``PELO = pelvis + 50 x_pel``.
* torso: ``torsoProximal = torsoDistal + L1 (cos th z_pel - sin th x_pel)`` with
  ``th = atan2(P11 / 2, L1)``, ``L1 = |TRXO - PELO|``, and the thorax joint is the mean of
  torsoProximal and ``TRXO``. The pelvis frame is tilted forward by ``th`` about its y axis
  so that torsoProximal lies on the line pelvis -> neck, at ``L1``; then
  ``TRXO = 2 neck - torsoProximal`` puts the thorax joint exactly on the clip's neck. The
  two points straddle the neck by ``L1 - |neck - pelvis|`` (about 5 mm), which is the
  smallest spread the 50 mm pelvis offset allows. L1 and th depend on each other and are
  solved by fixed-point iteration to machine precision.
* head: 3.8 puts the head top at ``TRXO + 316.103 z_head``, a fixed length. The clip's
  neck-to-head-top distance differs (about 250 mm for CMU subject 07), so the head joint
  cannot be hit: ``z_head`` points from ``TRXO`` to the clip's ``Head_end`` and **the
  sequence's ground-truth head is that point at 316.103 mm**, not ``Head_end``.

So the ground truth equals ``Clip.joints15`` (centred) for 14 of the 15 joints; ``targets``
holds all 15 as the conversion produces them. Physical markers (the 39 the toolbox checks
for validity, among them the 8 shape markers) sit 7 mm (a marker radius) outside the
rendered body's surface, so the toolbox's limb shape parameters describe the body in the
images. Label order follows a Vicon export: physical markers, unlabelled ``*n`` points and
model outputs, the O, P, A, L quartets; ``LASI`` carries a subject prefix (``S2:LASI``).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hppf_ros.data.humaneva.body_pose import (
    HEAD_LENGTH_MM,
    PELVIS_BACK_MM,
)
from hppf_ros.data.humaneva.body_pose import VALIDITY_MARKERS as TOOLBOX_VALIDITY_MARKERS
from hppf_ros.data.synth.body import BodyGeometry, BodyShape
from hppf_ros.data.synth.skeleton import ANTERIOR_LOCAL, Pose

#: Vicon marker radius the toolbox subtracts (``MARKER_SIZE / 2``), mm.
MARKER_RADIUS_MM = 7.0
#: Scale of the axis points of quartets without a natural length, mm.
AXIS_SCALE_MM = 100.0

#: The 39 validity markers written by name: the first of each toolbox alternative.
VALIDITY_MARKERS: tuple[str, ...] = tuple(
    m if isinstance(m, str) else m[0] for m in TOOLBOX_VALIDITY_MARKERS
)
#: Plug-in-Gait segments written as O, P, A, L quartets (13 required + 6 unused by 3.8).
QUARTETS: tuple[str, ...] = (
    "PEL", "TRX", "HED", "LFE", "LTI", "RFE", "RTI", "LCL", "LHU", "LRA", "RCL", "RHU", "RRA",
    "LFO", "RFO", "LTO", "RTO", "LHN", "RHN",
)
#: Points that real exports carry and the toolbox must not confuse with markers.
DISTRACTORS_BEFORE: tuple[str, ...] = ("*12", "LHipAngles")
DISTRACTORS_AFTER: tuple[str, ...] = ("CentreOfMass", "*13")
_PREFIXED = "LASI"

# Physical markers on the rendered body: (label, primitive, along (capsules) or None for
# an ellipsoid, direction in the segment's CMU frame (left, posterior, up)). "S" in a
# direction means the lateral sign: +1 on the left, -1 on the right.
_ON_BODY: tuple[tuple[str, str, float | None, tuple], ...] = (
    ("ASI", "pelvis", None, ("S0.55", -0.75, 0.35)),
    ("PSI", "pelvis", None, ("S0.30", 0.90, 0.40)),
    ("SHO", "clavicle", 0.9, (0.0, 0.0, 1.0)),
    ("UPA", "upper_arm", 0.5, (0.0, 0.3, 1.0)),
    ("ELB", "upper_arm", 1.0, (0.0, 1.0, 0.0)),
    ("FRM", "forearm", 0.5, (0.0, 0.0, 1.0)),
    ("WRA", "forearm", 1.0, (0.0, -1.0, 0.0)),
    ("WRB", "forearm", 1.0, (0.0, 1.0, 0.0)),
    ("FIN", "hand", 0.6, (0.0, 0.0, 1.0)),
    ("THI", "thigh", 0.5, ("S1", 0.0, 0.0)),
    ("KNE", "thigh", 1.0, ("S1", 0.0, 0.0)),
    ("TIB", "shank", 0.5, ("S1", 0.0, 0.0)),
    ("ANK", "shank", 1.0, ("S1", 0.0, 0.0)),
    ("HEE", "heel", 1.0, (0.0, 1.0, 0.0)),
    ("TOE", "foot", 0.7, (0.0, 0.0, 1.0)),
    ("FHD", "head", None, ("S0.45", -0.75, 0.45)),
    ("BHD", "head", None, ("S0.45", 0.75, 0.45)),
)
_ON_TRUNK: tuple[tuple[str, str, tuple], ...] = (
    ("CLAV", "chest", (0.0, -0.8, 0.6)),
    ("STRN", "chest", (0.0, -1.0, -0.2)),
    ("C7", "chest", (0.0, 0.6, 0.8)),
    ("T10", "chest", (0.0, 1.0, -0.45)),
    ("RBAK", "chest", (-0.5, 0.85, 0.1)),
)


@dataclasses.dataclass(frozen=True)
class MocapTrials:
    """The synthetic dynamic and static trials, the ``.mp`` values and the ground truth."""

    labels: tuple[str, ...]
    dynamic_mm: np.ndarray   # (R, N, 3)
    static_mm: np.ndarray    # (S, N, 3)
    targets_mm: np.ndarray   # (R, 15, 3) the 15 joints the conversion yields, per row
    mp: dict[str, float]
    p11_mm: float            # torso radius the toolbox derives from the static trial


def marker_labels(subject: str) -> tuple[str, ...]:
    """Point labels of a synthetic trial, in file order."""
    physical = tuple(f"{subject}:{m}" if m == _PREFIXED else m for m in VALIDITY_MARKERS)
    quartets = tuple(f"{q}{s}" for q in QUARTETS for s in "OPAL")
    return physical + DISTRACTORS_BEFORE + quartets + DISTRACTORS_AFTER


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _frame(z: np.ndarray, anterior: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Right-handed unit axes (x, y, z): z given, x = anterior made orthogonal, y = z x x."""
    z = _unit(z)
    x = _unit(anterior - np.sum(anterior * z, axis=-1, keepdims=True) * z)
    return x, np.cross(z, x), z


def _physical(pose: Pose, body: BodyGeometry) -> dict[str, np.ndarray]:
    """The 39 physical markers, mm, 7 mm outside the body surface."""
    out: dict[str, np.ndarray] = {}
    extra = MARKER_RADIUS_MM / 1000.0
    for stem, part, along, direction in _ON_BODY:
        for side, sign in (("L", 1.0), ("R", -1.0)):
            d = np.array([sign * float(c[1:]) if isinstance(c, str) else c for c in direction])
            if along is None:
                p = body.ellipsoid_surface(part, d, extra)
            else:
                p = body.capsule_surface(f"{side}{part}", along, d, extra)
            out[side + stem] = p * 1000.0
    for label, part, direction in _ON_TRUNK:
        out[label] = body.ellipsoid_surface(part, np.array(direction), extra) * 1000.0
    missing = set(VALIDITY_MARKERS) - set(out)
    assert not missing, missing
    return out


def p11_from_static(static_physical: dict[str, np.ndarray]) -> float:
    """``Params(1,1)``: mean half shoulder-marker distance minus a marker radius (3.5)."""
    d = np.linalg.norm(static_physical["LSHO"] - static_physical["RSHO"], axis=-1)
    return float(np.mean(d) / 2.0 - MARKER_RADIUS_MM)


def _torso(pelvis: np.ndarray, neck: np.ndarray, anterior: np.ndarray, p11: float):
    """PELO, the pelvis axes and TRXO such that 3.8 gives ``pelvis`` and ``neck`` (mm)."""
    v = neck - pelvis
    nv = np.linalg.norm(v, axis=-1)
    u = v / nv[:, None]
    x0 = _unit(anterior - np.sum(anterior * u, axis=-1, keepdims=True) * u)
    half = p11 / 2.0
    length = nv.copy()
    for _ in range(100):   # contraction: d(L1)/d(th) is a few mm per radian
        th = np.arctan2(half, length)
        s, c = np.sin(th), np.cos(th)
        new = nv + 25.0 * s + 1250.0 * c * c / (2.0 * nv + 50.0 * s)
        done = np.max(np.abs(new - length)) < 1e-12
        length = new
        if done:
            break
    th = np.arctan2(half, length)
    s, c = np.sin(th)[:, None], np.cos(th)[:, None]
    z = c * u + s * x0
    x = -s * u + c * x0
    y = np.cross(z, x)
    pelo = pelvis + PELVIS_BACK_MM * x
    torso_proximal = pelvis + length[:, None] * u
    trxo = 2.0 * neck - torso_proximal
    return pelo, (x, y, z), trxo


def _trial(pose: Pose, body: BodyGeometry, physical: dict[str, np.ndarray], subject: str,
           p11: float) -> tuple[np.ndarray, np.ndarray]:
    """Markers ``(T, N, 3)`` and conversion targets ``(T, 15, 3)`` (mm) of one trial."""
    mm = {name: pose.positions_m[:, i] * 1000.0 for i, name in enumerate(pose.names)}

    def ant(joint: str) -> np.ndarray:
        return pose.direction(joint, ANTERIOR_LOCAL)

    pelvis = 0.5 * (mm["LeftUpLeg"] + mm["RightUpLeg"])
    neck = mm["Neck"]
    points: dict[str, np.ndarray] = {}

    def quartet(seg: str, origin: np.ndarray, axes, scale) -> None:
        x, y, z = axes
        scale = np.broadcast_to(np.asarray(scale, dtype=float), origin.shape[:1])[:, None]
        points[seg + "O"] = origin
        points[seg + "P"] = origin + scale * z
        points[seg + "A"] = origin + scale * x
        points[seg + "L"] = origin + scale * y

    pelo, pel_axes, trxo = _torso(pelvis, neck, ant("Hips"), p11)
    quartet("PEL", pelo, pel_axes, AXIS_SCALE_MM)
    quartet("TRX", trxo, _frame(neck - pelvis, ant("Spine1")), AXIS_SCALE_MM)
    head_z = mm["Head_end"] - trxo
    quartet("HED", 0.5 * (mm["Head"] + mm["Head_end"]), _frame(head_z, ant("Head")),
            AXIS_SCALE_MM)
    head_top = trxo + HEAD_LENGTH_MM * _unit(head_z)

    for side, s in (("Left", "L"), ("Right", "R")):
        hip, knee, ankle = mm[f"{side}UpLeg"], mm[f"{side}Leg"], mm[f"{side}Foot"]
        shoulder, elbow, wrist = mm[f"{side}Arm"], mm[f"{side}ForeArm"], mm[f"{side}Hand"]
        # limb segments: origin at the distal joint, P = the proximal joint (z proximal)
        for seg, origin, proximal, joint in (
            ("FE", knee, hip, f"{side}UpLeg"), ("TI", ankle, knee, f"{side}Leg"),
            ("HU", elbow, shoulder, f"{side}Arm"), ("RA", wrist, elbow, f"{side}ForeArm"),
        ):
            length = np.linalg.norm(proximal - origin, axis=-1)
            quartet(s + seg, origin, _frame(proximal - origin, ant(joint)), length)
        quartet(s + "CL", shoulder, _frame(neck - shoulder, ant(f"{side}Shoulder")),
                AXIS_SCALE_MM)
        toe, toe_end = mm[f"{side}ToeBase"], mm[f"{side}ToeBase_end"]
        quartet(s + "FO", toe, _frame(ankle - toe, pose.direction(f"{side}Foot",
                                                                   (0.0, 0.0, 1.0))),
                AXIS_SCALE_MM)
        quartet(s + "TO", toe_end, _frame(toe - toe_end, pose.direction(
            f"{side}ToeBase", (0.0, 0.0, 1.0))), AXIS_SCALE_MM)
        quartet(s + "HN", mm[f"{side}FingerBase"], _frame(wrist - mm[f"{side}FingerBase"],
                                                          ant(f"{side}Hand")), AXIS_SCALE_MM)

    for label, p in physical.items():
        # the toolbox treats a marker whose x + y + z is exactly 0 as missing
        points[label] = np.where((p.sum(axis=-1) == 0.0)[:, None], p + 1e-3, p)
    labels = marker_labels(subject)
    rows = pose.n_frames
    markers = np.empty((rows, len(labels), 3))
    distractors = {
        "*12": lambda: pelvis + [350.0, -420.0, 600.0],       # a stray reflection
        "LHipAngles": lambda: np.tile([12.0, -3.5, 4.0], (rows, 1)),  # degrees, not mm
        "CentreOfMass": lambda: pelvis + [0.0, 0.0, 90.0],
        "*13": lambda: np.zeros((rows, 3)),                   # an unlabelled gap
    }
    for i, label in enumerate(labels):
        stem = label.split(":")[-1]
        markers[:, i] = distractors[label]() if label in distractors else points[stem]

    targets = np.stack([
        pelvis, neck,
        mm["LeftArm"], mm["LeftForeArm"], mm["LeftHand"],
        mm["RightArm"], mm["RightForeArm"], mm["RightHand"],
        mm["LeftUpLeg"], mm["LeftLeg"], mm["LeftFoot"],
        mm["RightUpLeg"], mm["RightLeg"], mm["RightFoot"],
        head_top,
    ], axis=1)
    return markers, targets


def subject_parameters(shape: BodyShape, rest: Pose, static_physical: dict[str, np.ndarray]
                       ) -> dict[str, float]:
    """The ``.mp`` values: widths from the body's girths (mm), zero shoulder offsets."""
    r = shape.radii
    height = float(rest.positions_m[0, :, 2].max() * 1000.0)
    asis = float(np.linalg.norm(static_physical["LASI"][0] - static_physical["RASI"][0]))
    values = {
        "Bodymass": round(float(62.0 * (shape.semi_axes["chest"][0] / 0.165) ** 2), 1),
        "Height": round(height, 1),
        "InterAsisDistance": round(asis, 1),
        "LKneeWidth": round(2000.0 * r["shank"] * 1.15, 1),
        "RKneeWidth": round(2000.0 * r["shank"] * 1.15, 1),
        "LAnkleWidth": round(2000.0 * r["shank"] * 0.75, 1),
        "RAnkleWidth": round(2000.0 * r["shank"] * 0.75, 1),
        "LShoulderOffset": 0.0,
        "RShoulderOffset": 0.0,
        "LElbowWidth": round(2000.0 * r["upper_arm"] * 0.85, 1),
        "RElbowWidth": round(2000.0 * r["upper_arm"] * 0.85, 1),
        "LWristWidth": round(2000.0 * r["forearm"] * 0.75, 1),
        "RWristWidth": round(2000.0 * r["forearm"] * 0.75, 1),
        "HeadOffset": 0.0,
    }
    return values


def synthesise_mocap(pose: Pose, body: BodyGeometry, rest: Pose, rest_body: BodyGeometry,
                     shape: BodyShape, subject: str) -> MocapTrials:
    """Dynamic trial (one row per sample of ``pose``) and static trial (``rest``)."""
    static_physical = _physical(rest, rest_body)
    p11 = p11_from_static(static_physical)
    static, _ = _trial(rest, rest_body, static_physical, subject, p11)
    dynamic, targets = _trial(pose, body, _physical(pose, body), subject, p11)
    return MocapTrials(
        labels=marker_labels(subject), dynamic_mm=dynamic, static_mm=static,
        targets_mm=targets, mp=subject_parameters(shape, rest, static_physical), p11_mm=p11,
    )
