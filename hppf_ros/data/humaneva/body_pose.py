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

"""Mocap markers -> the toolbox's 20 ``body_pose`` points (humaneva.md 3.5-3.9), exactly.

Published HumanEva ground truth is whatever the MATLAB ``mocap_stream/cur_frame`` computes,
quirks included, so this module replicates it step by step: limb shape parameters from the
*static* trial and the ``.mp`` file (3.5), per-frame limb lengths from rows ``floor(p)`` and
``ceil(p)`` (3.6), segment transforms from Plug-in-Gait bone quartets read *positionally*
(O, then P/A/L in the next three label slots) with the toolbox's quaternion slerp, its
``floor(p)+1`` row access and its negative-angle rotation helpers (3.7), the arm adjustment
(3.8) and the 39-marker validity test (3.9). ``slerp_mode="shortest"`` replaces the
toolbox's hemisphere test on vector parts by the usual 4-D one; frames where the two
modes would differ are counted so a user can see whether the quirk touched a sequence.

Positions are mm in the Vicon world frame (the file boundary); ``p`` is the 1-based,
possibly fractional mocap row of the synchronised frame (``sync``).
"""

from __future__ import annotations

import dataclasses
import logging
import math
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from hppf_ros.data.humaneva.errors import HumanEvaError
from hppf_ros.data.humaneva.mocap import LabelMatch, MocapTrial, describe_matches
from hppf_ros.data.humaneva.mp import mp_value
from hppf_ros.joints import BODY_POSE_NAMES, N_BODY_POSE

_LOG = logging.getLogger(__name__)

#: Plug-in-Gait bone prefixes whose quartets the conversion reads (label order O, P, A, L).
QUARTETS: tuple[str, ...] = (
    "PEL", "TRX", "HED", "LFE", "LTI", "RFE", "RTI",
    "LCL", "LHU", "LRA", "RCL", "RHU", "RRA",
)
#: Raw markers of the static trial that give the shape parameters (3.5).
SHAPE_MARKERS: tuple[str, ...] = ("LSHO", "RSHO", "STRN", "T10", "LBHD", "LFHD", "RFHD", "RBHD")
#: The 39 markers whose loss invalidates a frame (``cur_frame.m``); a tuple = alternatives.
VALIDITY_MARKERS: tuple[str | tuple[str, ...], ...] = (
    "RASI", "LASI", "LPSI", "RELB", "STRN", "LTHI", "LWRA", "LELB", "T10", "RWRA",
    "RUPA", "RKNE", "RBAK", "LKNE", "CLAV", "RSHO", "LSHO", "C7", "RTIB", "LTIB",
    "LBHD", "RBHD", "RFHD", "LFHD", "LANK", "LHEE", "RANK", "LTOE", "RTOE", "RHEE",
    "LFIN", ("RFRM", "RFRA"), ("LFRM", "LFRA"), "RWRB", "RFIN", "LWRB", "RTHI", "LUPA",
    "RPSI",
)
#: Every name a dynamic trial must resolve uniquely.
REQUIRED_DYNAMIC: tuple[str | tuple[str, ...], ...] = (
    *(q + "O" for q in QUARTETS), "LFEP", "RFEP", *VALIDITY_MARKERS,
)

#: Constant neck-to-head-top length of ``cur_frame.m`` (mm).
HEAD_LENGTH_MM = 316.103
#: Marker diameter assumed by ``ComputeLimbParameters.m`` (mm).
MARKER_SIZE_MM = 14.0
#: Positive dot products of unit segment axes above this are "Bad marker data".
ORTHOGONALITY_TOLERANCE = 1e-4
#: Pelvis joint is this far behind ``PELO`` along the pelvis x axis (mm).
PELVIS_BACK_MM = 50.0

SLERP_MODES = ("toolbox", "shortest")


# ---------------------------------------------------------------- rotations and quaternions

def x_rotation(a: float) -> np.ndarray:
    """Toolbox ``xRotation(a)``: the right-handed 4x4 rotation by ``-a`` about x."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0, 0], [0, c, s, 0], [0, -s, c, 0], [0, 0, 0, 1.0]])


def y_rotation(a: float) -> np.ndarray:
    """Toolbox ``yRotation(a)``: the right-handed 4x4 rotation by ``-a`` about y."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, -s, 0], [0, 1, 0, 0], [s, 0, c, 0], [0, 0, 0, 1.0]])


