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

"""REP-155 (ROS4HRI) joint names for the 24 body parameters: the one mapping everyone uses.

``hppf track`` (result bags) and the tracker node both publish an estimate as
``sensor_msgs/JointState`` on ``/humans/bodies/<id>/joint_states`` with the names below,
so the mapping lives here, in the ROS-free core (no message types: callers build the
message from :func:`joint_state_values`).

Mapping onto the human_description revolute joints (ros-conventions.md 1.1, 1.6), each
name suffixed ``_<body_id>``:

* ``waist`` <- ``spine_tilt``; ``p_head`` (pitch) <- ``neck_flexion``; ``r_head`` (roll)
  <- ``neck_lateral`` (the model has no head yaw, so ``y_head`` is not published);
* ``<s>_p_shoulder`` <- shoulder flexion, ``<s>_r_shoulder`` <- abduction,
  ``<s>_y_shoulder`` <- twist, ``<s>_elbow`` <- elbow flexion; hips and knees likewise
  (``<s>_p_hip``, ``<s>_r_hip``, ``<s>_y_hip``, ``<s>_knee``), ``s`` = ``l`` / ``r``;
* degrees of freedom with no human_description counterpart keep their parameter name
  (ros-conventions.md 1.6): ``spine_azimuth`` (rad), ``body_yaw`` (rad) and ``root_x``,
  ``root_y``, ``root_z`` (m, world frame: the body root's position, which REP-155 carries
  over TF).

Values are in this package's conventions (:mod:`hppf_ros.model.kinematics`: radians,
zero = limbs hanging straight), not re-signed to the URDF's axes.
"""

from __future__ import annotations

import numpy as np

from hppf_ros.model.params import N_PARAMS, PARAM_INDEX, check_params

_SIDES = (("left", "l"), ("right", "r"))

#: (REP-155 base name, parameter name), in the order hri_fullbody publishes, then extras.
JOINT_MAP: tuple[tuple[str, str], ...] = (
    ("waist", "spine_tilt"),
    ("r_head", "neck_lateral"),
    ("p_head", "neck_flexion"),
    *[item for side, s in _SIDES for item in (
        (f"{s}_y_shoulder", f"{side}_shoulder_twist"),
        (f"{s}_p_shoulder", f"{side}_shoulder_flexion"),
        (f"{s}_r_shoulder", f"{side}_shoulder_abduction"),
        (f"{s}_elbow", f"{side}_elbow_flexion"))],
    *[item for side, s in _SIDES for item in (
        (f"{s}_y_hip", f"{side}_hip_twist"),
        (f"{s}_p_hip", f"{side}_hip_flexion"),
        (f"{s}_r_hip", f"{side}_hip_abduction"),
        (f"{s}_knee", f"{side}_knee_flexion"))],
    ("spine_azimuth", "spine_azimuth"),
    ("body_yaw", "body_yaw"),
    ("root_x", "root_x"),
    ("root_y", "root_y"),
    ("root_z", "root_z"),
)
assert sorted(p for _, p in JOINT_MAP) == sorted(PARAM_INDEX) and len(JOINT_MAP) == N_PARAMS
_COLUMNS = np.array([PARAM_INDEX[p] for _, p in JOINT_MAP])


def joint_names(body_id: str) -> list[str]:
    """JointState names for body ``body_id`` (``<name>_<body_id>``, :data:`JOINT_MAP` order)."""
    if not body_id or any(c in body_id for c in " /"):
        raise ValueError(f"body_id: expected a non-empty token without '/' or spaces, "
                         f"got {body_id!r}")
    return [f"{name}_{body_id}" for name, _ in JOINT_MAP]


def joint_state_values(params: np.ndarray) -> np.ndarray:
    """JointState positions ``(24,)`` of parameters ``(24,)``, in :func:`joint_names` order."""
    p = check_params(params, "params")
    if p.shape != (N_PARAMS,):
        raise ValueError(f"params: expected ({N_PARAMS},), got {p.shape}")
    return p[_COLUMNS].astype(float)


def params_from_joint_state(names: list[str], positions: np.ndarray, body_id: str) -> np.ndarray:
    """Inverse of :func:`joint_state_values`; the names must be exactly ours, any order."""
    expected = joint_names(body_id)
    if sorted(names) != sorted(expected):
        raise ValueError(f"joint_states: names {names} are not the {len(expected)} REP-155 "
                         f"names of body {body_id!r}")
    index = {n: i for i, n in enumerate(names)}
    out = np.empty(N_PARAMS)
    out[_COLUMNS] = [positions[index[n]] for n in expected]
    return out


def joint_states_topic(body_id: str) -> str:
    """``/humans/bodies/<body_id>/joint_states``."""
    joint_names(body_id)
    return f"/humans/bodies/{body_id}/joint_states"
