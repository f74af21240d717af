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

"""The per-body URDF REP-155 consumers read: human_description's model, our subject's sizes.

libhri and hri_rviz read ``/humans/bodies/<id>/urdf`` and robot_state_publisher turns
``/humans/bodies/<id>/joint_states`` (:func:`hppf_ros.rep155.joint_state_values`) into
frames with it. We cannot run xacro on human_description's template here (no ROS install),
so :func:`body_urdf` writes the expansion of ros4hri human_description
``urdf/human-tpl.xacro`` (ROS 2 branch) itself: the same links, joints, joint types, axes,
origin formulas, limits and visuals, every name suffixed ``_<id>``, with the template's
dimensions taken from the tracked subject's :class:`BodyShape` instead of its
``height / 7.5`` proportions (:func:`urdf_dimensions`):

* ``neck_shoulder_length`` = the shoulders' lateral offset; ``waist_length`` = the hip
  width; ``upperarm_length``, ``forearm_length``, ``tight_length``, ``tibia_length`` = our
  bone lengths, per side (the template uses one value for both sides; a fitted subject's
  sides differ by millimetres and the per-side value keeps the joints exact);
* ``torso_height`` = pelvis to the shoulder line along the torso axis (our torso plus
  the shoulders' height above the HumanEva thorax);
* ``shoulder_forward`` (the one dimension the template does not have: it puts the
  shoulders on the torso axis, x = 0 in the ``s_y_shoulder`` origins) = our shoulders'
  fore-aft offset from the torso axis, -3 to +2 cm on the fitted CMU subjects. At 0 every
  arm joint would be drawn that far off ours; with it the URDF's shoulders are ours;
* ``neck_length`` = minus the shoulders' height above the thorax (usually negative): the
  template's head pivot (``r_head``) is then our thorax, where our head turns;
* ``head_radius`` = half the thorax-to-head-joint distance, so that the top of the
  template's head sphere is the HumanEva ``head`` joint.

Our 15 HumanEva joints are the origins of ``body`` (pelvis), ``r_head`` (thorax),
``s_shoulder``, ``s_elbow``, ``s_wrist``, ``s_hip``, ``s_knee``, ``s_ankle`` and the top of
the ``head`` link's sphere (``docs/rep155.md`` has the measured agreement).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET

from hppf_ros.model.shape import PART_INDEX, BodyShape
from hppf_ros.rep155 import JOINT_LIMITS, check_body_id

#: The template's constants: limb radius (m) and joint effort / velocity limits.
LIMB_RADIUS_M = 0.03
_EFFORT, _VELOCITY = "1000", "0.5"
_MATERIALS = {"yellow-skin": "1 0.7 0 1", "yellow-skin-dark": "0.9 0.6 0 1",
              "black": "0 0 0 1"}
_SIDES = (("l", "left", 1), ("r", "right", -1))


def urdf_dimensions(shape: BodyShape) -> dict[str, float]:
    """The template's dimensions (m) for ``shape`` (module docstring); limbs per side.

    Keys: ``head_radius``, ``neck_length``, ``neck_shoulder_length``, ``shoulder_forward``,
    ``torso_height``, ``waist_length`` and ``<s>_upperarm_length``, ``<s>_forearm_length``,
    ``<s>_tight_length``, ``<s>_tibia_length`` for ``s`` in ``l``, ``r``.
    """
    shoulder_up = float(shape.shoulder_offset[2])
    dims = {
        "head_radius": shape.head_top_distance / 2,
        "neck_length": -shoulder_up,
        "neck_shoulder_length": abs(float(shape.shoulder_offset[1])),
        "shoulder_forward": float(shape.shoulder_offset[0]),
        "torso_height": float(shape.lengths[PART_INDEX["torso"]]) + shoulder_up,
        "waist_length": 2 * shape.hip_half_width,
    }
    for s, side, _ in _SIDES:
        for key, part in (("upperarm", "upper_arm"), ("forearm", "lower_arm"),
                          ("tight", "thigh"), ("tibia", "shin")):
            dims[f"{s}_{key}_length"] = float(shape.lengths[PART_INDEX[f"{side}_{part}"]])
    return dims


def _num(x: float) -> str:
    return repr(round(float(x), 9) + 0.0)


def _vec(*xs: float) -> str:
    return " ".join(_num(x) for x in xs)


class _Builder:
    """Appends the template's elements to a ``<robot>``, names suffixed ``_<id>``."""

    def __init__(self, body_id: str) -> None:
        self.id = body_id
        self.robot = ET.Element("robot", name="human")
        for name, rgba in _MATERIALS.items():
            ET.SubElement(ET.SubElement(self.robot, "material", name=name), "color", rgba=rgba)

    def name(self, base: str) -> str:
        return f"{base}_{self.id}"

    def link(self, base: str, visuals: tuple[tuple[str, dict[str, str], str, tuple[
            float, ...], tuple[float, ...]], ...] = ()) -> None:
        """A link; each visual is (geometry, its attributes, material, rpy, xyz)."""
        link = ET.SubElement(self.robot, "link", name=self.name(base))
        for geometry, attrs, material, rpy, xyz in visuals:
            visual = ET.SubElement(link, "visual")
            ET.SubElement(ET.SubElement(visual, "geometry"), geometry, attrs)
            ET.SubElement(visual, "material", name=material)
            ET.SubElement(visual, "origin", rpy=_vec(*rpy), xyz=_vec(*xyz))

    def joint(self, base: str, parent: str, child: str, xyz: tuple[float, float, float],
              axis: tuple[float, float, float] | None = None) -> None:
        """A fixed joint, or a revolute one (``axis`` given, limits from JOINT_LIMITS)."""
        joint = ET.SubElement(self.robot, "joint", name=self.name(base),
                              type="fixed" if axis is None else "revolute")
        if axis is not None:
            lower, upper = JOINT_LIMITS[base]
            ET.SubElement(joint, "axis", xyz=_vec(*axis))
            ET.SubElement(joint, "limit", effort=_EFFORT, lower=_num(lower),
                          upper=_num(upper), velocity=_VELOCITY)
        ET.SubElement(joint, "parent", link=self.name(parent))
        ET.SubElement(joint, "child", link=self.name(child))
        ET.SubElement(joint, "origin", rpy="0 0 0", xyz=_vec(*xyz))

    def limb_segment(self, link: str, length: float, parent: str, origin_z: float,
                     joint: str, axis: tuple[float, float, float]) -> None:
        """The template's ``limb_segment`` macro: a bone link and its revolute joint."""
        r = {"radius": _num(LIMB_RADIUS_M)}
        self.link(link, (("cylinder", {"length": _num(length), **r}, "yellow-skin",
                          (0, 0, 0), (0, 0, -length / 2)),
                         ("sphere", r, "yellow-skin", (0, 0, 0), (0, 0, -length))))
        self.joint(joint, parent, link, (0, 0, origin_z), axis)