def z_rotation(a: float) -> np.ndarray:
    """Toolbox ``zRotation(a)``: the right-handed 4x4 rotation by ``-a`` about z."""
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, s, 0, 0], [-s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def translation(t: np.ndarray) -> np.ndarray:
    """4x4 homogeneous translation by ``t``."""
    m = np.eye(4)
    m[:3, 3] = t
    return m


def quat_from_matrix(m: np.ndarray) -> np.ndarray:
    """Toolbox ``from_matrix`` (VXL): (w, x, y, z) from the first largest diagonal term."""
    d0, d1, d2 = m[0, 0], m[1, 1], m[2, 2]
    terms = [1 + d0 - d1 - d2, 1 - d0 + d1 - d2, 1 - d0 - d1 + d2, 1 + d0 + d1 + d2]
    idx = int(np.argmax(terms))  # argmax returns the first maximum, as MATLAB's max
    a = 0.5 * math.sqrt(terms[idx])
    a4 = 4 * a
    if idx == 3:
        return np.array([a, (m[2, 1] - m[1, 2]) / a4, (m[0, 2] - m[2, 0]) / a4,
                         (m[1, 0] - m[0, 1]) / a4])
    if idx == 0:
        return np.array([(m[2, 1] - m[1, 2]) / a4, a, (m[0, 1] + m[1, 0]) / a4,
                         (m[0, 2] + m[2, 0]) / a4])
    if idx == 1:
        return np.array([(m[0, 2] - m[2, 0]) / a4, (m[0, 1] + m[1, 0]) / a4, a,
                         (m[1, 2] + m[2, 1]) / a4])
    return np.array([(m[1, 0] - m[0, 1]) / a4, (m[0, 2] + m[2, 0]) / a4,
                     (m[1, 2] + m[2, 1]) / a4, a])


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Toolbox ``to_matrix``: normalise, then the standard rotation matrix."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.eye(3) + 2 * np.array([
        [-y * y - z * z, x * y - w * z, x * z + w * y],
        [x * y + w * z, -x * x - z * z, y * z - w * x],
        [x * z - w * y, y * z + w * x, -x * x - y * y],
    ])


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (w, x, y, z) quaternions."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array([
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + bw * ax + ay * bz - az * by,
        aw * by + bw * ay + az * bx - ax * bz,
        aw * bz + bw * az + ax * by - ay * bx,
    ])


def quat_conj(q: np.ndarray) -> np.ndarray:
    """Conjugate (vector part negated)."""
    return np.array([q[0], -q[1], -q[2], -q[3]])


def quat_power(q: np.ndarray, t: float) -> np.ndarray:
    """Toolbox ``mpower``: ``q**t`` with its small-angle branch at ``|sin θ| <= 1e-6``."""
    n = np.linalg.norm(q)
    u = q / n
    theta = math.acos(min(1.0, max(-1.0, u[0])))
    s = math.sin(theta)
    if abs(s) > 1e-6:
        return n**t * np.concatenate([[math.cos(t * theta)], math.sin(t * theta) * u[1:] / s])
    return n**t * np.concatenate([[math.cos(t * theta)], t * u[1:]])


def slerp(q0: np.ndarray, q1: np.ndarray, t: float, mode: str = "toolbox") -> np.ndarray:
    """Toolbox ``slerp`` (hemisphere test on the vector parts) or the shortest-arc one."""
    if mode == "toolbox":
        flip = float(q0[1:] @ q1[1:]) < 0
    elif mode == "shortest":
        flip = float(q0 @ q1) < 0
    else:
        raise ValueError(f"slerp_mode must be one of {SLERP_MODES}, got {mode!r}")
    if flip:
        q1 = -q1
    return quat_mul(q0, quat_power(quat_mul(quat_conj(q0), q1), t))


def _h(g: np.ndarray, v: tuple[float, float, float]) -> np.ndarray:
    return g[:3, :3] @ np.asarray(v, dtype=float) + g[:3, 3]


# ---------------------------------------------------------------- labels and parameters

@dataclasses.dataclass(frozen=True)
class MarkerLayout:
    """Resolved point indices of a dynamic trial plus the label-order check result."""

    matches: dict[str, LabelMatch]
    validity: np.ndarray            # (39,) 0-based point indices
    order_problems: tuple[str, ...]

    def index(self, name: str) -> int:
        """0-based point index of a required name."""
        return self.matches[name].index


