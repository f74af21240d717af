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

"""Batched forward kinematics: ``(..., 24)`` body parameters -> part frames and 15 joints.

Frames and conventions (all right-handed, metres, radians):

* World: z up. The **body frame** is the world frame turned by ``body_yaw`` about world +z
  and placed at the pelvis: x = the subject's forward, y = the subject's **left**, z = up
  (REP 103 body axes). At zero parameters the subject faces world +x and its left side is
  toward world +y; the HumanEva ``left_*`` joints are the subject's own left.
* Elementary rotations ``Rx, Ry, Rz`` are active right-handed rotations about the current
  (intrinsic) axes, composed left to right: ``R = A @ B`` applies B in A's frame.
* Pelvis frame = body frame (yaw only). Hips: ``pelvis +/- R_body @ (0, hip_half_width, 0)``.
* Torso: ``R_torso = R_body Rz(az) Ry(tilt) Rz(-az)``: a lean of ``tilt`` toward the body
  direction ``(cos az, sin az, 0)`` with no twist. Thorax = ``pelvis + R_torso (0,0,L)``.
* Head: ``R_head = R_torso Ry(neck_flexion) Rx(-neck_lateral)`` (forward nod and lean to
  the left positive). Head joint = ``thorax + R_head (0, 0, neck + head_length + crown)``
  (the frustum ends ``crown_length`` below the HumanEva head joint).
* Shoulders: ``thorax + R_torso (ox, +/-oy, oz)`` (``BodyShape.shoulder_offset``).
* Limb chain (side sign ``s`` = +1 left, -1 right; at zero angles limbs hang along -z):
  ``R_upper = R_parent Ry(-flexion) Rx(s*abduction) Rz(-s*twist)`` (intrinsic Y-X-Z: flexion
  about the lateral axis, then abduction about the new forward axis, then twist about the
  bone; gimbal lock only at abduction = +/-90 deg), with ``R_parent = R_torso`` for arms and
  ``R_body`` for legs. Middle joint = ``proximal + R_upper (0, 0, -L_upper)``.
  ``R_lower = R_upper Ry(-elbow)`` (forearm swings forward) or ``R_upper Ry(+knee)`` (shin
  swings backward); end joint = ``middle + R_lower (0, 0, -L_lower)``.
* **Part frames** (what the likelihood uses): origin at the centre of the frustum's
  proximal end, local +z along the frustum axis from proximal to distal. Torso:
  ``R_torso`` at the pelvis; head: ``R_head`` at ``thorax + R_head (0,0,neck_length)``;
  limbs: ``R_chain @ diag(1, -1, -1)`` (the chain frame turned 180 deg about its x axis so
  that +z points down the bone) at the proximal joint.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hppf_ros.joints import JOINT_INDEX, N_JOINTS
from hppf_ros.model.params import PARAM_INDEX, check_params
from hppf_ros.model.shape import N_PARTS, PART_INDEX, BodyShape

_FLIP = np.diag([1.0, -1.0, -1.0])


def _rotation(a: np.ndarray, axis: int) -> np.ndarray:
    """Rotations by angles ``a`` about coordinate ``axis``: ``(..., 3, 3)``, dtype of ``a``.

    Filled in place (a zeroed array and five assignments): the forward kinematics builds
    about twenty of these per call, and stacking nine arrays each cost twice as much.
    """
    c, s = np.cos(a), np.sin(a)
    out = np.zeros(np.shape(c) + (3, 3), dtype=np.result_type(c))
    i, j = ((1, 2), (2, 0), (0, 1))[axis]   # the plane the rotation turns, right-handed
    out[..., axis, axis] = 1
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def rot_x(a: np.ndarray) -> np.ndarray:
    """Rotations about x by angles ``a`` (any shape): ``(..., 3, 3)``, dtype of ``a``."""
    return _rotation(a, 0)


def rot_y(a: np.ndarray) -> np.ndarray:
    """Rotations about y (``Ry(a) z = (sin a, 0, cos a)``): ``(..., 3, 3)``."""
    return _rotation(a, 1)


def rot_z(a: np.ndarray) -> np.ndarray:
    """Rotations about z (``Rz(a) x = (cos a, sin a, 0)``): ``(..., 3, 3)``."""
    return _rotation(a, 2)


@dataclasses.dataclass(frozen=True)
class BodyPose:
    """Forward kinematics result for ``(..., 24)`` parameters (leading shape kept).

    ``rotations (..., 10, 3, 3)`` part-to-world rotations (columns = part axes in world),
    ``origins (..., 10, 3)`` part origins in world (m), ``joints (..., 15, 3)`` the HumanEva
    joints in ``hppf_ros.joints.JOINT_NAMES`` order (m).
    """

    rotations: np.ndarray
    origins: np.ndarray
    joints: np.ndarray


def _col(params: np.ndarray, name: str) -> np.ndarray:
    return params[:, PARAM_INDEX[name]]


def _limb(parent: np.ndarray, proximal: np.ndarray, p: np.ndarray, side: str,
          kind: str, upper_len: float, lower_len: float
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Chain rotations of one limb and its middle and end joints (see module docstring)."""
    s = 1.0 if side == "left" else -1.0
    if kind == "arm":
        names = ("shoulder_flexion", "shoulder_abduction", "shoulder_twist", "elbow_flexion")
        hinge_sign = -1.0
    else:
        names = ("hip_flexion", "hip_abduction", "hip_twist", "knee_flexion")
        hinge_sign = 1.0
    flex, abd, twist, hinge = (_col(p, f"{side}_{n}") for n in names)
    upper = parent @ rot_y(-flex) @ rot_x(s * abd) @ rot_z(-s * twist)
    lower = upper @ rot_y(hinge_sign * hinge)
    middle = proximal - upper_len * upper[:, :, 2]
    end = middle - lower_len * lower[:, :, 2]
    return upper, lower, middle, end


