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

"""REP-155 (ROS4HRI) body output: joint angles about human_description's axes and the root.

``hppf track`` (result bags) and the tracker node both publish an estimate as
``sensor_msgs/JointState`` on ``/humans/bodies/<id>/joint_states``; REP-155 consumers
(robot_state_publisher with the per-body URDF of :mod:`hppf_ros.rep155_urdf`, libhri,
hri_rviz) turn it into TF frames under ``body_<id>``. For the stock kinematic model to draw
our pose, the values must be angles about *its* joint axes, and the ``world -> body_<id>``
transform must be the one the angles were computed against. Both live here, in the ROS-free
core (no message types; callers build messages from these arrays).

The 20 revolute joints of human_description (names suffixed ``_<body_id>``, in the order
hri_fullbody publishes them) and what they carry; ``s`` is the side (l/r). Every rotation
below is taken from our forward kinematics (:mod:`hppf_ros.model.kinematics`), so the
URDF's frames *equal* ours wherever the URDF has the degrees of freedom:

* **Torso.** The URDF torso is ``body_<id>`` turned by ``waist`` about y (a forward lean)
  and has no lateral lean or twist, while ours leans toward any azimuth. Our torso
  rotation relative to the yaw frame is split as ``Rz(g) Rx(a) Ry(waist)`` (intrinsic
  Z-X-Y): ``waist`` is published, ``Rz(g) Rx(a)`` goes into the root transform
  (:func:`body_root_transform`: ``R_body Rz(g) Rx(a)`` at the pelvis). The URDF torso is then
  exactly ours; the cost is that the URDF's hips, fixed on the root's y axis, turn with a
  lateral lean (``hip_half_width * angle``), where ours stay level. Putting the lean
  anywhere else would move the thorax and everything above it by ``torso * angle``,
  some five times more.
* **Head** (``r_head`` about x, ``y_head`` about z, ``p_head`` about -y, in that order):
  our head rotation relative to the torso, decomposed X-Z-Y. Our model has no head yaw,
  but the X-Z-Y split of our pitch-then-roll gives a small ``y_head`` in general.
* **Arms** (``s_y_shoulder`` about -z (l) / +z (r), ``s_p_shoulder`` about +x (l) / -x
  (r), ``s_r_shoulder`` about +z (l) / -z (r): a Z-X-Z chain, i.e. the plane of
  elevation, the elevation, the twist about the bone): our upper-arm rotation relative to
  the torso, decomposed Z-X-Z after mirroring the right side onto the left (``S M S``,
  ``S = diag(1, -1, 1)``). ``s_elbow`` (about -y) equals our elbow flexion.
* **Legs** (``s_y_hip`` about -z on both sides, ``s_p_hip`` about +x (l) / -x (r): the
  abduction, ``s_r_hip`` about -y: the flexion; a Z-X-Y chain): our thigh rotation
  relative to the URDF root, decomposed Z-X-Y (right side mirrored; its ``y_hip`` is
  negated because the template does not mirror that axis). ``s_knee`` (about -y, negative
  bends) is minus our knee flexion.

Every Euler decomposition has two solutions (and 2 pi wraps); the one with the least
distance outside the URDF's joint limits is published, the principal one on ties. At
gimbal lock (a straight-hanging arm for Z-X-Z, a horizontal thigh's sideways rotation of
90 degrees for Z-X-Y) the first angle is set to 0 and the third takes the whole rotation.
The values are exact for the rotation whatever the limits say (robot_state_publisher does
not clamp), so a pose outside human_description's ranges (a thigh flexed beyond its 0.7
rad) is still drawn as tracked. The root position and yaw, no joints in the URDF, travel as
the ``world -> body_<id>`` transform only.
"""

from __future__ import annotations

import functools
import re
import uuid
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from hppf_ros.errors import HppfError
from hppf_ros.joints import JOINT_INDEX, N_JOINTS
from hppf_ros.model.kinematics import _wrap_near, forward_kinematics, rot_x, rot_z
from hppf_ros.model.params import N_PARAMS, PARAM_INDEX, check_params
from hppf_ros.model.shape import PART_INDEX, BodyShape

if TYPE_CHECKING:
    from hppf_ros.camera import Camera