def body_urdf(shape: BodyShape, body_id: str) -> str:
    """human_description's URDF for body ``body_id``, sized from ``shape`` (an XML string).

    The root link is ``body_<id>`` (REP-155's body frame: the transform of
    :func:`hppf_ros.rep155.body_root_transform` places it).
    """
    check_body_id(body_id)
    d = urdf_dimensions(shape)
    b = _Builder(body_id)
    r = {"radius": _num(LIMB_RADIUS_M)}
    torso, nsl, waist = d["torso_height"], d["neck_shoulder_length"], d["waist_length"]
    hr = d["head_radius"]

    b.link("body")
    b.link("waist")
    b.link("torso", (
        ("cylinder", {"length": _num(3 * torso / 4), **r}, "yellow-skin", (0, 0, 0),
         (0, 0, -3 * torso / 8)),
        ("cylinder", {"length": _num(2 * nsl), **r}, "yellow-skin", (math.pi / 2, 0, 0),
         (0, 0, 0)),
        ("cylinder", {"length": _num(waist / 1.41), **r}, "yellow-skin", (-math.pi / 4, 0, 0),
         (0, -waist / 4, -7 * torso / 8)),
        ("cylinder", {"length": _num(waist / 1.41), **r}, "yellow-skin", (math.pi / 4, 0, 0),
         (0, waist / 4, -7 * torso / 8)),
        ("sphere", r, "yellow-skin", (0, 0, 0), (0, 0, -3 * torso / 4))))
    b.joint("torso", "waist", "torso", (0, 0, torso))
    b.joint("waist", "body", "waist", (0, 0, 0), (0, 1, 0))

    for name in ("r_head", "y_head", "p_head"):
        b.link(name)
    eye = {"radius": _num(hr / 5)}
    b.link("head", (
        ("sphere", {"radius": _num(hr)}, "yellow-skin", (0, 0, 0), (-hr / 2, 0, 0)),
        ("sphere", eye, "black", (0, 0, 0), (hr * 0.9 - hr / 2, 2 * hr / 5, 0)),
        ("sphere", eye, "black", (0, 0, 0), (hr * 0.9 - hr / 2, -2 * hr / 5, 0))))
    b.joint("r_head", "torso", "r_head", (0, 0, d["neck_length"]), (1, 0, 0))
    b.joint("y_head", "r_head", "y_head", (0, 0, 0), (0, 0, 1))
    b.joint("p_head", "y_head", "p_head", (0, 0, 0), (0, -1, 0))
    b.joint("head", "p_head", "head", (hr / 2, 0, hr))

    dark = (("sphere", r, "yellow-skin-dark", (0, 0, 0), (0, 0, 0)),)
    for s, _, reflect in _SIDES:
        upper, fore = d[f"{s}_upperarm_length"], d[f"{s}_forearm_length"]
        b.link(f"{s}_y_shoulder", dark)
        b.joint(f"{s}_y_shoulder", "torso", f"{s}_y_shoulder",
                (d["shoulder_forward"], reflect * nsl, 0), (0, 0, -reflect))
        b.link(f"{s}_p_shoulder")
        b.joint(f"{s}_p_shoulder", f"{s}_y_shoulder", f"{s}_p_shoulder", (0, 0, 0),
                (reflect, 0, 0))
        b.limb_segment(f"{s}_shoulder", upper, f"{s}_p_shoulder", 0.0, f"{s}_r_shoulder",
                       (0, 0, reflect))
        b.limb_segment(f"{s}_elbow", fore, f"{s}_shoulder", -upper, f"{s}_elbow",
                       (0, -1, 0))
        b.link(f"{s}_wrist")
        b.joint(f"{s}_wrist", f"{s}_elbow", f"{s}_wrist", (0, 0, -fore))
    for s, _, reflect in _SIDES:
        thigh, tibia = d[f"{s}_tight_length"], d[f"{s}_tibia_length"]
        b.link(f"{s}_y_hip", dark)
        b.joint(f"{s}_y_hip", "body", f"{s}_y_hip", (0, reflect * waist / 2, 0), (0, 0, -1))
        b.link(f"{s}_p_hip")
        b.joint(f"{s}_p_hip", f"{s}_y_hip", f"{s}_p_hip", (0, 0, 0), (reflect, 0, 0))
        b.limb_segment(f"{s}_hip", thigh, f"{s}_p_hip", 0.0, f"{s}_r_hip", (0, -1, 0))
        b.limb_segment(f"{s}_knee", tibia, f"{s}_hip", -thigh, f"{s}_knee", (0, -1, 0))
        b.link(f"{s}_ankle")
        b.joint(f"{s}_ankle", f"{s}_knee", f"{s}_ankle", (0, 0, -tibia))

    ET.indent(b.robot)
    return '<?xml version="1.0"?>\n' + ET.tostring(b.robot, encoding="unicode") + "\n"
