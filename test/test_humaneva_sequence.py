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

"""HumanEvaSequence on fabricated HE-II (PNG) and HE-I (AVI) trees (humaneva.md 1, 3, 6, 7)."""

from __future__ import annotations

import json
import math
import shutil
from fractions import Fraction

import cv2
import numpy as np
import pytest
import scipy.io
from humaneva_tree import CAMERAS, make_tree, walking_centres

from hppf_ros.data.humaneva import FrameReadError, HumanEvaError, HumanEvaSequence
from hppf_ros.data.humaneva.background import write_stats
from hppf_ros.data.humaneva.body_pose import HEAD_LENGTH_MM
from hppf_ros.data.humaneva.mocap import load_mocap
from hppf_ros.data.humaneva.sync import OffsetFile, write_ofs
from hppf_ros.data.humaneva.write import write_mocap_mat
from hppf_ros.joints import BODY_POSE_INDEX, JOINT_INDEX

N = 6


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    """Full-size HE-II tree, shared read-only by the tests of this module."""
    return make_tree(tmp_path_factory.mktemp("he2"), n_frames=N)


@pytest.fixture
def small(tmp_path):
    """A small-image tree a test may modify."""
    return make_tree(tmp_path / "he", n_frames=N, width=48, height=32)


def test_he2_tree_is_recognised_with_cameras_frames_and_sizes(tree):
    seq = HumanEvaSequence(tree, "S2", "Combo", 1)
    assert seq.dataset == "HE-II" and "4 .ofs" in seq.layout.dataset_reason
    assert seq.camera_names == list(CAMERAS)
    assert seq.frame_ids == list(range(1, N + 1)) and len(seq) == N
    assert seq.has_mocap
    for cam in CAMERAS:
        c = seq.cameras[cam]
        assert (c.name, c.width, c.height) == (cam, 656, 490)
        assert c.fx == 765.0 and c.fy == 764.0
    # the cameras look at the capture volume: the pelvis projects into every image
    pelvis_m = seq.joints15(1)[JOINT_INDEX["pelvis"]]
    for cam in CAMERAS:
        uv, ok = seq.cameras[cam].project(pelvis_m[None])
        assert ok[0] and 0 <= uv[0, 0] < 656 and 0 <= uv[0, 1] < 490


def test_images_map_frame_ids_to_files_and_are_rgb(tree):
    seq = HumanEvaSequence(tree, "s2", "combo", "1", cameras=["c3", "C1"])
    assert seq.camera_names == ["C1", "C3"]
    img = seq.image("C3", 4)
    assert img.shape == (490, 656, 3) and img.dtype == np.uint8
    assert tuple(img[0, 0]) == (3, 4, 200)  # (camera number, file counter, blue marker)
    assert img[-1, -1, 0] == 255 and img[-1, -1, 1] == 255  # R grows along x, G along y
    assert seq.image_file("C1", 2).endswith("Combo_1_(C1)/img_0002.png")
    with pytest.raises(HumanEvaError, match=r"no camera 'C2'.*C1, C3"):
        seq.image("C2", 1)
    with pytest.raises(HumanEvaError, match="no image ordinal 7 for frame 7"):
        seq.image("C1", 7)


def test_frame_set_stamps_views_and_ground_truth(tree):
    seq = HumanEvaSequence(tree, "S2", "Combo", 1)
    fs = seq.frame_set(4)
    assert fs.frame == 4 and fs.stamp_ns == 50_000_000  # (4 - 1) / 60 s
    assert fs.camera_names == list(CAMERAS)
    assert fs.views[1].camera is seq.cameras["C2"]
    np.testing.assert_array_equal(fs.views[2].image, seq.image("C3", 4))
    np.testing.assert_array_equal(fs.ground_truth, seq.joints15(4))
    stamps = [f.stamp_ns for f in seq]
    assert stamps == [round(Fraction(f - 1, 60) * 10**9) for f in range(1, N + 1)]


