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

"""BodyShape.from_lengths: limb girths, the head crown, and persistence of both."""

import dataclasses

import numpy as np
import pytest

from hppf_ros.model.shape import CROWN_FRACTION, PART_INDEX, BodyShape, ShapeError

NOMINAL = BodyShape.default()


def mid_girth(shape: BodyShape, part: str) -> float:
    """Circumference (m) at mid-length of a round limb."""
    return float(np.pi * shape.radii[PART_INDEX[part]].sum())


@pytest.mark.parametrize("part, girth", [("left_thigh", 0.50), ("right_shin", 0.36),
                                         ("left_upper_arm", 0.30), ("right_lower_arm", 0.25)])
def test_nominal_adult_has_the_documented_girths(part, girth):
    assert mid_girth(NOMINAL, part) == pytest.approx(girth, rel=1e-9)
    r = NOMINAL.radii[PART_INDEX[part]]
    assert r[1] < r[0]   # tapering distally


def test_girth_follows_body_size_not_one_bone():
    bones = {"torso": 0.46, "head": 0.27, "left_thigh": 0.42, "right_thigh": 0.42,
             "left_shin": 0.42, "right_shin": 0.42, "left_upper_arm": 0.29,
             "right_upper_arm": 0.29, "left_lower_arm": 0.25, "right_lower_arm": 0.25}
    short_forearms = BodyShape.from_lengths(dict(bones, left_lower_arm=0.19,
                                                 right_lower_arm=0.19), 0.09,
                                            np.array([-0.01, 0.185, -0.04]))
    assert mid_girth(short_forearms, "left_lower_arm") == pytest.approx(0.25)
    bigger = BodyShape.from_lengths({k: 1.1 * v for k, v in bones.items()}, 0.099,
                                    np.array([-0.011, 0.2035, -0.044]))
    assert mid_girth(bigger, "left_thigh") == pytest.approx(1.1 * 0.50)


def test_head_frustum_stops_a_crown_below_the_head_joint():
    head = PART_INDEX["head"]
    reach = 0.27   # thorax to the HumanEva head joint of the nominal adult
    assert NOMINAL.crown_length == pytest.approx(CROWN_FRACTION * reach)
    assert NOMINAL.neck_length + NOMINAL.lengths[head] + NOMINAL.crown_length == \
        pytest.approx(reach)
    assert NOMINAL.head_top_distance == pytest.approx(reach)
    # the head's width and depth are those of the full-length head
    assert NOMINAL.radii[head, 0] == pytest.approx(0.40 * 0.75 * reach)


def test_shape_round_trip_and_files_saved_before_the_crown(tmp_path):
    path = tmp_path / "shape.npz"
    NOMINAL.save(path)
    back = BodyShape.load(path)
    assert back.crown_length == NOMINAL.crown_length
    np.testing.assert_array_equal(back.radii, NOMINAL.radii)
    old = {k: v for k, v in NOMINAL.to_dict().items() if k != "crown_length"}
    assert BodyShape.from_dict(old).crown_length == 0.0
    with pytest.raises(ShapeError, match="crown_length"):
        dataclasses.replace(NOMINAL, crown_length=-0.01)
