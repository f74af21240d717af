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


def forward_kinematics(params: np.ndarray, shape: BodyShape) -> BodyPose:
    """Part frames and joints of ``(..., 24)`` parameters; float32 in gives float32 out.

    Batched over the leading axes (no loop over particles): the hot path of every
    likelihood evaluation.
    """
    params = check_params(params)
    lead = params.shape[:-1]
    p = params.reshape(-1, params.shape[-1])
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

    return BodyPose(
        rotations=rotations.reshape(lead + (N_PARTS, 3, 3)),
        origins=origins.reshape(lead + (N_PARTS, 3)),
        joints=joints.reshape(lead + (N_JOINTS, 3)),
    )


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