def test_ground_truth_follows_the_mocap_rows_of_each_frame(tree):
    seq = HumanEvaSequence(tree, "S2", "Combo", 1)
    centres, heading = walking_centres(2 * N + 2)
    for f in seq.frame_ids:
        r = 2 * f - 1  # HE-II: p(F) = 2F - 1, an exact row
        assert seq.mocap_position(f) == r
        pts, valid = seq.ground_truth(f)
        assert valid
        i = r - 1

        def at(name, pts=pts):
            return pts[BODY_POSE_INDEX[name]]

        np.testing.assert_allclose(at("upperLLegProximal"), centres["LFEP"][i], atol=1e-9)
        np.testing.assert_allclose(at("lowerLLegProximal"), centres["LFEO"][i], atol=1e-9)
        np.testing.assert_allclose(at("lowerRLegDistal"), centres["RTIO"][i], atol=1e-6)
        np.testing.assert_allclose(at("torsoDistal"), centres["PELO"][i] - 50 * heading[i],
                                   atol=1e-9)
        np.testing.assert_allclose(at("headDistal"),
                                   centres["TRXO"][i] + (0, 0, HEAD_LENGTH_MM), atol=1e-9)
        # shoulder offset 45 mm tilts the upper arm, but the shoulder stays put
        np.testing.assert_allclose(at("upperLArmProximal"), centres["LCLO"][i], atol=1e-9)
        j = seq.joints15(f)
        np.testing.assert_allclose(j[JOINT_INDEX["left_hip"]], centres["LFEP"][i] / 1000,
                                   atol=1e-12)
        np.testing.assert_allclose(j[JOINT_INDEX["head"]], at("headDistal") / 1000, atol=1e-12)


def test_describe_reports_sequence_sync_and_label_variants(tree):
    seq = HumanEvaSequence(tree, "S2", "Combo", 1, cameras=["C2"])
    d = seq.describe()
    assert (d["subject"], d["action"], d["trial"], d["dataset"]) == ("S2", "Combo", "1", "HE-II")
    assert d["cameras"] == ["C2"] and d["frame_range"] == [1, N] and d["n_frames"] == N
    assert d["image_size"] == {"C2": [656, 490]}
    assert d["sync"]["t0"] == 1.0 and d["sync"]["scale"] == 2.0
    assert d["sync"]["start"] == {c: 1 for c in CAMERAS}
    assert d["labels"]["prefixes"] == ["S2:"] and d["labels"]["counts"]["exact"] == 0
    assert d["label_order_problems"] == [] and d["n_valid_ground_truth"] == N
    assert d["mocap_rows"] == 2 * N + 2 and d["slerp_mode"] == "toolbox"
    json.dumps(d)  # plain data, ready for a bag's metadata


def test_zeroed_validity_marker_invalidates_only_frames_reading_its_row(small):
    path = small / "S2" / "Mocap_Data" / "Combo_1.mat"
    trial = load_mocap(path)
    markers = trial.markers.copy()
    lasi = trial.labels.index("S2:LASI")
    markers[3, lasi] = 0.0   # row 4: even, never read at p = 2F - 1
    markers[6, lasi] = 0.0   # row 7: p(4) = 7
    write_mocap_mat(path, markers, trial.labels)
    seq = HumanEvaSequence(small, "S2", "Combo", 1)
    valid = {f: seq.ground_truth(f)[1] for f in seq.frame_ids}
    assert valid == {f: f != 4 for f in seq.frame_ids}
    assert seq.joints15(4) is None and seq.frame_set(4).ground_truth is None
    assert 4 in seq.frame_ids  # still listed: images exist
    assert seq.describe()["n_valid_ground_truth"] == N - 1