def resolve_dynamic(trial: MocapTrial) -> MarkerLayout:
    """Resolve every label the conversion needs and check the O, P, A, L slot order.

    Positional access stays the rule (it reproduces published ground truth), but a
    quartet whose next three labels are not ``XXXP, XXXA, XXXL`` is logged loudly and
    reported, because then the joints are probably wrong (humaneva.md 9.1).
    """
    matches = trial.resolve(REQUIRED_DYNAMIC)
    n_points = trial.markers.shape[1]
    problems: list[str] = []
    for q in QUARTETS:
        c = matches[q + "O"].index
        if c + 3 >= n_points:
            raise HumanEvaError(
                f"{trial.path}: quartet {q}O is point {c + 1} of {n_points}; its axis points "
                f"(next three slots) are missing"
            )
        got = [trial.labels[c + k].rsplit(":", 1)[-1].strip() for k in (1, 2, 3)]
        want = [q + "P", q + "A", q + "L"]
        if got != want:
            problems.append(f"{q}O is followed by {got}, expected {want}")
    for side in ("L", "R"):
        c = matches[side + "FEO"].index
        if matches[side + "FEP"].index != c + 1:
            problems.append(f"{side}FEP is not the slot after {side}FEO")
    summary = describe_matches(list(matches.values()))
    _LOG.info("%s: marker labels matched %s (prefixes %s, other substring matches %s)",
              trial.path, summary["counts"], summary["prefixes"],
              {k: v for k, v in summary["non_exact"].items() if ":" not in v} or "none")
    if problems:
        _LOG.warning(
            "%s: Plug-in-Gait labels are not in the order O, P, A, L (reading the axis points "
            "positionally anyway, as the toolbox does; joints are probably wrong): %s",
            trial.path, "; ".join(problems),
        )
    validity = np.array(
        [matches[e if isinstance(e, str) else "|".join(e)].index for e in VALIDITY_MARKERS]
    )
    return MarkerLayout(matches, validity, tuple(problems))


def limb_parameters(
    static: MocapTrial, mp_values: Mapping[str, float], mp_path: str | Path = "<mp>"
) -> np.ndarray:
    """``Params`` (10 x 5) of ``ComputeLimbParameters.m`` from the static trial and ``.mp``.

    Means run over all static rows without dropping missing markers, as the toolbox does.
    Only ``[0,0]`` (torso radius P11) and the shoulder offsets ``[5,0]``, ``[7,0]`` move
    joints; the rest describes the toolbox's cone body model.
    """
    m = static.resolve(SHAPE_MARKERS)
    pts = {name: static.markers[:, match.index, :] for name, match in m.items()}

    def mean_dist(a: str, b: str) -> float:
        return float(np.mean(np.linalg.norm(pts[a] - pts[b], axis=1)))

    def mp(name: str) -> float:
        return mp_value(mp_values, name, mp_path)

    half = MARKER_SIZE_MM / 2
    p = np.zeros((10, 5))
    with np.errstate(divide="ignore", invalid="ignore"):
        p11 = mean_dist("LSHO", "RSHO") / 2 - half
        p[0] = [p11, p11, np.float64(mean_dist("STRN", "T10")) / (2 * p11), 1, 0]
        p[1] = [(p11 + half) / 2, mp("LKneeWidth") / 2, 1, 1, 0]
        p[2] = [mp("LKneeWidth") / 2, mp("LAnkleWidth") / 2, 1, 1, 0]
        p[3] = [(p11 + half) / 2, mp("RKneeWidth") / 2, 1, 1, 0]
        p[4] = [mp("RKneeWidth") / 2, mp("RAnkleWidth") / 2, 1, 1, 0]
        p[5] = [mp("LShoulderOffset"), mp("LElbowWidth") / 2, 1, 1, 0]
        p[6] = [mp("LElbowWidth") / 2, mp("LWristWidth") / 2, 1, 1, 0]
        p[7] = [mp("RShoulderOffset"), mp("RElbowWidth") / 2, 1, 1, 0]
        p[8] = [mp("RElbowWidth") / 2, mp("RWristWidth") / 2, 1, 1, 0]
        head = mean_dist("LBHD", "RFHD") / 2
        p[9] = [head, head, 1, np.float64(mean_dist("LFHD", "RFHD")) / (2 * head),
                mp("HeadOffset") * math.pi / 180]
    return p


# ---------------------------------------------------------------- the conversion

class _BadFrameError(Exception):
    """Internal: the toolbox would error or return no pose for this mocap position."""