#: human_description's revolute joints, in the order hri_fullbody publishes them.
JOINT_BASE_NAMES: tuple[str, ...] = (
    "waist", "r_head", "y_head", "p_head",
    "l_y_shoulder", "l_p_shoulder", "l_r_shoulder", "l_elbow",
    "r_y_shoulder", "r_p_shoulder", "r_r_shoulder", "r_elbow",
    "l_y_hip", "l_p_hip", "l_r_hip", "l_knee",
    "r_y_hip", "r_p_hip", "r_r_hip", "r_knee",
)
N_JOINT_STATES = len(JOINT_BASE_NAMES)
_BODY_ID = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")
_COLUMN = {name: k for k, name in enumerate(JOINT_BASE_NAMES)}

#: human_description's revolute joint limits (lower, upper) in rad (ros4hri
#: human_description ``urdf/human-tpl.xacro``, ROS 2 branch, with its arm-limit fix).
JOINT_LIMITS: dict[str, tuple[float, float]] = {
    "waist": (-0.2, 1.0), "r_head": (-1.0, 1.0), "y_head": (-1.4, 1.4),
    "p_head": (-1.5, 1.5),
    **{f"{s}_{name}": lim for s in "lr" for name, lim in (
        ("y_shoulder", (-1.1, 1.9)), ("p_shoulder", (-0.4, 3.3)),
        ("r_shoulder", (-1.7, 1.5)), ("elbow", (0.0, 2.5)),
        ("y_hip", (-0.1, 0.6)), ("p_hip", (-0.4, 3.3)), ("r_hip", (-0.4, 0.7)),
        ("knee", (-2.5, 0.0)))},
}
assert sorted(JOINT_LIMITS) == sorted(JOINT_BASE_NAMES)

#: Rotations do not depend on the body's dimensions; any shape gives the same angles.
_ANY_SHAPE = BodyShape.default()
#: Limb part frames are the chain frames turned half a turn about x (kinematics docstring).
_PART_TO_CHAIN = np.diag([1.0, -1.0, -1.0])
#: Mirror y: conjugating a right-side chain by it gives the left-side chain.
_MIRROR = np.diag([1.0, -1.0, 1.0])
#: Below this |sin| (|cos| for Tait-Bryan) of the middle angle the chain is gimbal-locked.
_GIMBAL = 1e-9


class BodyIdError(HppfError, ValueError):
    """A body id that cannot be a ROS name token (the message says which rule it breaks)."""


def new_body_id() -> str:
    """A fresh body id: 5 hex digits of a uuid4 (not from the filter's random generator).

    A ROS name token must not start with a digit, so ids starting with one are skipped.
    """
    while True:
        token = uuid.uuid4().hex[:5]
        if token[0].isalpha():
            return token


def check_body_id(body_id: str) -> str:
    """``body_id`` if it can be a ROS name token (``/humans/bodies/<id>/...``, ``_<id>``)."""
    if not _BODY_ID.match(body_id):
        raise BodyIdError(f"body_id: {body_id!r} is not a ROS name token (a letter, then "
                          f"letters, digits or '_')")
    return body_id


def joint_names(body_id: str) -> list[str]:
    """JointState names for body ``body_id`` (``<name>_<body_id>``, hri_fullbody order).

    A fresh list each call (a caller may change it); the names are formatted once per id,
    since the node sends them with every joint state.
    """
    return list(_joint_names(body_id))


@functools.lru_cache(maxsize=64)
def _joint_names(body_id: str) -> tuple[str, ...]:
    check_body_id(body_id)
    return tuple(f"{name}_{body_id}" for name in JOINT_BASE_NAMES)


def joint_states_topic(body_id: str) -> str:
    """``/humans/bodies/<body_id>/joint_states``."""
    check_body_id(body_id)
    return f"/humans/bodies/{body_id}/joint_states"


def urdf_topic(body_id: str) -> str:
    """``/humans/bodies/<body_id>/urdf`` (std_msgs/String, latched, read by libhri)."""
    check_body_id(body_id)
    return f"/humans/bodies/{body_id}/urdf"


