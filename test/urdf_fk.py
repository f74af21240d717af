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

"""Forward kinematics of a REP-155 URDF written out in the tests, independent of the package.

The URDF is walked with xml.etree and a few lines of numpy (origin xyz/rpy, then the
joint's axis-angle rotation, as robot_state_publisher does), never through
``hppf_ros.model.kinematics``: ``test_rep155_urdf`` (the URDF text and joint values) and
``test_ros_rep155`` (what the node publishes over DDS) check our joints against it.
"""

import xml.etree.ElementTree as ET

import numpy as np

# Our HumanEva joint -> the URDF link whose origin it is ("head": the top of the head sphere).
FRAME_OF = {"pelvis": "body", "thorax": "r_head", "head": "head"} | {
    f"{side}_{j}": f"{s}_{j}" for side, s in (("left", "l"), ("right", "r"))
    for j in ("shoulder", "elbow", "wrist", "hip", "knee", "ankle")}


def rot(axis, angle):
    """Rodrigues: rotations ``(N, 3, 3)`` by ``angle (N,)`` about the unit ``axis``."""
    k = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    a = np.asarray(angle, float)[:, None, None]
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * (K @ K)


def rpy(r, p, y):
    """URDF rpy: fixed-axis roll, pitch, yaw = ``Rz(y) Ry(p) Rx(r)``."""
    def one(axis, a):
        return rot(axis, [a])[0]
    return one((0, 0, 1), y) @ one((0, 1, 0), p) @ one((1, 0, 0), r)


def floats(text):
    """The numbers of a URDF attribute such as ``xyz="0 0 1"``."""
    return np.array([float(v) for v in text.split()])


class Urdf:
    """A parsed URDF: ``joints``/``links`` by name, world frames of the links."""

    def __init__(self, text):
        self.root = ET.fromstring(text)
        self.joints = {j.get("name"): j for j in self.root.findall("joint")}
        self.links = {link.get("name"): link for link in self.root.findall("link")}

    def base_link(self):
        """The one link no joint has as its child."""
        children = {j.find("child").get("link") for j in self.joints.values()}
        (base,) = set(self.links) - children
        return base

    def forward(self, positions, root_R, root_t):
        """World (R (N,3,3), t (N,3)) of every link for joint ``positions`` {name: (N,)}."""
        frames = {self.base_link(): (root_R, root_t)}
        pending = list(self.joints.values())
        while pending:
            j = pending.pop(0)
            parent = j.find("parent").get("link")
            if parent not in frames:
                pending.append(j)
                continue
            R, t = frames[parent]
            o = j.find("origin")
            R_o, t_o = rpy(*floats(o.get("rpy"))), floats(o.get("xyz"))
            R_c = R @ R_o
            t_c = t + R @ t_o
            if j.get("type") == "revolute":
                R_c = R_c @ rot(floats(j.find("axis").get("xyz")), positions[j.get("name")])
            frames[j.find("child").get("link")] = (R_c, t_c)
        return frames

    def head_top(self, frames, body_id):
        """Top of the head link's first sphere (its visual origin + radius along z)."""
        visual = self.links[f"head_{body_id}"].find("visual")
        radius = float(visual.find("geometry/sphere").get("radius"))
        centre = floats(visual.find("origin").get("xyz"))
        R, t = frames[f"head_{body_id}"]
        return t + R @ (centre + [0, 0, radius])

    def joints15(self, positions, root_R, root_t, body_id, joint_names):
        """Our joints ``(N, len(joint_names), 3)`` as this URDF draws them.

        ``positions`` {joint name: (N,) rad}, ``root_R (N, 3, 3)`` / ``root_t (N, 3)`` the
        ``world -> body_<id>`` transform; each HumanEva joint is the origin of the link
        ``FRAME_OF`` names, the head the top of the head sphere.
        """
        frames = self.forward(positions, root_R, root_t)
        out = np.empty((len(root_t), len(joint_names), 3))
        for k, joint in enumerate(joint_names):
            out[:, k] = (self.head_top(frames, body_id) if joint == "head"
                         else frames[f"{FRAME_OF[joint]}_{body_id}"][1])
        return out


def quat_to_matrix(q):
    """Rotation matrices ``(..., 3, 3)`` of unit quaternions ``(..., 4)`` (x, y, z, w)."""
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)