class BodyPoseConverter:
    """``cur_frame(..., 'body_pose')`` for one dynamic trial.

    ``params`` is :func:`limb_parameters` of the subject's static trial.
    """

    def __init__(self, trial: MocapTrial, params: np.ndarray, slerp_mode: str = "toolbox"):
        if slerp_mode not in SLERP_MODES:
            raise ValueError(f"slerp_mode must be one of {SLERP_MODES}, got {slerp_mode!r}")
        self.trial = trial
        self.params = np.asarray(params, dtype=float)
        self.slerp_mode = slerp_mode
        self.layout = resolve_dynamic(trial)
        #: Mocap positions at which "toolbox" and "shortest" slerp would disagree.
        self.slerp_disagreements: set[float] = set()

    # rows are 1-based as in the toolbox
    def _row(self, r: int) -> np.ndarray:
        if r < 1 or r > self.trial.n_rows:
            raise _BadFrameError(f"mocap row {r} outside 1..{self.trial.n_rows}")
        return self.trial.markers[r - 1]

    def lengths(self, p: float) -> np.ndarray:
        """The 18 limb lengths of ``cur_frame.m`` (mm; index 0 is L1)."""
        rows = np.stack([self._row(math.floor(p)), self._row(math.ceil(p))])
        ix = self.layout.index

        def length(a: str, b: str) -> float:
            pa, pb = rows[:, ix(a)], rows[:, ix(b)]
            keep = ~(np.all(pa == 0, axis=1) | np.all(pb == 0, axis=1))
            if not keep.any():
                return math.nan
            return float(np.mean(np.linalg.norm(pa[keep] - pb[keep], axis=1)))

        out = np.zeros(18)
        out[0] = length("TRXO", "PELO")
        out[1] = length("PELO", "LFEP")
        out[2] = length("LFEP", "LFEO")
        out[3] = length("LFEO", "LTIO")
        out[5] = length("PELO", "RFEP")
        out[6] = length("RFEP", "RFEO")
        out[7] = length("RFEO", "RTIO")
        out[9] = length("TRXO", "LCLO")
        out[10] = length("LCLO", "LHUO")
        out[11] = length("LHUO", "LRAO")
        out[13] = length("TRXO", "RCLO")
        out[14] = length("RCLO", "RHUO")
        out[15] = length("RHUO", "RRAO")
        out[17] = HEAD_LENGTH_MM
        return out

    def xform(self, coord: str, origin: str, p: float,
              offset: np.ndarray | None = None) -> np.ndarray:
        """``MarkerCoord2Xform``: 4x4 local->world transform of a segment at position ``p``."""
        f = math.floor(p)
        alpha = p - f
        c = self.layout.index(coord)
        o = self.layout.index(origin)
        rows = [self._row(f), self._row(f + 1)]  # f+1, not ceil: toolbox behaviour
        quads = [np.stack([r[c], r[c + 2], r[c + 3], r[c + 1]]) for r in rows]  # O, X, Y, Z
        if any(np.all(q == 0, axis=1).any() for q in quads):
            _LOG.debug("%s: %s has a missing axis point near row %d: identity rotation",
                       self.trial.path, coord, f)
            unit = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1.0]])
            quads = [unit, unit]
        mats = []
        for q in quads:
            axes = q[1:] - q[0]
            axes = axes / np.linalg.norm(axes, axis=1, keepdims=True)
            x, y, z = axes
            if (x @ y > ORTHOGONALITY_TOLERANCE or x @ z > ORTHOGONALITY_TOLERANCE
                    or y @ z > ORTHOGONALITY_TOLERANCE):
                raise _BadFrameError(f"bad marker data: {coord} axes not orthogonal near row {f}")
            mats.append(axes)  # rows x, y, z: localROTglobal
        q0, q1 = quat_from_matrix(mats[0]), quat_from_matrix(mats[1])
        if alpha != 0 and (float(q0[1:] @ q1[1:]) < 0) != (float(q0 @ q1) < 0):
            self.slerp_disagreements.add(float(p))
        rot = quat_to_matrix(slerp(q0, q1, alpha, self.slerp_mode))
        t = (1 - alpha) * rows[0][o] + alpha * rows[1][o]
        g = np.eye(4)
        g[:3, :3] = rot.T  # inverse of the rotation: columns are the local axes
        g[:3, 3] = t
        return g if offset is None else g @ offset

    def valid_markers(self, p: float) -> bool:
        """3.9: no validity marker with ``x+y+z == 0`` in rows ``floor(p)``, ``ceil(p)``."""
        for r in {math.floor(p), math.ceil(p)}:
            if np.any(self._row(r)[self.layout.validity].sum(axis=1) == 0):
                return False
        return True

    def convert(self, p: float) -> tuple[np.ndarray, bool]:
        """The 20 body_pose points (mm, :data:`~hppf_ros.joints.BODY_POSE_NAMES` order), valid.

        Frames the toolbox cannot convert (rows out of range, non-orthogonal axes) give
        NaN points and ``False``; frames with a lost validity marker keep their computed
        points (as the toolbox does, with ``Enabled = 0``) and give ``False``.
        """
        try:
            return self._convert(p)
        except _BadFrameError as exc:
            _LOG.debug("%s: no pose at mocap position %s: %s", self.trial.path, p, exc)
            return np.full((N_BODY_POSE, 3), np.nan), False

    def _convert(self, p: float) -> tuple[np.ndarray, bool]:
        if math.ceil(p) > self.trial.n_rows or p < 1:
            raise _BadFrameError(f"position {p} outside rows 1..{self.trial.n_rows}")
        valid = self.valid_markers(p)
        lens = self.lengths(p)
        l1, l3, l4, l7, l8 = lens[0], lens[2], lens[3], lens[6], lens[7]
        l11, l12, l15, l16, l18 = lens[10], lens[11], lens[14], lens[15], lens[17]
        flip = y_rotation(math.pi)
        xf = self.xform
        # Computed only for their "Bad marker data" check, as cur_frame.m does.
        xf("TRXO", "TRXO", p)
        xf("LCLO", "LCLO", p)
        xf("RCLO", "RCLO", p)
        pel = (xf("PELO", "PELO", p) @ translation(np.array([-PELVIS_BACK_MM, 0, 0]))
               @ y_rotation(math.atan2(self.params[0, 0] / 2, l1)))
        head = xf("HEDO", "TRXO", p)
        lsh, lel = xf("LHUO", "LCLO", p), xf("LRAO", "LHUO", p)
        rsh, rel = xf("RHUO", "RCLO", p), xf("RRAO", "RHUO", p)
        lth, lti = xf("LFEO", "LFEP", p, flip), xf("LTIO", "LFEO", p, flip)
        rth, rti = xf("RFEO", "RFEP", p, flip), xf("RTIO", "RFEO", p, flip)
        lsh, lel = _adjust_arm(lsh, lel, self.params[5, 0], l11)
        rsh, rel = _adjust_arm(rsh, rel, self.params[7, 0], l15)
        pts = {
            "torsoProximal": _h(pel, (0, 0, l1)), "torsoDistal": _h(pel, (0, 0, 0)),
            "upperLLegProximal": _h(lth, (0, 0, 0)), "upperLLegDistal": _h(lth, (0, 0, l3)),
            "lowerLLegProximal": _h(lti, (0, 0, 0)), "lowerLLegDistal": _h(lti, (0, 0, l4)),
            "upperRLegProximal": _h(rth, (0, 0, 0)), "upperRLegDistal": _h(rth, (0, 0, l7)),
            "lowerRLegProximal": _h(rti, (0, 0, 0)), "lowerRLegDistal": _h(rti, (0, 0, l8)),
            "upperLArmProximal": _h(lsh, (0, 0, 0)), "upperLArmDistal": _h(lsh, (0, 0, -l11)),
            "lowerLArmProximal": _h(lel, (0, 0, 0)), "lowerLArmDistal": _h(lel, (0, 0, -l12)),
            "upperRArmProximal": _h(rsh, (0, 0, 0)), "upperRArmDistal": _h(rsh, (0, 0, -l15)),
            "lowerRArmProximal": _h(rel, (0, 0, 0)), "lowerRArmDistal": _h(rel, (0, 0, -l16)),
            "headProximal": _h(head, (0, 0, 0)), "headDistal": _h(head, (0, 0, l18)),
        }
        out = np.stack([pts[name] for name in BODY_POSE_NAMES])
        if not np.all(np.isfinite(out)):
            raise _BadFrameError("non-finite joint positions (missing limb markers)")
        return out, valid


def _adjust_arm(sh: np.ndarray, el: np.ndarray, offset: float,
                length: float) -> tuple[np.ndarray, np.ndarray]:
    """Tilt the upper arm by the shoulder offset, keeping the elbow's offset from its end."""
    d = el[:3, 3] - _h(sh, (0, 0, -length))
    sh = sh @ y_rotation(-math.atan2(offset / 2, length))
    el = el.copy()
    el[:3, 3] = _h(sh, (0, 0, -length)) + d
    return sh, el @ y_rotation(math.atan2(offset / 2, length))
