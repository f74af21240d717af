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

"""Fit the body model to joint positions: the shape once, then 24 parameters per frame.

The motion model is trained from fitted mocap and the tracker is initialised from a fitted
ground-truth pose, so this is where "mocap" becomes "model parameters". The fit:

1. shape (:func:`fit_shape`): bone lengths are the median joint-to-joint distances over
   the sequence; the hip half-width is the median half hip-to-hip distance; the shoulder
   offset is the median shoulder position relative to the thorax in the torso frame
   (axis pelvis->thorax, lateral along the shoulder line); radii follow the anthropometric
   proportions of :meth:`BodyShape.from_lengths`;
2. pose (:func:`fit_pose` / :func:`fit_sequence`): ``scipy.optimize.least_squares``
   (Levenberg-Marquardt) on the 45 joint residuals (m), plus a weak pull of the angles
   toward a reference pose (the previous frame, warm start) that only decides directions
   the joints do not see (the twist of a straight limb, the azimuth of an upright torso),
   plus the soft range penalty of the parameter table. The first frame starts from the
   closed-form inverse kinematics of :func:`inverse_kinematics`. The Jacobian is one
   batched forward-kinematics call over 24 perturbed copies, which keeps a frame at a few
   milliseconds.

Body yaw is kept continuous (unwrapped) along a sequence: each frame starts from the
previous one, so a subject turning twice ends near 4 pi, never jumping by 2 pi.
"""

from __future__ import annotations

import dataclasses
import zipfile
from pathlib import Path

import numpy as np

from hppf_ros.errors import HppfError
from hppf_ros.joints import JOINT_INDEX, JOINT_NAMES, N_JOINTS
from hppf_ros.model.kinematics import (
    canonical_params,
    forward_kinematics,
    rot_x,
    rot_y,
    rot_z,
)
from hppf_ros.model.params import (
    ANGLE_INDEX,
    N_PARAMS,
    PARAM_INDEX,
    check_params,
    distance_outside,
)
from hppf_ros.model.shape import PART_NAMES, BodyShape

#: Weight (m per rad) of the pull toward the reference pose.
REFERENCE_WEIGHT = 0.003
# The pull acts on the angles that can become unobservable (not on the yaw, which the hip
# line always fixes, nor on the root position).
_PULLED = np.setdiff1d(ANGLE_INDEX, [PARAM_INDEX["body_yaw"]])
#: Weight (m per unit of distance outside) of the soft range penalty.
RANGE_WEIGHT = 0.05
#: Worst joint error (m) above which a warm-started solve is retried from scratch.
RESTART_ERROR = 0.04
_EPS = 1e-6

#: The joint pair each part's frustum spans; its median length gives the part's length.
PART_BONES: dict[str, tuple[str, str]] = {
    "torso": ("pelvis", "thorax"), "head": ("thorax", "head"),
    "left_upper_arm": ("left_shoulder", "left_elbow"),
    "left_lower_arm": ("left_elbow", "left_wrist"),
    "right_upper_arm": ("right_shoulder", "right_elbow"),
    "right_lower_arm": ("right_elbow", "right_wrist"),
    "left_thigh": ("left_hip", "left_knee"), "left_shin": ("left_knee", "left_ankle"),
    "right_thigh": ("right_hip", "right_knee"), "right_shin": ("right_knee", "right_ankle"),
}
assert set(PART_BONES) == set(PART_NAMES)


class FitError(ValueError, HppfError):
    """Bad input to the fit or a malformed fitted-sequence file."""