def forward_kinematics(params: np.ndarray, shape: BodyShape,
                       use_numba: bool | None = None) -> BodyPose:
    """Part frames and joints of ``(..., 24)`` parameters; float32 in gives float32 out.

    Batched over the leading axes (no loop over particles): the hot path of every
    likelihood evaluation. ``use_numba`` (None: when installed): one compiled pass
    (:func:`_fk_loops`) instead of the NumPy path's ~150 small array operations, most of
    them stacked 3x3 products that NumPy hands to BLAS one matrix at a time; the same
    numbers bit for bit on this machine (``test_model_kinematics`` compares both paths).
    """
    params = check_params(params)
    lead = params.shape[:-1]
    p = params.reshape(-1, params.shape[-1])
    if use_compiled(use_numba, "forward_kinematics") and p.dtype in (np.float32, np.float64):
        pose = _fk_compiled(p, shape)
    else:
        pose = _fk_numpy(p, shape)
    return BodyPose(
        rotations=pose.rotations.reshape(lead + (N_PARTS, 3, 3)),
        origins=pose.origins.reshape(lead + (N_PARTS, 3)),
        joints=pose.joints.reshape(lead + (N_JOINTS, 3)),
    )


def _fk_numpy(p: np.ndarray, shape: BodyShape) -> BodyPose:
    """:func:`forward_kinematics` of ``(n, 24)`` parameters in NumPy (the reference path)."""
    dt = p.dtype
    n = p.shape[0]
    L = shape.lengths.astype(dt)
    flip = _FLIP.astype(dt)

    pelvis = p[:, 0:3]
    body = rot_z(_col(p, "body_yaw"))
    az, tilt = _col(p, "spine_azimuth"), _col(p, "spine_tilt")
    torso = body @ rot_z(az) @ rot_y(tilt) @ rot_z(-az)
    thorax = pelvis + L[PART_INDEX["torso"]] * torso[:, :, 2]
    head_rot = torso @ rot_y(_col(p, "neck_flexion")) @ rot_x(-_col(p, "neck_lateral"))
    head_base = thorax + dt.type(shape.neck_length) * head_rot[:, :, 2]
    head_reach = L[PART_INDEX["head"]] + dt.type(shape.crown_length)
    head_top = head_base + head_reach * head_rot[:, :, 2]

    rotations = np.empty((n, N_PARTS, 3, 3), dtype=dt)
    origins = np.empty((n, N_PARTS, 3), dtype=dt)
    joints = np.empty((n, N_JOINTS, 3), dtype=dt)
    rotations[:, PART_INDEX["torso"]] = torso
    origins[:, PART_INDEX["torso"]] = pelvis
    rotations[:, PART_INDEX["head"]] = head_rot
    origins[:, PART_INDEX["head"]] = head_base
    joints[:, JOINT_INDEX["pelvis"]] = pelvis
    joints[:, JOINT_INDEX["thorax"]] = thorax
    joints[:, JOINT_INDEX["head"]] = head_top

    sh = shape.shoulder_offset.astype(dt)
    hip = dt.type(shape.hip_half_width)
    for side, s in (("left", 1.0), ("right", -1.0)):
        shoulder = thorax + torso @ (sh * np.array([1.0, s, 1.0], dtype=dt))
        hip_joint = pelvis + (s * hip) * body[:, :, 1]
        for kind, parent, prox, upper_name, lower_name, joint_names in (
            ("arm", torso, shoulder, "upper_arm", "lower_arm", ("shoulder", "elbow", "wrist")),
            ("leg", body, hip_joint, "thigh", "shin", ("hip", "knee", "ankle")),
        ):
            ku, kl = PART_INDEX[f"{side}_{upper_name}"], PART_INDEX[f"{side}_{lower_name}"]
            upper, lower, middle, end = _limb(parent, prox, p, side, kind, L[ku], L[kl])
            rotations[:, ku] = upper @ flip
            rotations[:, kl] = lower @ flip
            origins[:, ku] = prox
            origins[:, kl] = middle
            for name, point in zip(joint_names, (prox, middle, end), strict=True):
                joints[:, JOINT_INDEX[f"{side}_{name}"]] = point

    return BodyPose(rotations=rotations, origins=origins, joints=joints)