def body_frame(body_id: str) -> str:
    """``body_<body_id>``: REP-155's body root frame (the URDF's root link)."""
    check_body_id(body_id)
    return f"body_{body_id}"


# -- Euler decompositions of (..., 3, 3) rotations; each returns (first, middle, third) ----
def _zxy(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``m = Rz(a) Rx(b) Ry(c)``, ``b`` in [-pi/2, pi/2]."""
    cos_b = np.hypot(m[..., 0, 1], m[..., 1, 1])
    b = np.arctan2(m[..., 2, 1], cos_b)
    lock = cos_b < _GIMBAL
    a = np.where(lock, 0.0, np.arctan2(-m[..., 0, 1], m[..., 1, 1]))
    c = np.where(lock, np.arctan2(m[..., 0, 2], m[..., 0, 0]),
                 np.arctan2(-m[..., 2, 0], m[..., 2, 2]))
    return a, b, c


def _xzy(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``m = Rx(a) Rz(b) Ry(c)``, ``b`` in [-pi/2, pi/2]."""
    cos_b = np.hypot(m[..., 1, 1], m[..., 2, 1])
    b = np.arctan2(-m[..., 0, 1], cos_b)
    lock = cos_b < _GIMBAL
    a = np.where(lock, 0.0, np.arctan2(m[..., 2, 1], m[..., 1, 1]))
    c = np.where(lock, np.arctan2(-m[..., 2, 0], m[..., 2, 2]),
                 np.arctan2(m[..., 0, 2], m[..., 0, 0]))
    return a, b, c


def _zxz(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``m = Rz(a) Rx(b) Rz(c)``, ``b`` in [0, pi]."""
    sin_b = np.hypot(m[..., 0, 2], m[..., 1, 2])
    b = np.arctan2(sin_b, m[..., 2, 2])
    lock = sin_b < _GIMBAL
    a = np.where(lock, 0.0, np.arctan2(m[..., 0, 2], -m[..., 1, 2]))
    c = np.where(lock, np.arctan2(-m[..., 0, 1], m[..., 0, 0]),
                 np.arctan2(m[..., 2, 0], m[..., 2, 1]))
    return a, b, c


def _alternative(a: np.ndarray, b: np.ndarray, c: np.ndarray,
                 proper: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The other Euler solution of the same rotation (proper: Z-X-Z; else Tait-Bryan)."""
    return a + np.pi, (-b if proper else np.pi - b), c + np.pi


def _within_limits(names: tuple[str, ...],
                   *candidates: tuple[np.ndarray, ...]) -> list[np.ndarray]:
    """Of equivalent joint triples, the one least outside ``names``' limits (first on ties).

    ``names`` are K joint triples (3K names) and each candidate holds 3K ``(N,)`` angles
    in that order; every triple is chosen on its own, all K in one batch (one call per
    estimate instead of one per triple). Each angle is first wrapped to within pi of its
    range's middle.
    """
    low, high = _limits(names)
    k = len(names) // 3
    values = np.ascontiguousarray(np.array(candidates, dtype=float).swapaxes(1, 2))
    stack = _wrap_near(values, low, high)                                 # (C, N, 3K)
    outside = (np.maximum(low - stack, 0) + np.maximum(stack - high, 0))
    n_cand, n = stack.shape[:2]
    best = np.argmin(outside.reshape(n_cand, n, k, 3).sum(-1), axis=0)    # (N, K)
    chosen = stack.reshape(n_cand, n, k, 3)[best, np.arange(n)[:, None], np.arange(k)]
    chosen = chosen.reshape(n, 3 * k)                                     # (N, 3K)
    return [chosen[:, j] for j in range(3 * k)]


@functools.cache
def _limits(names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper limits (rad) of the joints ``names``, read-only arrays."""
    low = np.array([JOINT_LIMITS[n][0] for n in names])
    high = np.array([JOINT_LIMITS[n][1] for n in names])
    low.flags.writeable = high.flags.writeable = False
    return low, high


def _negate_first(abc: tuple[np.ndarray, np.ndarray, np.ndarray]
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    return -abc[0], abc[1], abc[2]


def _root(params: np.ndarray, torso: np.ndarray
          ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Root yaw and roll and the waist angle: ``R_torso = Rz(yaw) Rx(roll) Ry(waist)``.

    The principal Z-X-Y split of the torso relative to the body's yaw frame (``|roll| <=
    pi/2``: the root stays upright), ``(N,)`` each, rad.
    """
    yaw = params[:, PARAM_INDEX["body_yaw"]]
    g, roll, waist = _zxy(np.swapaxes(rot_z(yaw), -1, -2) @ torso)
    return yaw + g, roll, waist


class _Frames(NamedTuple):
    """What the joint states and the root transform are computed from, ``(N, ...)``."""

    params: np.ndarray      # (N, 24)
    rotations: np.ndarray   # (N, 10, 3, 3) part rotations (any shape's)
    root_yaw: np.ndarray    # (N,) rad
    root_roll: np.ndarray   # (N,) rad
    waist: np.ndarray       # (N,) rad


def _frames(params: np.ndarray) -> tuple[_Frames, tuple[int, ...]]:
    """Forward kinematics and the root split of ``(..., 24)`` parameters, and their lead."""
    p = check_params(params, "params").astype(float)
    lead = p.shape[:-1]
    p = p.reshape(-1, N_PARAMS)
    rotations = forward_kinematics(p, _ANY_SHAPE).rotations
    return _Frames(p, rotations, *_root(p, rotations[:, PART_INDEX["torso"]])), lead


def joint_state_values(params: np.ndarray) -> np.ndarray:
    """JointState positions (rad) of ``(..., 24)`` parameters: ``(..., 20)``.

    In :func:`joint_names` order, angles about human_description's joint axes (module
    docstring), to be drawn under the ``body_<id>`` of :func:`body_root_transform`.
    """
    frames, lead = _frames(params)
    return _joint_values(frames).reshape(lead + (N_JOINT_STATES,))


def body_root_transform(params: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The ``world -> body_<id>`` transform of ``(..., 24)`` parameters.

    Returns ``(translation (..., 3) in m, rotation quaternion (..., 4) as x, y, z, w)``:
    origin at the pelvis (the hip midpoint), x forward and z toward the head: the body's
    yaw plus the part of the torso lean the URDF's waist cannot take (module docstring).
    """
    frames, lead = _frames(params)
    translation, quat = _root_transform(frames)
    return translation.reshape(lead + (3,)), quat.reshape(lead + (4,))


def body_state(params: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`joint_state_values` and :func:`body_root_transform` of one kinematics pass.

    Returns ``(values (..., 20) rad, translation (..., 3) m, quaternion (..., 4) x y z w)``,
    each equal to what the two functions return; the node publishes both every step.
    """
    frames, lead = _frames(params)
    translation, quat = _root_transform(frames)
    return (_joint_values(frames).reshape(lead + (N_JOINT_STATES,)),
            translation.reshape(lead + (3,)), quat.reshape(lead + (4,)))


def _root_transform(frames: _Frames) -> tuple[np.ndarray, np.ndarray]:
    """Translation ``(N, 3)`` m and quaternion ``(N, 4)`` of ``world -> body_<id>``."""
    yaw, a = frames.root_yaw, frames.root_roll
    # q = q_z(yaw) * q_x(a)
    cz, sz, cx, sx = np.cos(yaw / 2), np.sin(yaw / 2), np.cos(a / 2), np.sin(a / 2)
    quat = np.stack([cz * sx, sz * sx, sz * cx, cz * cx], axis=-1)
    translation = frames.params[:, [PARAM_INDEX[n] for n in ("root_x", "root_y", "root_z")]]
    return translation, quat


def _joint_values(frames: _Frames) -> np.ndarray:
    """The ``(N, 20)`` joint state values (rad) of :func:`joint_state_values`."""
    p, rotations = frames.params, frames.rotations
    torso = rotations[:, PART_INDEX["torso"]]
    torso_t = np.swapaxes(torso, -1, -2)
    root_t = np.swapaxes(rot_z(frames.root_yaw) @ rot_x(frames.root_roll), -1, -2)
    out = np.empty((len(p), N_JOINT_STATES))

    def put(names: tuple[str, ...], values: list[np.ndarray]) -> None:
        for name, v in zip(names, values, strict=True):
            out[:, _COLUMN[name]] = v

    out[:, _COLUMN["waist"]] = frames.waist
    hr, hy, hp = _xzy(torso_t @ rotations[:, PART_INDEX["head"]])
    put(("r_head", "y_head", "p_head"), [hr, hy, -hp])
    names: tuple[str, ...] = ()
    first: list[np.ndarray] = []   # each triple's principal solution, then its alternative
    second: list[np.ndarray] = []
    for side, s in (("left", "l"), ("right", "r")):
        mirror = _MIRROR if s == "r" else np.eye(3)
        upper_arm = rotations[:, PART_INDEX[f"{side}_upper_arm"]] @ _PART_TO_CHAIN
        a, b, c = _zxz(mirror @ torso_t @ upper_arm @ mirror)
        names += (f"{s}_y_shoulder", f"{s}_p_shoulder", f"{s}_r_shoulder")
        first += [-a, b, c]
        second += _negate_first(_alternative(a, b, c, proper=True))
        out[:, _COLUMN[f"{s}_elbow"]] = p[:, PARAM_INDEX[f"{side}_elbow_flexion"]]

        thigh = rotations[:, PART_INDEX[f"{side}_thigh"]] @ _PART_TO_CHAIN
        a, b, c = _zxy(mirror @ root_t @ thigh @ mirror)
        yaw_sign = -1.0 if s == "l" else 1.0
        alt = _alternative(a, b, c, proper=False)
        names += (f"{s}_y_hip", f"{s}_p_hip", f"{s}_r_hip")
        first += [yaw_sign * a, b, -c]
        second += [yaw_sign * alt[0], alt[1], -alt[2]]
        out[:, _COLUMN[f"{s}_knee"]] = -p[:, PARAM_INDEX[f"{side}_knee_flexion"]]
    put(names, _within_limits(names, tuple(first), tuple(second)))
    return out


#: hri_msgs/Skeleton2D's 18 keypoints (OpenPose COCO order) -> our HumanEva joint, or None
#: where the model has no such point (nose, eyes, ears: published with confidence 0).
SKELETON2D_JOINTS: tuple[str | None, ...] = (
    None, "thorax",
    "right_shoulder", "right_elbow", "right_wrist",
    "left_shoulder", "left_elbow", "left_wrist",
    "right_hip", "right_knee", "right_ankle",
    "left_hip", "left_knee", "left_ankle",
    None, None, None, None,
)
#: The keypoints the model has (rows of the output) and their joints (``JOINT_NAMES`` index).
_SKELETON2D_ROWS = np.array([k for k, n in enumerate(SKELETON2D_JOINTS) if n is not None])
_SKELETON2D_SOURCES = np.array([JOINT_INDEX[n] for n in SKELETON2D_JOINTS if n is not None])


def skeleton2d_keypoints(joints15: np.ndarray, camera: Camera) -> np.ndarray:
    """Skeleton2D keypoints ``(18, 3)``: normalised image x, y in [0, 1] and a confidence.

    ``joints15 (15, 3)`` are world joints (m, ``hppf_ros.joints.JOINT_NAMES`` order),
    projected with ``camera`` (distortion included). x, y are measured from the image's
    top-left corner in image widths and heights (pixel centres at ``(u + 0.5) / width``).
    The confidence is 1 for a joint in front of the camera and inside the image, else 0
    (its x, y then clipped into [0, 1]); the keypoints the model lacks are ``(0, 0, 0)``.
    """
    joints = np.asarray(joints15, dtype=float)
    if joints.shape != (N_JOINTS, 3):
        raise ValueError(f"joints15: expected ({N_JOINTS}, 3), got {joints.shape}")
    uv, valid = camera.project(joints)
    size = np.array([camera.width, camera.height], dtype=float)
    xy = (uv + 0.5) / size
    inside = valid & np.all((xy >= 0) & (xy <= 1), axis=-1)
    out = np.zeros((len(SKELETON2D_JOINTS), 3))
    out[_SKELETON2D_ROWS, :2] = np.clip(np.nan_to_num(xy[_SKELETON2D_SOURCES]), 0.0, 1.0)
    out[_SKELETON2D_ROWS, 2] = inside[_SKELETON2D_SOURCES]
    return out
