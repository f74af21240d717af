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

"""Mocap .mat and .mp files: writer structure, reader tolerance, label matching, errors."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import scipy.io
from humaneva_tree import MP_VALUES, example_markers, with_distractors

from hppf_ros.data.humaneva.body_pose import REQUIRED_DYNAMIC, resolve_dynamic
from hppf_ros.data.humaneva.errors import HumanEvaError
from hppf_ros.data.humaneva.mocap import MocapTrial, describe_matches, load_mocap, mat_version
from hppf_ros.data.humaneva.mp import mp_value, read_mp, write_mp
from hppf_ros.data.humaneva.write import write_mocap_mat


def test_mat_round_trip_and_toolbox_structure(tmp_path):
    markers, labels = example_markers()
    path = tmp_path / "Combo_1.mat"
    write_mocap_mat(path, markers, labels, rate_hz=120.0)
    trial = load_mocap(path)
    assert trial.labels == tuple(labels)
    assert trial.rate_hz == 120.0 and trial.n_rows == 2
    np.testing.assert_array_equal(trial.markers, markers)
    # what MATLAB code indexes: ParameterGroup(g).name{1}, .Parameter(p).data{i}
    raw = scipy.io.loadmat(path)
    group = raw["ParameterGroup"][0, 0]
    assert group["name"][0, 0][0] == "POINT"
    lab = [p for p in raw["ParameterGroup"][0, 0]["Parameter"][0] if p["name"][0, 0][0] == "LABELS"]
    assert lab[0]["datatype"][0, 0] == -1
    assert lab[0]["dim"].tolist() == [[4, len(labels)]]
    assert lab[0]["data"].shape == (1, len(labels)) and lab[0]["data"][0, 5][0] == labels[5]
    squeezed = scipy.io.loadmat(path, struct_as_record=False, squeeze_me=True)
    assert list(squeezed["ParameterGroup"].Parameter[0].data) == labels
    assert raw["Markers"].shape == (2, len(labels), 3)


def test_prefixed_labels_placeholders_and_pig_outputs_resolve(tmp_path):
    markers, labels = with_distractors(*example_markers(), prefix="S2:")
    assert "S2:LASI" in labels and "LASI" not in labels and "*12" in labels
    path = tmp_path / "m.mat"
    write_mocap_mat(path, markers, labels)
    trial = load_mocap(path)
    layout = resolve_dynamic(trial)
    assert layout.order_problems == ()
    assert trial.labels[layout.index("LASI")] == "S2:LASI"
    summary = describe_matches(list(layout.matches.values()))
    assert summary["prefixes"] == ["S2:"]
    assert summary["counts"]["prefixed"] == len(REQUIRED_DYNAMIC)
    assert summary["counts"]["exact"] == 0
    # LHipAngles and *12 are never taken for a required marker
    used = {m.label for m in layout.matches.values()}
    assert not used & {"LHipAngles", "*12", "*13"}


def test_alternative_names_take_the_lowest_index():
    markers, labels = example_markers()
    labels = ["RFRA" if s == "RFRM" else s for s in labels] + ["RFRM"]
    markers = np.concatenate([markers, markers[:, :1]], axis=1)
    trial = MocapTrial(Path("x.mat"), markers, tuple(labels), 120.0)
    m = trial.resolve([("RFRM", "RFRA")])["RFRM|RFRA"]
    assert m.label == "RFRA" and m.index == labels.index("RFRA") < labels.index("RFRM")


def _trial_with(tmp_path, replace: dict[str, str], extra: list[str] = ()):
    markers, labels = example_markers()
    labels = [replace.get(s, s) for s in labels] + list(extra)
    markers = np.concatenate([markers, np.ones((2, len(extra), 3))], axis=1)
    path = tmp_path / "t.mat"
    write_mocap_mat(path, markers, labels)
    return load_mocap(path), path


def test_exact_label_wins_over_other_substring_matches(tmp_path):
    # "T1" is inside "T10": MATLAB findstr matches either way round
    trial, _ = _trial_with(tmp_path, {"RASI": "S2:RASI"}, extra=["S2:LASI", "T1", "RASIX"])
    assert len(trial.candidates("LASI")) == 2 and len(trial.candidates("T10")) == 2
    m = trial.match("LASI")
    assert (m.label, m.variant) == ("LASI", "exact")
    assert trial.match("T10").label == "T10"
    m = trial.match("RASI")
    assert (m.label, m.variant) == ("S2:RASI", "prefixed")


def test_substring_only_match_is_accepted_and_reported(tmp_path):
    trial, _ = _trial_with(tmp_path, {"C7": "C7_marker"})
    m = trial.match("C7")
    assert (m.label, m.variant) == ("C7_marker", "substring")
    assert describe_matches([m])["non_exact"] == {"C7": "C7_marker"}


@pytest.mark.parametrize("pair", [("S2:LASI", "S3:LASI"), ("LASIa", "xLASI")])
def test_ambiguous_label_is_an_error_naming_file_and_candidates(tmp_path, pair):
    trial, path = _trial_with(tmp_path, {"LASI": pair[0]}, extra=[pair[1]])
    with pytest.raises(HumanEvaError) as err:
        resolve_dynamic(trial)
    msg = str(err.value)
    assert str(path) in msg and "'LASI' is ambiguous" in msg
    assert pair[0] in msg and pair[1] in msg


def test_missing_required_labels_are_all_named(tmp_path):
    trial, path = _trial_with(tmp_path, {"RTHI": "R_THIGH", "HEDO": "HEAD_ORIGIN"})
    with pytest.raises(HumanEvaError) as err:
        resolve_dynamic(trial)
    msg = str(err.value)
    assert str(path) in msg and "'RTHI'" in msg and "'HEDO'" in msg


def test_mat_without_markers_or_labels_is_rejected(tmp_path):
    path = tmp_path / "wrong.mat"
    scipy.io.savemat(path, {"Points": np.zeros((2, 3, 3))})
    with pytest.raises(HumanEvaError, match=r"wrong\.mat: no variable 'Markers'.*Points"):
        load_mocap(path)
    scipy.io.savemat(path, {"Markers": np.zeros((2, 3, 3))})
    with pytest.raises(HumanEvaError, match=r"wrong\.mat: no variable 'ParameterGroup'"):
        load_mocap(path)
    scipy.io.savemat(path, {"Markers": np.zeros((2, 3)), "ParameterGroup": 1})
    with pytest.raises(HumanEvaError, match=r"Markers has shape \(2, 3\)"):
        load_mocap(path)
    path.write_bytes(b"not a mat file at all" * 10)
    with pytest.raises(HumanEvaError, match=r"wrong\.mat: not a readable MATLAB"):
        load_mocap(path)
    with pytest.raises(HumanEvaError, match="not found"):
        load_mocap(tmp_path / "absent.mat")


def test_v73_hdf5_mat_gets_a_clear_error(tmp_path):
    # The 128-byte MATLAB header of a v7.3 file (version 0x0200) followed by an HDF5 superblock.
    text = (b"MATLAB 7.3 MAT-file, Platform: GLNXA64, Created on: Mon Jan  1 00:00:00 2007 "
            b"HDF5 schema 1.00 .")
    head = text.ljust(116, b" ") + b"\x00" * 8 + (0x0200).to_bytes(2, "little") + b"IM"
    path = tmp_path / "Combo_1.mat"
    path.write_bytes(head.ljust(512, b"\x00") + b"\x89HDF\r\n\x1a\n" + b"\x00" * 64)
    assert mat_version(path) == "7.3"
    with pytest.raises(HumanEvaError) as err:
        load_mocap(path)
    msg = str(err.value)
    assert str(path) in msg and "v7.3" in msg and "'-v7'" in msg


def test_mp_round_trip_substring_lookup_and_missing_name(tmp_path):
    path = tmp_path / "S2.mp"
    write_mp(path, MP_VALUES)
    text = path.read_text()
    assert "$LKneeWidth = 105\n" in text and "$Bodymass = 72.5\n" in text
    values = read_mp(path)
    assert values == {k: float(v) for k, v in MP_VALUES.items()}
    assert mp_value(values, "ShoulderOffset") == 45.0  # first match in file order
    path.write_text("$ Height=1780\r\n$LKneeWidth = 101.5  \n# comment\n$Name = Jane\n")
    assert read_mp(path) == {"Height": 1780.0, "LKneeWidth": 101.5}
    with pytest.raises(HumanEvaError, match=r"S2\.mp: no entry containing 'HeadOffset'"):
        mp_value(read_mp(path), "HeadOffset", path)