_LIMB_ANGLES = {"arm": ("shoulder_flexion", "shoulder_abduction", "shoulder_twist",
                        "elbow_flexion"),
                "leg": ("hip_flexion", "hip_abduction", "hip_twist", "knee_flexion")}
_LIMB_PARTS = {"arm": ("upper_arm", "lower_arm", ("shoulder", "elbow", "wrist")),
               "leg": ("thigh", "shin", ("hip", "knee", "ankle"))}
#: Limbs in the order of :func:`_fk_loops`' table (left arm, left leg, right arm, right leg).
_LIMBS = tuple((side, kind) for side in ("left", "right") for kind in ("arm", "leg"))
#: Per limb: part upper, part lower, joints proximal, middle, end, parent (0 torso, 1 body).
_LIMB_TABLE = np.array([
    [PART_INDEX[f"{side}_{_LIMB_PARTS[kind][0]}"], PART_INDEX[f"{side}_{_LIMB_PARTS[kind][1]}"],
     *(JOINT_INDEX[f"{side}_{j}"] for j in _LIMB_PARTS[kind][2]), 0 if kind == "arm" else 1]
    for side, kind in _LIMBS], dtype=np.int64)
_TRUNK_INDEX = np.array([PART_INDEX["torso"], PART_INDEX["head"], JOINT_INDEX["pelvis"],
                         JOINT_INDEX["thorax"], JOINT_INDEX["head"]], dtype=np.int64)


