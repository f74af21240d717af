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

"""The HumanEva joint sets that every layer exchanges: 20 ``body_pose`` points and 15 joints.

HumanEva's toolbox works on 20 named points (proximal/distal end of each limb); evaluation
and the tracker's output use 15 virtual joints. The order here is the one of
humaneva.md section 3.10 (VideoPose3D's 15-joint skeleton) and is the order of every
``(..., 15, 3)`` array and of ``/ground_truth/joints`` and ``~/joints`` PoseArrays.
"""

from __future__ import annotations

import numpy as np

#: The 15 HumanEva joints, in array order.
JOINT_NAMES: tuple[str, ...] = (
    "pelvis", "thorax",
    "left_shoulder", "left_elbow", "left_wrist",
    "right_shoulder", "right_elbow", "right_wrist",
    "left_hip", "left_knee", "left_ankle",
    "right_hip", "right_knee", "right_ankle",
    "head",
)
JOINT_INDEX: dict[str, int] = {name: i for i, name in enumerate(JOINT_NAMES)}
N_JOINTS = len(JOINT_NAMES)

#: Parent of each joint in the 15-joint tree (-1 for the pelvis), for drawing bones.
JOINT_PARENTS: tuple[int, ...] = (-1, 0, 1, 2, 3, 1, 5, 6, 0, 8, 9, 0, 11, 12, 1)
#: Bones as (parent, child) index pairs.
BONES: tuple[tuple[int, int], ...] = tuple(
    (p, c) for c, p in enumerate(JOINT_PARENTS) if p >= 0
)
LEFT_JOINTS: tuple[int, ...] = (2, 3, 4, 8, 9, 10)
RIGHT_JOINTS: tuple[int, ...] = (5, 6, 7, 11, 12, 13)

#: Joint groups used in reports (error per joint group).
JOINT_GROUPS: dict[str, tuple[int, ...]] = {
    "torso": (0, 1, 14),
    "arms": (2, 3, 4, 5, 6, 7),
    "legs": (8, 9, 10, 11, 12, 13),
}

#: The 20 ``body_pose`` points of the HumanEva toolbox, in ``project2d`` column order.
BODY_POSE_NAMES: tuple[str, ...] = (
    "torsoProximal", "torsoDistal",
    "upperLArmProximal", "upperLArmDistal", "lowerLArmProximal", "lowerLArmDistal",
    "upperRArmProximal", "upperRArmDistal", "lowerRArmProximal", "lowerRArmDistal",
    "upperLLegProximal", "upperLLegDistal", "lowerLLegProximal", "lowerLLegDistal",
    "upperRLegProximal", "upperRLegDistal", "lowerRLegProximal", "lowerRLegDistal",
    "headProximal", "headDistal",
)
BODY_POSE_INDEX: dict[str, int] = {name: i for i, name in enumerate(BODY_POSE_NAMES)}
N_BODY_POSE = len(BODY_POSE_NAMES)

# Each of the 15 joints is the mean of these body_pose points (humaneva.md 3.10).
_JOINT_SOURCES: tuple[tuple[str, ...], ...] = (
    ("torsoDistal",),
    ("torsoProximal", "headProximal"),
    ("upperLArmProximal",),
    ("upperLArmDistal", "lowerLArmProximal"),
    ("lowerLArmDistal",),
    ("upperRArmProximal",),
    ("upperRArmDistal", "lowerRArmProximal"),
    ("lowerRArmDistal",),
    ("upperLLegProximal",),
    ("upperLLegDistal", "lowerLLegProximal"),
    ("lowerLLegDistal",),
    ("upperRLegProximal",),
    ("upperRLegDistal", "lowerRLegProximal"),
    ("lowerRLegDistal",),
    ("headDistal",),
)


def _averaging_matrix() -> np.ndarray:
    m = np.zeros((N_JOINTS, N_BODY_POSE))
    for j, sources in enumerate(_JOINT_SOURCES):
        for name in sources:
            m[j, BODY_POSE_INDEX[name]] = 1.0 / len(sources)
    return m


#: ``joints15 = BODY_POSE_TO_JOINTS @ body_pose20`` (positions averaged, not errors).
BODY_POSE_TO_JOINTS: np.ndarray = _averaging_matrix()
BODY_POSE_TO_JOINTS.setflags(write=False)


def body_pose_to_joints(points20: np.ndarray) -> np.ndarray:
    """Convert ``(..., 20, D)`` body_pose points to ``(..., 15, D)`` joints (any unit)."""
    points20 = np.asarray(points20, dtype=float)
    if points20.shape[-2] != N_BODY_POSE:
        raise ValueError(f"expected (..., 20, D) body_pose points, got shape {points20.shape}")
    return np.einsum("jk,...kd->...jd", BODY_POSE_TO_JOINTS, points20)


def joints_to_body_pose(joints15: np.ndarray) -> np.ndarray:
    """Expand ``(..., 15, D)`` joints of a tree model to the 20 body_pose points.

    A tree-structured model has ``upper...Distal == lower...Proximal`` (humaneva.md 3.4) and
    its neck base is the thorax joint, so both copies get the shared joint.
    """
    joints15 = np.asarray(joints15, dtype=float)
    if joints15.shape[-2] != N_JOINTS:
        raise ValueError(f"expected (..., 15, D) joints, got shape {joints15.shape}")
    out = np.empty(joints15.shape[:-2] + (N_BODY_POSE, joints15.shape[-1]))
    for j, sources in enumerate(_JOINT_SOURCES):
        for name in sources:
            out[..., BODY_POSE_INDEX[name], :] = joints15[..., j, :]
    return out