def test_frames_past_the_mocap_are_listed_without_ground_truth(small):
    path = small / "S2" / "Mocap_Data" / "Combo_1.mat"
    trial = load_mocap(path)
    write_mocap_mat(path, trial.markers[:7], trial.labels)  # rows 1..7: F <= 3 has rows p, p+1
    seq = HumanEvaSequence(small, "S2", "Combo", 1)
    assert seq.frame_ids == list(range(1, N + 1))
    assert [seq.ground_truth(f)[1] for f in seq.frame_ids] == [True, True, True] + [False] * 3
    assert np.all(np.isnan(seq.ground_truth(5)[0]))


def test_case_insensitive_directory_names(small):
    s2 = small / "S2"
    (s2 / "Calibration_Data").rename(s2 / "Calibration_DATA")
    (s2 / "Image_Data" / "Combo_1_(C2)").rename(s2 / "Image_Data" / "combo_1_(c2)")
    (s2 / "Sync_Data" / "Combo_1_(C4).ofs").rename(s2 / "Sync_Data" / "COMBO_1_(C4).OFS")
    (s2 / "Mocap_Data").rename(s2 / "mocap_data")
    seq = HumanEvaSequence(small, "S2", "Combo", 1)
    assert seq.camera_names == list(CAMERAS) and seq.has_mocap
    assert tuple(seq.image("C2", 2)[0, 0]) == (2, 2, 200)


@pytest.mark.parametrize(("prefix", "first"), [("frame", 0), ("", 1), ("C1_Combo_1_", 17)])
def test_image_names_with_other_prefixes_and_counters(tmp_path, prefix, first):
    root = make_tree(tmp_path, n_frames=4, width=40, height=30, image_prefix=prefix,
                     first_counter=first, n_background=1)
    seq = HumanEvaSequence(root, "S2", "Combo", 1)
    assert seq.frame_ids == [1, 2, 3, 4]
    assert tuple(seq.image("C4", 3)[0, 0]) == (4, first + 2, 200)
    assert seq.image_file("C4", 1).endswith(f"{prefix}{first:04d}.png")


def test_numbering_gaps_and_stray_files(small):
    d = small / "S2" / "Image_Data" / "Combo_1_(C3)"
    (d / "img_0003.png").unlink()
    (d / "Thumbs.png").write_bytes(b"x")          # no number: ignored
    (d / "notes.txt").write_text("not an image")  # other extension: ignored
    seq = HumanEvaSequence(small, "S2", "Combo", 1)
    assert seq.frame_ids == [1, 2, 4, 5, 6]  # C3 lacks frame 3
    seq_c1 = HumanEvaSequence(small, "S2", "Combo", 1, cameras=["C1"])
    assert seq_c1.frame_ids == list(range(1, N + 1))


def test_unreadable_frame_is_a_clear_error_that_can_be_skipped(small):
    bad = small / "S2" / "Image_Data" / "Combo_1_(C2)" / "img_0003.png"
    bad.write_bytes(b"\x89PNG\r\n\x1a\n truncated")
    seq = HumanEvaSequence(small, "S2", "Combo", 1)
    assert 3 in seq.frame_ids
    with pytest.raises(FrameReadError) as err:
        seq.image("C2", 3)
    assert str(bad) in str(err.value) and err.value.index == 3
    with pytest.raises(FrameReadError):
        list(seq)
    frames = [fs.frame for fs in seq.iter_frame_sets(skip_unreadable=True)]
    assert frames == [1, 2, 4, 5, 6]
    assert [f for f, _ in seq.skipped] == [3] and str(bad) in seq.skipped[0][1]


def test_missing_and_truncated_cal_name_the_file(small):
    cal = small / "S2" / "Calibration_Data" / "C3.cal"
    text = cal.read_text()
    cal.unlink()
    with pytest.raises(HumanEvaError, match=r"Calibration_Data/C3\.cal: calibration file"):
        HumanEvaSequence(small, "S2", "Combo", 1)
    assert HumanEvaSequence(small, "S2", "Combo", 1, cameras=["C1", "C2"]).camera_names == [
        "C1", "C2"]
    cal.write_text("\n".join(text.split("\n")[:15]))
    with pytest.raises(HumanEvaError, match=r"C3\.cal: expected 22 numbers.*found only 15"):
        HumanEvaSequence(small, "S2", "Combo", 1)