def _fk_angles(p: np.ndarray) -> np.ndarray:
    """``(n, 22)`` the angles the NumPy path turns its elementary rotations by, in its order.

    Yaw, azimuth, tilt, -azimuth, neck flexion, -neck lateral, then per limb of ``_LIMBS``
    -flexion, s abduction, -s twist and the hinge (negated for the elbow): the same
    arguments as :func:`_fk_numpy`'s, so ``np.cos``/``np.sin`` of them are its values.
    """
    cols = [_col(p, "body_yaw"), _col(p, "spine_azimuth"), _col(p, "spine_tilt"),
            -_col(p, "spine_azimuth"), _col(p, "neck_flexion"), -_col(p, "neck_lateral")]
    for side, kind in _LIMBS:
        s = 1.0 if side == "left" else -1.0
        flex, abd, twist, hinge = (_col(p, f"{side}_{n}") for n in _LIMB_ANGLES[kind])
        cols += [-flex, s * abd, -s * twist, (-1.0 if kind == "arm" else 1.0) * hinge]
    return np.stack(cols, axis=1)


def _fk_compiled(p: np.ndarray, shape: BodyShape) -> BodyPose:
    """:func:`forward_kinematics` of ``(n, 24)`` float parameters by :func:`_fk_loops`."""
    dt = p.dtype
    n = p.shape[0]
    angles = _fk_angles(p)
    L = shape.lengths.astype(dt)
    sh = shape.shoulder_offset.astype(dt)
    hip = dt.type(shape.hip_half_width)
    # The NumPy path's scalars, computed as it does: torso, neck, head reach, then the
    # signed hip half width per side.
    consts = np.array([L[PART_INDEX["torso"]], dt.type(shape.neck_length),
                       L[PART_INDEX["head"]] + dt.type(shape.crown_length),
                       1.0 * hip, -1.0 * hip], dtype=dt)
    rotations = np.empty((n, N_PARTS, 3, 3), dtype=dt)
    origins = np.empty((n, N_PARTS, 3), dtype=dt)
    joints = np.empty((n, N_JOINTS, 3), dtype=dt)
    pelvis, cos, sin = np.ascontiguousarray(p[:, 0:3]), np.cos(angles), np.sin(angles)
    shoulders = np.empty((2, n, 3), dt)
    args = (L, consts, _LIMB_TABLE, _TRUNK_INDEX, np.zeros(1, dt), rotations, origins, joints)
    _FK_KERNEL(pelvis, cos, sin, shoulders, 0, *args)
    # The shoulders as the NumPy path computes them: its stacked matrix-vector product is
    # one BLAS gemv over all particles, whose rounding depends on the row's position.
    torso = np.ascontiguousarray(rotations[:, PART_INDEX["torso"]])
    thorax = joints[:, JOINT_INDEX["thorax"]]
    for i, s in enumerate((1.0, -1.0)):
        shoulders[i] = thorax + torso @ (sh * np.array([1.0, s, 1.0], dtype=dt))
    _FK_KERNEL(pelvis, cos, sin, shoulders, 1, *args)
    return BodyPose(rotations=rotations, origins=origins, joints=joints)


def _rot_into(out: np.ndarray, axis: int, c: float, s: float, zero: float) -> None:
    """:func:`_rotation` of one angle (its cosine and sine) into ``out (3, 3)``."""
    out[:, :] = zero
    i, j = (1, 2) if axis == 0 else ((2, 0) if axis == 1 else (0, 1))
    out[axis, axis] = zero + 1
    out[i, i] = c
    out[j, j] = c
    out[i, j] = -s
    out[j, i] = s


def _matmul_into(out: np.ndarray, a: np.ndarray, b: np.ndarray) -> None:
    """``out = a @ b`` of 3x3 matrices as BLAS computes it: ``fma`` chains over k = 0, 1, 2."""
    for r in range(3):
        for c in range(3):
            out[r, c] = fma(a[r, 2], b[2, c], fma(a[r, 1], b[1, c], a[r, 0] * b[0, c]))


def _chain(out: np.ndarray, tmp: np.ndarray, rot: np.ndarray, parent: np.ndarray,
           cos: np.ndarray, sin: np.ndarray, first: int, axes: tuple, zero: float) -> None:
    """``out = parent @ R(axes[0]) @ R(axes[1]) ...`` (left to right, as NumPy's ``@``)."""
    src = parent
    for k in range(len(axes)):
        _rot_into(rot, axes[k], cos[first + k], sin[first + k], zero)
        dst = out if (len(axes) - k) % 2 == 1 else tmp
        _matmul_into(dst, src, rot)
        src = dst


