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

import math

import numpy as np
import pytest

from hppf_ros.model import params as P  # noqa: N812


def test_table_layout_matches_the_paper():
    assert P.N_PARAMS == 24
    assert P.PARAM_NAMES[:8] == ("root_x", "root_y", "root_z", "body_yaw", "spine_tilt",
                                 "spine_azimuth", "neck_flexion", "neck_lateral")
    assert P.PARAM_NAMES[8:12] == ("left_shoulder_flexion", "left_shoulder_abduction",
                                   "left_shoulder_twist", "left_elbow_flexion")
    assert P.PARAM_NAMES[20:] == ("right_hip_flexion", "right_hip_abduction",
                                  "right_hip_twist", "right_knee_flexion")
    assert list(P.METRE_INDEX) == [0, 1, 2]
    assert np.all(P.LOW < P.HIGH)


def test_levels_and_partitions():
    assert list(P.LEVEL_INDEX[1]) == list(range(6))
    assert list(P.LEVEL_INDEX[2]) == list(range(6, 16))
    assert list(P.LEVEL_INDEX[3]) == list(range(16, 24))
    assert P.LEVEL_PARTITIONS == {1: ("torso",), 2: ("left_arm", "right_arm", "head"),
                                  3: ("left_leg", "right_leg")}
    cover = np.concatenate([P.PARTITION_INDEX[x] for x in P.PARTITIONS])
    assert sorted(cover) == list(range(24))
    assert list(P.PARTITION_INDEX["right_arm"]) == [12, 13, 14, 15]


def test_fourteen_bfvs():
    assert len(P.BFVS) == 14
    sizes = {name: len(idx) for name, idx in P.BFV_INDEX.items()}
    assert sizes["whole_body"] == 18
    assert all(sizes[n] == 4 for n in ("left_arm", "right_arm", "left_leg", "right_leg"))
    assert sizes["head"] == 2
    segments = [n for n in P.BFVS if n.endswith(("upper_arm", "lower_arm", "thigh", "shin"))]
    assert len(segments) == 8 and all(sizes[n] == 2 for n in segments)
    assert list(P.BFV_INDEX["left_thigh"]) == list(P.index_of("left_hip_flexion",
                                                              "left_hip_abduction"))
    assert list(P.BFV_INDEX["left_shin"]) == list(P.index_of("left_hip_twist",
                                                             "left_knee_flexion"))
    # segment BFVs of one limb partition the limb BFV
    assert sorted(np.r_[P.BFV_INDEX["right_upper_arm"], P.BFV_INDEX["right_lower_arm"]]) == \
        list(P.BFV_INDEX["right_arm"])
    with pytest.raises(KeyError, match="unknown body parameter 'elbow'"):
        P.index_of("elbow")


def test_prior_is_one_inside_and_decays_outside():
    mid = (P.LOW + P.HIGH) / 2
    x = np.tile(mid, (4, 1))
    i = P.PARAM_INDEX["left_knee_flexion"]
    x[1, i] = P.HIGH[i] + 0.1          # 0.1 rad outside
    x[2, i] = P.HIGH[i] + 0.3
    x[3, P.PARAM_INDEX["root_z"]] = P.LOW[2] - 0.05   # 5 cm below
    pr = P.prior(x)
    assert pr[0] == 1.0
    assert pr[1] == pytest.approx(math.exp(-1.0))
    assert pr[2] == pytest.approx(math.exp(-3.0))
    assert pr[3] == pytest.approx(math.exp(-1.0))
    # per partition: the knee only matters for the left leg
    assert P.partition_prior(x, "left_leg")[1] == pytest.approx(math.exp(-1.0))
    assert P.partition_prior(x, "right_leg")[1] == 1.0
    assert P.partition_prior(x.astype(np.float32), "torso").dtype == np.float32


def test_yaw_is_circular_in_the_prior():
    x = np.tile((P.LOW + P.HIGH) / 2, (3, 1))
    x[:, 3] = [7.0, -20.0, 3 * math.pi]
    assert np.all(P.prior(x) == 1.0)
    w = P.wrap_angles(x)[:, 3]
    assert np.all((w >= -math.pi) & (w < math.pi))
    assert w[0] == pytest.approx(7.0 - 2 * math.pi)


def test_bad_shape_is_rejected():
    with pytest.raises(ValueError, match=r"expected shape \(\.\.\., 24\)"):
        P.prior(np.zeros((3, 23)))