def test_wrong_mocap_files_name_the_file_and_labels(small):
    mocap = small / "S2" / "Mocap_Data" / "Combo_1.mat"
    trial = load_mocap(mocap)
    labels = ["S2:RIGHT_THIGH" if s == "S2:RTHI" else s for s in trial.labels]
    write_mocap_mat(mocap, trial.markers, labels)
    with pytest.raises(HumanEvaError, match=r"Combo_1\.mat: missing required marker labels "
                                            r"\['RTHI'\]"):
        HumanEvaSequence(small, "S2", "Combo", 1)
    scipy.io.savemat(mocap, {"Points": trial.markers})
    with pytest.raises(HumanEvaError, match=r"Combo_1\.mat: no variable 'Markers'"):
        HumanEvaSequence(small, "S2", "Combo", 1)
    (small / "S2" / "Mocap_Data" / "S2.mp").unlink()
    with pytest.raises(HumanEvaError, match=r"S2\.mp: needed for the ground truth"):
        HumanEvaSequence(small, "S2", "Combo", 1)


def test_without_mocap_mat_there_is_no_ground_truth(small):
    (small / "S2" / "Mocap_Data" / "Combo_1.mat").unlink()
    seq = HumanEvaSequence(small, "S2", "Combo", 1)
    assert not seq.has_mocap and seq.joints15(1) is None
    assert seq.frame_set(2).ground_truth is None
    assert "Combo_1.c3d exists" in seq.describe()["mocap_note"]


def test_background_frames_and_statistics(small):
    seq = HumanEvaSequence(small, "S2", "Combo", 1)
    frames = seq.background("c1")
    assert len(frames) == 3 and frames[0].shape == (32, 48, 3)
    stack = np.stack(list(frames)).astype(np.float64) / 255
    stats = seq.background_stats("C1")
    assert stats.n_sets == 1
    np.testing.assert_allclose(stats.means[0], stack.mean(axis=0), atol=1e-12)
    expected_var = stack.var(axis=0)
    changing = expected_var > 1e-12
    np.testing.assert_allclose(stats.variances[0][changing], expected_var[changing], rtol=1e-9)
    # R is the same in every frame: its variance is 0 up to rounding in E[x^2] - E[x]^2
    # (as in MATLAB), and where it is exactly 0 (black column x = 0) it becomes 1e-3
    red = stats.variances[0][..., 0]
    assert np.all((red == 1e-3) | (np.abs(red) < 1e-15))
    assert np.all(red[:, 0] == 1e-3)
    blue = stats.variances[0][1:, :, 2]  # changes with the file counter (pixel 0,0 does not)
    assert np.all(blue > 0) and np.all(blue != 1e-3)
    # a precomputed Background_(C1).mat takes precedence
    fake = type(stats)([stats.means[0] * 0 + 0.25], [stats.variances[0] * 0 + 0.5], "x")
    write_stats(small / "S2" / "Background" / "Background_(C1).mat", fake)
    loaded = seq.background_stats("C1")
    assert loaded.source.endswith("Background_(C1).mat")
    assert np.all(loaded.means[0] == 0.25) and np.all(loaded.variances[0] == 0.5)
    with pytest.raises(HumanEvaError, match=r"no Background_<n>_\(C1\)"):
        shutil.rmtree(small / "S2" / "Background")
        seq.background("C1")


def _avi(path, first_value: int, n: int, size=(40, 30)) -> None:
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 60, size)
    for k in range(n):
        w.write(np.full((size[1], size[0], 3), first_value + 10 * k, np.uint8))
    w.release()


