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

"""The mocap skeleton of a clip as the synthesiser sees it: world positions and segment frames.

Both the rendered body (``body.py``) and the synthetic Vicon markers (``markers.py``) hang
off the CMU joints and their world rotations, so the stretch of clip that one sequence uses
is cut out, centred and given its global rotations once, here.

CMU rest pose (``resources/mocap/README.md``): the body stands along +Z, faces -Y and has
its left side toward +X. A segment's anterior, left and up directions are therefore the
columns of its world rotation applied to (0, -1, 0), (1, 0, 0) and (0, 0, 1).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hppf_ros.data.clips import Clip

#: Local directions of the CMU rest pose: anterior, left, up.
ANTERIOR_LOCAL = np.array([0.0, -1.0, 0.0])
LEFT_LOCAL = np.array([1.0, 0.0, 0.0])
UP_LOCAL = np.array([0.0, 0.0, 1.0])


def global_rotations(local: np.ndarray, parents: np.ndarray) -> np.ndarray:
    """World rotations ``(T, J, 3, 3)`` from local ones: ``G[j] = G[parent] @ R[j]``."""
    local = np.asarray(local, dtype=float)
    out = np.empty_like(local)
    for j, p in enumerate(parents):
        out[:, j] = local[:, j] if p < 0 else out[:, p] @ local[:, j]
    return out


@dataclasses.dataclass(frozen=True)
class Pose:
    """A run of skeleton samples: positions ``(T, J, 3)`` in metres and world rotations."""

    names: tuple[str, ...]
    positions_m: np.ndarray   # (T, J, 3)
    rotations: np.ndarray     # (T, J, 3, 3) world rotation of each joint's segment

    @property
    def n_frames(self) -> int:
        """Number of samples."""
        return int(self.positions_m.shape[0])

    def index(self, name: str) -> int:
        """Column of joint ``name``."""
        try:
            return self.names.index(name)
        except ValueError:
            raise KeyError(f"skeleton has no joint named {name!r}") from None

    def joint(self, name: str) -> np.ndarray:
        """World positions ``(T, 3)`` of one joint, metres."""
        return self.positions_m[:, self.index(name)]

    def frame(self, name: str) -> np.ndarray:
        """World rotation ``(T, 3, 3)`` of one joint's segment."""
        return self.rotations[:, self.index(name)]

    def direction(self, name: str, local: np.ndarray) -> np.ndarray:
        """World direction ``(T, 3)`` of a local vector of joint ``name``'s segment."""
        return self.frame(name) @ np.asarray(local, dtype=float)


def clip_pose(clip: Clip, indices: np.ndarray, offset_m: np.ndarray) -> Pose:
    """The clip samples ``indices`` translated by ``offset_m`` (world metres)."""
    indices = np.asarray(indices, dtype=int)
    rot = global_rotations(clip.rotations[indices], clip.parents)
    pos = clip.positions[indices].astype(float) + np.asarray(offset_m, dtype=float)
    return Pose(names=clip.joint_names, positions_m=pos, rotations=rot)


def rest_pose(clip: Clip, n_frames: int) -> Pose:
    """The clip's skeleton in its rest pose (a T-pose), feet on the floor, at the origin.

    Vicon static trials are recorded in this kind of neutral pose; the body is centred on
    the hip midpoint horizontally and lifted so that its lowest joint touches z = 0.
    """
    n = len(clip.joint_names)
    pos = np.zeros((n, 3))
    for j, p in enumerate(clip.parents):
        if p >= 0:
            pos[j] = pos[p] + clip.offsets[j]
    names = clip.joint_names
    hips = 0.5 * (pos[names.index("LeftUpLeg")] + pos[names.index("RightUpLeg")])
    pos -= [hips[0], hips[1], pos[:, 2].min()]
    rot = np.broadcast_to(np.eye(3), (n_frames, n, 3, 3)).copy()
    return Pose(names=names, positions_m=np.broadcast_to(pos, (n_frames, n, 3)).copy(),
                rotations=rot)