def _check_joints(joints: np.ndarray, what: str = "joints") -> np.ndarray:
    arr = np.asarray(joints, dtype=float)
    if arr.ndim < 2 or arr.shape[-2:] != (N_JOINTS, 3):
        raise FitError(f"{what}: expected (..., {N_JOINTS}, 3) joint positions in metres, "
                       f"got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise FitError(f"{what}: contains non-finite joint positions")
    return arr


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _j(joints: np.ndarray, name: str) -> np.ndarray:
    return joints[..., JOINT_INDEX[name], :]


def fit_shape(joints: np.ndarray) -> BodyShape:
    """Body shape from a joint sequence ``(T, 15, 3)`` in metres (see module docstring)."""
    joints = _check_joints(joints).reshape(-1, N_JOINTS, 3)
    bones = {part: float(np.median(np.linalg.norm(_j(joints, a) - _j(joints, b), axis=-1)))
             for part, (a, b) in PART_BONES.items()}
    hip_half = float(np.median(np.linalg.norm(
        _j(joints, "left_hip") - _j(joints, "right_hip"), axis=-1))) / 2
    thorax = _j(joints, "thorax")
    z = _unit(thorax - _j(joints, "pelvis"))
    across = _j(joints, "left_shoulder") - _j(joints, "right_shoulder")
    y = _unit(across - (across * z).sum(-1, keepdims=True) * z)
    x = np.cross(y, z)
    mid = (_j(joints, "left_shoulder") + _j(joints, "right_shoulder")) / 2 - thorax
    offset = np.array([np.median((mid * x).sum(-1)),
                       np.median(np.linalg.norm(across, axis=-1)) / 2,
                       np.median((mid * z).sum(-1))])
    return BodyShape.from_lengths(bones, hip_half, offset)


def shape_error_mm(shape: BodyShape, truth: BodyShape) -> dict[str, float]:
    """Bone length of ``shape`` minus that of ``truth`` (mm, signed), by part name.

    Joint-to-joint bones (:meth:`BodyShape.bone_lengths`); ``truth`` is typically
    :func:`fit_shape` of a sequence's ground-truth joints.
    """
    diff = 1e3 * (shape.bone_lengths() - truth.bone_lengths())
    return {name: float(d) for name, d in zip(PART_NAMES, diff, strict=True)}


def _limb_angles(parent: np.ndarray, proximal: np.ndarray, middle: np.ndarray,
                 end: np.ndarray, side: float, hinge_sign: float) -> np.ndarray:
    """Closed-form (flexion, abduction, twist, hinge) of one limb, ``(T, 4)``.

    Inverts the chain of :mod:`hppf_ros.model.kinematics`: the upper bone direction in
    the parent frame is ``(cos a sin f, s sin a, -cos a cos f)``; the lower bone in the
    twisted upper frame is ``Rz(-s t) (-h sin k, 0, -cos k)`` with ``h`` the hinge sign.
    """
    d = np.einsum("tji,tj->ti", parent, _unit(middle - proximal))
    abd = np.arcsin(np.clip(side * d[:, 1], -1, 1))
    flex = np.arctan2(d[:, 0], -d[:, 2])
    upper = parent @ rot_y(-flex) @ rot_x(side * abd)
    u = np.einsum("tji,tj->ti", upper, _unit(end - middle))
    hinge = np.arccos(np.clip(-u[:, 2], -1, 1))
    # hinge_sign -1 (elbow): u = (sin k cos t, -s sin k sin t, .); +1 (knee): negated x, y.
    twist = np.arctan2(side * hinge_sign * u[:, 1], -hinge_sign * u[:, 0])
    twist = np.where(np.sin(hinge) > 1e-9, twist, 0.0)   # straight limb: twist undefined
    return np.stack([flex, abd, twist, hinge], axis=-1)


def inverse_kinematics(joints: np.ndarray) -> np.ndarray:
    """Closed-form parameters ``(T, 24)`` from joints ``(T, 15, 3)`` (the fit's start).

    Exact for joints the model produced: the yaw comes from the hip line (the body frame's
    y axis), each bone direction from its joints. Real joints have a pelvis that rolls and
    a torso that twists against it, which the model cannot both follow, so
    :func:`fit_pose` refines this start by least squares.
    """
    joints = _check_joints(joints)
    lead = joints.shape[:-2]
    jt = joints.reshape(-1, N_JOINTS, 3)
    out = np.zeros((jt.shape[0], N_PARAMS))
    pelvis, thorax = _j(jt, "pelvis"), _j(jt, "thorax")
    out[:, 0:3] = pelvis
    left = _j(jt, "left_hip") - _j(jt, "right_hip")    # the body frame's y axis
    yaw = np.arctan2(-left[:, 0], left[:, 1])            # forward = left x up
    out[:, PARAM_INDEX["body_yaw"]] = yaw
    body = rot_z(yaw)
    d = np.einsum("tji,tj->ti", body, _unit(thorax - pelvis))
    tilt = np.arccos(np.clip(d[:, 2], -1, 1))
    az = np.arctan2(d[:, 1], d[:, 0])
    back = np.abs(az) > np.pi / 2
    az = np.where(back, az - np.pi * np.sign(az), az)
    tilt = np.where(back, -tilt, tilt)
    out[:, PARAM_INDEX["spine_tilt"]] = tilt
    out[:, PARAM_INDEX["spine_azimuth"]] = az
    torso = body @ rot_z(az) @ rot_y(tilt) @ rot_z(-az)
    h = np.einsum("tji,tj->ti", torso, _unit(_j(jt, "head") - thorax))
    out[:, PARAM_INDEX["neck_lateral"]] = np.arcsin(np.clip(h[:, 1], -1, 1))
    out[:, PARAM_INDEX["neck_flexion"]] = np.arctan2(h[:, 0], h[:, 2])
    for side, s in (("left", 1.0), ("right", -1.0)):
        arm = _limb_angles(torso, _j(jt, f"{side}_shoulder"), _j(jt, f"{side}_elbow"),
                           _j(jt, f"{side}_wrist"), s, -1.0)
        leg = _limb_angles(body, _j(jt, f"{side}_hip"), _j(jt, f"{side}_knee"),
                           _j(jt, f"{side}_ankle"), s, 1.0)
        out[:, PARAM_INDEX[f"{side}_shoulder_flexion"]:
            PARAM_INDEX[f"{side}_elbow_flexion"] + 1] = arm
        out[:, PARAM_INDEX[f"{side}_hip_flexion"]:PARAM_INDEX[f"{side}_knee_flexion"] + 1] = leg
    return out.reshape(lead + (N_PARAMS,))


def _residuals_batch(ps: np.ndarray, target: np.ndarray, reference: np.ndarray,
                     shape: BodyShape) -> np.ndarray:
    """Residual vectors ``(B, 45 + 20 + 24)`` for a batch of parameter vectors."""
    joints = forward_kinematics(ps, shape).joints
    r_joint = (joints - target).reshape(len(ps), -1)
    r_ref = REFERENCE_WEIGHT * (ps[:, _PULLED] - reference[_PULLED])
    r_range = RANGE_WEIGHT * distance_outside(ps)
    return np.concatenate([r_joint, r_ref, r_range], axis=1)


def _solve(target: np.ndarray, shape: BodyShape, x0: np.ndarray,
           reference: np.ndarray) -> tuple[np.ndarray, float]:
    """One least-squares solve; returns canonical parameters and the worst joint error (m)."""
    # imported when first used: a node that starts by detection never pays for
    # scipy.optimize (35-45 MB resident, docs/throughput.md)
    from scipy.optimize import least_squares

    steps = np.vstack([x0[None], x0 + _EPS * np.eye(N_PARAMS)])

    def fun(x: np.ndarray) -> np.ndarray:
        return _residuals_batch(x[None], target, reference, shape)[0]

    def jac(x: np.ndarray) -> np.ndarray:
        r = _residuals_batch(x + steps - x0, target, reference, shape)
        return ((r[1:] - r[0]) / _EPS).T

    x = canonical_params(least_squares(fun, x0, jac=jac, method="lm", xtol=1e-10,
                                       ftol=1e-10).x)
    worst = np.linalg.norm(forward_kinematics(x, shape).joints - target, axis=-1).max()
    return x, float(worst)


def fit_pose(joints: np.ndarray, shape: BodyShape, start: np.ndarray | None = None,
             reference: np.ndarray | None = None) -> np.ndarray:
    """Best 24 parameters for one pose's 15 joints ``(15, 3)`` (m), given a shape.

    ``start`` (default: closed-form inverse kinematics) is where the solver begins;
    ``reference`` (default: ``start``) is the pose the weak angle pull aims at. If the
    solution from ``start`` leaves a joint more than ``RESTART_ERROR`` off (a warm start
    from a very different pose, a local minimum), the solve is repeated from inverse
    kinematics and the better of the two kept. The result is canonical
    (:func:`~hppf_ros.model.kinematics.canonical_params`). Used to initialise the tracker
    from ground truth and, frame by frame, by :func:`fit_sequence`.
    """
    target = _check_joints(joints)
    if target.shape != (N_JOINTS, 3):
        raise FitError(f"fit_pose: expected one pose (15, 3), got {target.shape}")
    ik = inverse_kinematics(target)
    x0 = ik if start is None else np.asarray(check_params(start, "start"), dtype=float)
    x0 = x0.reshape(N_PARAMS)
    ref = x0 if reference is None else np.asarray(reference, dtype=float).reshape(N_PARAMS)
    x, worst = _solve(target, shape, x0, ref)
    if start is not None and worst > RESTART_ERROR:
        x_ik, worst_ik = _solve(target, shape, ik, ik)
        if worst_ik < worst:
            x = x_ik
    return x


@dataclasses.dataclass(frozen=True)
class FittedSequence:
    """A joint sequence fitted into the body model.

    ``params (T, 24)`` (yaw unwrapped), ``errors (T, 15)`` per-joint fit error in metres,
    ``sample_indices (T,)`` the rows of the source sequence that were fitted, ``fps`` the
    rate of the fitted samples (Hz), ``source_fps`` the rate of the source, ``name`` the
    source (clip name).
    """

    shape: BodyShape
    params: np.ndarray
    errors: np.ndarray
    sample_indices: np.ndarray
    fps: float
    source_fps: float
    name: str = ""

    def __post_init__(self) -> None:
        t = len(self.params)
        if (np.shape(self.params) != (t, N_PARAMS) or np.shape(self.errors) != (t, N_JOINTS)
                or np.shape(self.sample_indices) != (t,)):
            raise FitError(f"FittedSequence {self.name!r}: inconsistent shapes params "
                           f"{np.shape(self.params)}, errors {np.shape(self.errors)}, "
                           f"sample_indices {np.shape(self.sample_indices)}")

    @property
    def n_frames(self) -> int:
        """Number of fitted frames."""
        return len(self.params)

    def joint_errors_mm(self) -> dict[str, float]:
        """Mean fit error per joint, mm (HumanEva joint names)."""
        return {n: float(e) for n, e in zip(JOINT_NAMES, 1000 * self.errors.mean(0),
                                            strict=True)}

    @property
    def mean_error_mm(self) -> float:
        """Mean over frames and joints of the 3D fit error, mm (HumanEva's D)."""
        return float(1000 * self.errors.mean())

    def joints(self) -> np.ndarray:
        """Fitted model joints ``(T, 15, 3)`` in metres."""
        return forward_kinematics(self.params, self.shape).joints

    def save(self, path: str | Path) -> None:
        """Write to an npz (shape keys prefixed ``shape_``)."""
        np.savez(Path(path), params=self.params, errors=self.errors,
                 sample_indices=self.sample_indices, fps=np.array(self.fps),
                 source_fps=np.array(self.source_fps), name=np.array(self.name),
                 **self.shape.to_dict("shape_"))

    @classmethod
    def load(cls, path: str | Path) -> FittedSequence:
        """Read a file written by :meth:`save`; errors name the file and the key."""
        path = Path(path)
        keys = ("params", "errors", "sample_indices", "fps", "source_fps", "name")
        try:
            with np.load(path, allow_pickle=False) as z:
                data = {k: z[k] for k in z.files}
        except (OSError, zipfile.BadZipFile, ValueError) as exc:
            raise FitError(f"{path}: cannot read fitted sequence: {exc}") from exc
        missing = [k for k in keys if k not in data]
        if missing:
            raise FitError(f"{path}: not a fitted sequence, missing keys {missing}")
        try:
            return cls(shape=BodyShape.from_dict(data, "shape_", source=str(path)),
                       params=np.asarray(data["params"], dtype=float),
                       errors=np.asarray(data["errors"], dtype=float),
                       sample_indices=np.asarray(data["sample_indices"], dtype=int),
                       fps=float(data["fps"]), source_fps=float(data["source_fps"]),
                       name=str(data["name"]))
        except FitError as exc:
            raise FitError(f"{path}: {exc}") from exc


def fit_sequence(joints: np.ndarray, source_fps: float, sample_indices: np.ndarray | None = None,
                 shape: BodyShape | None = None, name: str = "") -> FittedSequence:
    """Fit a joint sequence ``(T, 15, 3)`` (m) at the rows ``sample_indices`` (default all).

    The shape is fitted from all ``T`` rows unless given; each frame starts from the
    previous frame's solution, which also keeps the body yaw continuous.
    """
    joints = _check_joints(joints)
    if joints.ndim != 3:
        raise FitError(f"fit_sequence: expected (T, 15, 3) joints, got {joints.shape}")
    idx = (np.arange(len(joints)) if sample_indices is None
           else np.asarray(sample_indices, dtype=int))
    if idx.ndim != 1 or len(idx) == 0 or idx.min() < 0 or idx.max() >= len(joints):
        raise FitError(f"fit_sequence {name!r}: sample_indices must be a non-empty 1-D "
                       f"array within 0..{len(joints) - 1}")
    if shape is None:
        shape = fit_shape(joints)
    params = np.empty((len(idx), N_PARAMS))
    previous: np.ndarray | None = None
    for t, row in enumerate(idx):
        params[t] = fit_pose(joints[row], shape, start=previous, reference=previous)
        previous = params[t]
    errors = np.linalg.norm(forward_kinematics(params, shape).joints - joints[idx], axis=-1)
    step = np.median(np.diff(idx)) if len(idx) > 1 else 1.0
    return FittedSequence(shape=shape, params=params, errors=errors, sample_indices=idx,
                          fps=float(source_fps / step), source_fps=float(source_fps),
                          name=name)