def test_he1_tree_with_avis_unequal_offsets_and_root_backgrounds(tmp_path):
    """Three colour AVIs with the section 4.4 offsets (start = 6, 6, 7; T0 = 1; S = 2)."""
    he2 = make_tree(tmp_path / "src", n_frames=2, width=40, height=30, n_background=1)
    s1 = tmp_path / "he1" / "S1"
    for d in ("Calibration_Data", "Sync_Data", "Image_Data", "Mocap_Data"):
        (s1 / d).mkdir(parents=True)
    (tmp_path / "he1" / "Background").mkdir()
    ofs = {"C1": (7, 3, 2), "C2": (7, 4, 2), "C3": (9, 4.5, 2)}
    for cam, o in ofs.items():
        shutil.copy(he2 / "S2" / "Calibration_Data" / f"{cam}.cal", s1 / "Calibration_Data")
        write_ofs(s1 / "Sync_Data" / f"Walking_1_({cam}).ofs", OffsetFile(*map(float, o)))
        _avi(s1 / "Image_Data" / f"Walking_1_({cam}).avi", 10, 12)
        _avi(tmp_path / "he1" / "Background" / f"Background_1_({cam}).avi", 100, 4)
    seq = HumanEvaSequence(tmp_path / "he1", "S1", "Walking", 1)
    assert seq.dataset == "HE-I" and seq.layout.dataset_reason == "AVI image data"
    assert seq.camera_names == ["C1", "C2", "C3"] and not seq.has_mocap
    assert seq.sync.start[:3] == (6, 6, 7) and seq.sync.t0 == 1.0 and seq.sync.scale == 2.0
    assert set(seq.sync.disabled) == {"BW1", "BW2", "BW3", "BW4"}
    assert seq.frame_ids == [1, 2, 3, 4, 5, 6]  # C3 runs out first: 12 - 7 + 1
    assert seq.cameras["C1"].width == 40 and seq.cameras["C1"].height == 30
    for cam, k in (("C1", 6), ("C2", 6), ("C3", 7)):
        value = seq.image(cam, 1).astype(float).mean()
        assert abs(value - (10 + 10 * (k - 1))) < 5, (cam, value)  # MJPG is lossy
    assert abs(seq.image("C3", 6).astype(float).mean() - (10 + 10 * 11)) < 5
    assert abs(seq.image("C1", 2).astype(float).mean() - 70) < 5  # seeks back and forth
    assert seq.image_file("C2", 3).endswith("Walking_1_(C2).avi frame 8")
    bg = seq.background("C2")
    assert len(bg) == 4
    stats = seq.background_stats("C2")
    assert abs(stats.means[0].mean() - (100 + 15) / 255) < 5 / 255
    with pytest.raises(HumanEvaError, match=r"cameras \['C4'\] are not HE-I cameras"):
        HumanEvaSequence(tmp_path / "he1", "S1", "Walking", 1, cameras=["C4", "C1"])
    with pytest.raises(HumanEvaError, match=r"Walking_1_\(BW1\)\.ofs: camera BW1 has no usable"):
        HumanEvaSequence(tmp_path / "he1", "S1", "Walking", 1, cameras=["BW1"])


def test_unknown_subject_and_undecidable_dataset(tmp_path):
    root = make_tree(tmp_path, n_frames=2, width=16, height=12, n_background=1)
    with pytest.raises(HumanEvaError, match=r"no subject directory 'S9' \(found \['S2'\]\)"):
        HumanEvaSequence(root, "S9", "Combo", 1)
    with pytest.raises(HumanEvaError, match=r"cannot tell HumanEva-I from HumanEva-II for Jog_1"):
        HumanEvaSequence(root, "S2", "Jog", 1)
    assert math.isfinite(HumanEvaSequence(root, "S2", "Combo", 1).mocap_position(2))
