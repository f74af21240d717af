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

"""Markers -> body_pose conversion against the analytic oracles of humaneva.md 7.6 (4-6)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from humaneva_pig import pig_markers
from humaneva_tree import MP_VALUES, example_centres, example_markers

from hppf_ros.data.humaneva.body_pose import (
    BodyPoseConverter,
    limb_parameters,
    quat_from_matrix,
    quat_to_matrix,
    slerp,
    y_rotation,
)
from hppf_ros.data.humaneva.mocap import MocapTrial
from hppf_ros.joints import BODY_POSE_INDEX

EXAMPLE_MP = dict(MP_VALUES, LShoulderOffset=0, RShoulderOffset=0)

# humaneva.md 3.8 worked example at p = 1.5 (recomputed values listed there, mm).
EXPECTED = {
    "torsoDistal": (-47.5, 0, 950),
    "torsoProximal": (-137.1731, 0, 1391.9941),
    "upperLLegProximal": (-57.5, 85, 880),
    "upperLLegDistal": (-47.5, 90, 480),
    "lowerLLegProximal": (-47.5, 90, 480),
    "lowerLLegDistal": (-57.5, 95, 80),
    "upperLArmProximal": (-7.5, 180, 1420),
    "upperLArmDistal": (-17.5, 200, 1120),
    "lowerLArmProximal": (-17.5, 200, 1120),
    "lowerLArmDistal": (52.5, 210, 880),
    "headProximal": (32.5, 0, 1400),
    "headDistal": (32.5, 0, 1716.103),
}


def trial(markers: np.ndarray, labels: list[str]) -> MocapTrial:
    return MocapTrial(Path("memory.mat"), markers, tuple(labels), 120.0)


def converter(markers, labels, mp=EXAMPLE_MP, mode="toolbox", static=None) -> BodyPoseConverter:
    t = trial(markers, labels)
    return BodyPoseConverter(t, limb_parameters(static or t, mp), slerp_mode=mode)


def test_worked_example_reproduces_listed_points():
    conv = converter(*example_markers())
    assert conv.params[0, 0] == pytest.approx(183.0, abs=1e-9)  # P11 from LSHO/RSHO
    pts, valid = conv.convert(1.5)
    assert valid
    for name, xyz in EXPECTED.items():
        np.testing.assert_allclose(pts[BODY_POSE_INDEX[name]], xyz, atol=1e-4, err_msg=name)
    # right side mirrors the left one
    for side in ("Arm", "Leg"):
        for part in ("upper", "lower"):
            for end in ("Proximal", "Distal"):
                left = pts[BODY_POSE_INDEX[f"{part}L{side}{end}"]]
                right = pts[BODY_POSE_INDEX[f"{part}R{side}{end}"]]
                np.testing.assert_allclose(right, left * [1, -1, 1], atol=1e-9)
    assert conv.layout.order_problems == ()


def test_label_order_oalp_is_flagged_and_gives_the_documented_wrong_torso(caplog):
    conv = converter(*example_markers(order="ALP"))
    assert len(conv.layout.order_problems) == 13 + 2  # every quartet plus both femur checks
    assert "not in the order O, P, A, L" in caplog.text
    pts, _ = conv.convert(1.5)
    np.testing.assert_allclose(pts[BODY_POSE_INDEX["torsoProximal"]], (444.5, -139.7, 950),
                               atol=0.05)
    # thighs point ~400 mm backwards instead of down to the knee
    knee = pts[BODY_POSE_INDEX["upperLLegDistal"]]
    assert knee[0] < -400 and abs(knee[2] - 880) < 20


def test_shoulder_offset_zero_keeps_elbow_at_lhuo():
    markers, labels = example_markers()
    conv = converter(markers, labels)
    for p in (1.0, 1.5):
        pts, _ = conv.convert(p)
        lhuo = (1 - (p - 1)) * markers[0, labels.index("LHUO")] + (p - 1) * markers[
            1, labels.index("LHUO")]
        np.testing.assert_allclose(pts[BODY_POSE_INDEX["upperLArmDistal"]], lhuo, atol=1e-9)
        np.testing.assert_allclose(pts[BODY_POSE_INDEX["lowerLArmProximal"]], lhuo, atol=1e-9)


def test_shoulder_offset_tilts_upper_arm_but_keeps_its_length():
    markers, labels = example_markers()
    conv = converter(markers, labels, mp=dict(EXAMPLE_MP, LShoulderOffset=45))
    pts, _ = conv.convert(1.0)
    sh = pts[BODY_POSE_INDEX["upperLArmProximal"]]
    el = pts[BODY_POSE_INDEX["upperLArmDistal"]]
    true_el = markers[0, labels.index("LHUO")]
    l11 = np.linalg.norm(markers[0, labels.index("LCLO")] - true_el)
    assert np.linalg.norm(el - sh) == pytest.approx(l11, abs=1e-9)
    tilt = math.acos(np.dot(el - sh, true_el - sh) / l11**2)
    assert tilt == pytest.approx(math.atan2(45 / 2, l11), abs=1e-9)
    # the forearm keeps its offset from the moved upper-arm end and is tilted back
    assert np.linalg.norm(pts[BODY_POSE_INDEX["lowerLArmProximal"]] - true_el) == pytest.approx(
        np.linalg.norm(el - true_el), abs=1e-9)


def test_p11_zero_puts_neck_straight_above_pelvis():
    centres = example_centres()
    m, labels = pig_markers(centres, np.array([1.0, 0, 0]))
    m = np.repeat(m, 2, axis=0)
    m[:, labels.index("LSHO")] = centres["LCLO"] + (0, -173, 40)   # 14 mm apart:
    m[:, labels.index("RSHO")] = centres["LCLO"] + (0, -187, 40)   # P11 = 14/2 - 7 = 0
    conv = converter(m, labels)
    assert conv.params[0, 0] == 0.0
    pts, valid = conv.convert(1.0)
    assert valid and np.all(np.isfinite(pts))
    l1 = np.linalg.norm(centres["TRXO"] - centres["PELO"])
    np.testing.assert_allclose(pts[BODY_POSE_INDEX["torsoProximal"]],
                               pts[BODY_POSE_INDEX["torsoDistal"]] + (0, 0, l1), atol=1e-9)


def test_zeroed_validity_marker_invalidates_exactly_the_frames_touching_its_row():
    markers, labels = example_markers()
    rows = np.repeat(markers[:1], 12, axis=0) + np.arange(12)[:, None, None] * [3.0, 0, 0]
    r = 7
    rows[r - 1, labels.index("LTOE")] = 0.0
    conv = converter(rows, labels)
    positions = [1 + 0.75 * k for k in range(14)] + [2 * f - 1 for f in range(1, 7)]
    for p in positions:
        pts, valid = conv.convert(p)
        touches = r in (math.floor(p), math.ceil(p))
        assert valid == (not touches), p
        assert np.all(np.isfinite(pts))  # pose still computed, only flagged invalid


def test_sum_zero_marker_counts_as_lost_and_out_of_range_has_no_pose():
    markers, labels = example_markers()
    rows = markers.copy()
    rows[1, labels.index("RFIN")] = (10.0, -4.0, -6.0)  # x + y + z == 0
    conv = converter(rows, labels)
    assert conv.convert(1.0)[1] is True  # validity reads rows floor(p) = ceil(p) = 1 only
    assert conv.convert(1.5)[1] is False
    pts, valid = conv.convert(2.0)  # Xform needs row floor(p) + 1 = 3: past the end
    assert not valid and np.all(np.isnan(pts))
    pts, valid = conv.convert(2.5)  # ceil(p) > n_rows
    assert not valid and np.all(np.isnan(pts))


def test_non_orthogonal_axes_invalidate_the_frame():
    markers, labels = example_markers()
    rows = markers.copy()
    rows[0, labels.index("PELA")] += (0, 0, 20.0)  # x axis tilted towards z: dot > 1e-4
    conv = converter(rows, labels)
    pts, valid = conv.convert(1.0)
    assert not valid and np.all(np.isnan(pts))


def _yawed(deg: float) -> np.ndarray:
    a = math.radians(deg)
    m, _ = pig_markers(example_centres(), np.array([math.cos(a), math.sin(a), 0]))
    return m


@pytest.mark.parametrize(("mode", "expected_yaw"), [("toolbox", 180.0), ("shortest", 0.0)])
def test_slerp_quirk_between_plus_and_minus_two_degrees(mode, expected_yaw):
    _, labels = pig_markers(example_centres(), np.array([1.0, 0, 0]))
    rows = np.concatenate([_yawed(2.0), _yawed(-2.0)])
    conv = converter(rows, labels, mode=mode)
    g = conv.xform("PELO", "PELO", 1.5)
    x_axis = g[:3, 0]
    yaw = math.degrees(math.atan2(x_axis[1], x_axis[0]))
    assert abs(abs(yaw) - expected_yaw) < 1e-6
    assert 1.5 in conv.slerp_disagreements
    # the pelvis joint, 50 mm behind PELO, lands in front of it in toolbox mode
    pts, _ = conv.convert(1.5)
    pelo = 0.5 * (rows[0, labels.index("PELO")] + rows[1, labels.index("PELO")])
    dx = pts[BODY_POSE_INDEX["torsoDistal"]][0] - pelo[0]
    assert dx == pytest.approx(50.0 if mode == "toolbox" else -50.0, abs=1e-6)
    # at alpha = 0 both modes return row floor(p) and nothing is flagged
    conv0 = converter(rows, labels, mode=mode)
    assert conv0.xform("PELO", "PELO", 1.0)[:3, 0] == pytest.approx(
        [math.cos(math.radians(2)), math.sin(math.radians(2)), 0], abs=1e-12)
    assert conv0.slerp_disagreements == set()


def test_quaternion_round_trip_and_rotation_helper_sign():
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        back = quat_from_matrix(quat_to_matrix(q))
        assert np.allclose(back, q) or np.allclose(back, -q)
    q0 = quat_from_matrix(np.eye(3))
    assert np.allclose(slerp(q0, q0, 0.3), [1, 0, 0, 0])
    # yRotation(theta) is the right-handed rotation by -theta: it sends z towards -x
    assert np.allclose(y_rotation(math.pi / 2) @ [0, 0, 1, 1], [-1, 0, 0, 1])