def _fk_loops(pelvis: np.ndarray, cos: np.ndarray, sin: np.ndarray, shoulders: np.ndarray,
              stage: int, lengths: np.ndarray, consts: np.ndarray, limbs: np.ndarray,
              trunk: np.ndarray, zeros: np.ndarray, rotations: np.ndarray,
              origins: np.ndarray, joints: np.ndarray) -> None:
    """The compiled form of :func:`_fk_numpy`, one particle at a time, in two stages.

    Stage 0: the torso and head frames and the trunk's joints; stage 1: the limbs, from
    ``shoulders (2, n, 3)`` (left, right) that :func:`_fk_compiled` computes in between.
    Every value is the NumPy path's, in its dtype and order: its elementary rotations from
    the same cosines and sines (:func:`_fk_angles`), its 3x3 products as BLAS's fma chains
    (:func:`_matmul_into`), its vector sums as separate multiplies and adds.
    """
    zero = zeros[0]
    dt = zeros.dtype
    body = np.empty((3, 3), dt)
    torso = np.empty((3, 3), dt)
    head = np.empty((3, 3), dt)
    upper = np.empty((3, 3), dt)
    lower = np.empty((3, 3), dt)
    tmp = np.empty((3, 3), dt)
    rot = np.empty((3, 3), dt)
    flip = np.empty((3, 3), dt)
    _rot_into(flip, 0, zero - 1, zero, zero)     # diag(1, -1, -1)
    for n in range(pelvis.shape[0]):
        cs, sn = cos[n], sin[n]
        _rot_into(body, 2, cs[0], sn[0], zero)
        if stage == 0:
            _chain(torso, tmp, rot, body, cs, sn, 1, (2, 1, 2), zero)
            _chain(head, tmp, rot, torso, cs, sn, 4, (1, 0), zero)
            rotations[n, trunk[0]] = torso
            rotations[n, trunk[1]] = head
            for k in range(3):
                pk = pelvis[n, k]
                thorax = pk + consts[0] * torso[k, 2]
                base = thorax + consts[1] * head[k, 2]
                origins[n, trunk[0], k] = pk
                origins[n, trunk[1], k] = base
                joints[n, trunk[2], k] = pk
                joints[n, trunk[3], k] = thorax
                joints[n, trunk[4], k] = base + consts[2] * head[k, 2]
            continue
        torso[:, :] = rotations[n, trunk[0]]
        for m in range(limbs.shape[0]):
            ku, kl, jp, jm, je = limbs[m, 0], limbs[m, 1], limbs[m, 2], limbs[m, 3], limbs[m, 4]
            parent = torso if limbs[m, 5] == 0 else body
            _chain(upper, tmp, rot, parent, cs, sn, 6 + 4 * m, (1, 0, 2), zero)
            _chain(lower, tmp, rot, upper, cs, sn, 9 + 4 * m, (1,), zero)
            _matmul_into(rotations[n, ku], upper, flip)
            _matmul_into(rotations[n, kl], lower, flip)
            for k in range(3):
                if limbs[m, 5] == 0:
                    prox = shoulders[m // 2, n, k]
                else:                         # hip: pelvis + (s hip) body[:, 1]
                    prox = pelvis[n, k] + consts[3 + m // 2] * body[k, 1]
                middle = prox - lengths[ku] * upper[k, 2]
                origins[n, ku, k] = prox
                origins[n, kl, k] = middle
                joints[n, jp, k] = prox
                joints[n, jm, k] = middle
                joints[n, je, k] = middle - lengths[kl] * lower[k, 2]


def joint_positions(params: np.ndarray, shape: BodyShape) -> np.ndarray:
    """The 15 HumanEva joints ``(..., 15, 3)`` in metres (the evaluation output)."""
    return forward_kinematics(params, shape).joints


def _wrap_near(values: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """Add multiples of 2 pi so that each value lies within pi of its range's middle."""
    mid = (low + high) / 2
    return (values - mid + np.pi) % (2 * np.pi) - np.pi + mid


def canonical_params(params: np.ndarray) -> np.ndarray:
    """An equivalent parameter set (same joints and part surfaces) that is in range if any is.

    Several parameter vectors give the same body; a solver or a random walk can drift from
    one to another through a singular pose (an upright torso, a straight limb, gimbal
    lock). Out-of-range values are replaced, where that brings them in range, by:

    * any angle +/- 2 pi;
    * spine ``(tilt, az) -> (-tilt, az +/- pi)`` (the same lean);
    * limb Euler triple ``(flex, abd, twist) -> (flex + pi, pi - abd, twist + pi)``
      (``Ry(b) Rx(a) Rz(g) = Ry(b + pi) Rx(pi - a) Rz(g + pi)``);
    * limb hinge ``(twist, hinge) -> (twist + pi, -hinge)``: the lower bone is the same,
      its frame turned half a turn about the (round) limb axis.

    In-range values are never changed, so a well-behaved sequence stays continuous.
    Body yaw is left unwrapped.
    """
    from hppf_ros.model.params import HIGH, LOW, WRAP, distance_outside

    out = check_params(params).astype(float, copy=True)
    lead = out.shape[:-1]
    p = out.reshape(-1, out.shape[-1])
    angles = [i for i in range(p.shape[1]) if i >= 3 and not WRAP[i]]
    d = distance_outside(p)
    for i in angles:
        wrapped = _wrap_near(p[:, i], LOW[i], HIGH[i])
        p[:, i] = np.where(d[:, i] > 0, wrapped, p[:, i])

    def choose(cols: list[int], *candidates: np.ndarray) -> None:
        """Replace ``p[:, cols]`` by the least out-of-range candidate (ties: keep ``p``)."""
        options = [p[:, cols]]
        for cand in candidates:
            cand = cand.copy()
            for n, i in enumerate(cols):
                cand[:, n] = _wrap_near(cand[:, n], LOW[i], HIGH[i])
            options.append(cand)
        stack = np.stack(options)                                     # (K, N, len(cols))
        outside = (np.maximum(LOW[cols] - stack, 0) + np.maximum(stack - HIGH[cols], 0))
        best = np.argmin(outside.sum(-1), axis=0)                     # first minimum
        p[:, cols] = stack[best, np.arange(len(p))]

    ti, ai = PARAM_INDEX["spine_tilt"], PARAM_INDEX["spine_azimuth"]
    choose([ti, ai], np.stack([-p[:, ti], p[:, ai] + np.pi], axis=-1))
    for side in ("left", "right"):
        for names in (("shoulder_flexion", "shoulder_abduction", "shoulder_twist",
                       "elbow_flexion"),
                      ("hip_flexion", "hip_abduction", "hip_twist", "knee_flexion")):
            f, a, t, h = (p[:, PARAM_INDEX[f"{side}_{n}"]] for n in names)
            choose([PARAM_INDEX[f"{side}_{n}"] for n in names],
                   np.stack([f, a, t + np.pi, -h], axis=-1),
                   np.stack([f + np.pi, np.pi - a, t + np.pi, h], axis=-1),
                   np.stack([f + np.pi, np.pi - a, t, -h], axis=-1))
    return p.reshape(lead + (p.shape[1],))


# Imported last: ``hppf_ros.likelihood``, whose ``jit`` module holds the compilation
# helpers, imports this module (``BodyPose``, ``forward_kinematics``, defined above).
from hppf_ros.likelihood.jit import HAVE_NUMBA, compile_loops, fma, use_compiled  # noqa: E402

if HAVE_NUMBA:
    from hppf_ros.likelihood.jit import numba

    _rot_into = numba.njit(cache=True, inline="always")(_rot_into)
    _matmul_into = numba.njit(cache=True, inline="always")(_matmul_into)
    _chain = numba.njit(cache=True)(_chain)
_FK_KERNEL = compile_loops(_fk_loops)
