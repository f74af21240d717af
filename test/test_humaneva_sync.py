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

"""HumanEva .ofs files and the toolbox's common time line (humaneva.md 4.1-4.5, 7.3, 7.6-7)."""

import logging

import numpy as np
import pytest

from hppf_ros.data.humaneva import HumanEvaError
from hppf_ros.data.humaneva.sync import (
    HE2_CAMERAS,
    NO_IMAGE,
    OffsetFile,
    load_sync_stream,
    matlab_round,
    read_ofs,
    sync_stream,
    video_stamp_ns,
    write_ofs,
)

SECTION_4_4 = {"C1": OffsetFile(7, 3, 2), "C2": OffsetFile(7, 4, 2), "C3": OffsetFile(9, 4.5, 2)}


def test_section_4_4_worked_example():
    s = sync_stream(SECTION_4_4)
    assert s.start == (6, 6, 7) and s.t0 == 1.0 and s.scale == 2.0
    assert s.enabled == (True, True, True) and dict(s.disabled) == {}
    assert s.mocap_position(1) == 1.0 and s.mocap_position(6) == 11.0
    np.testing.assert_array_equal(s.image_indices([1, 6]), [[6, 6, 7], [11, 11, 12]])
    assert s.image_index(6, "C3") == 12
    # Each camera by its own file: C1 exact, C2 and C3 off by the rounding of their starts.
    assert s.exact_image_position(1, "C1") == 6.0
    assert s.exact_image_position(1, "C2") == 5.5
    assert s.exact_image_position(1, "C3") == 7.25


def test_he2_hardware_sync_from_files(tmp_path):
    paths = {}
    for cam in HE2_CAMERAS:
        paths[cam] = tmp_path / f"Combo_1_({cam}).ofs"
        write_ofs(paths[cam], OffsetFile(1, 1, 2))
    assert paths["C1"].read_bytes() == b"1.000000 \n1.000000 \n2.000000 \n"  # humaneva.md 7.3
    s = load_sync_stream(paths)
    assert s.cameras == HE2_CAMERAS and s.start == (1, 1, 1, 1)
    assert s.t0 == 1.0 and s.scale == 2.0
    frames = np.arange(1, 1203)
    np.testing.assert_array_equal(s.mocap_position(frames), 2 * frames - 1)
    np.testing.assert_array_equal(s.image_indices(frames), np.repeat(frames[:, None], 4, 1))
    assert s.n_frames_from_mocap(2405) == 1202  # floor((2405 - 1) / 2)


def test_matlab_round_halves_away_from_zero():
    x = np.array([0.5, 1.5, 2.5, 6.5, -0.5, -2.5, -6.5, 2.4999999999999996, -1.2, 3.7])
    np.testing.assert_array_equal(matlab_round(x), [1, 2, 3, 7, -1, -3, -7, 2, -1, 4])
    assert np.round(6.5) == 6.0  # why numpy's rounding cannot be used
    assert matlab_round(0.49999999999999994) == 0.0
    assert matlab_round(-0.49999999999999994) == 0.0
    assert isinstance(matlab_round(2.5), float)


def test_rounding_of_a_half_start_is_matlab_not_numpy():
    # start = [2, 0.5] -> m = 0.5, T0 = 1 - 2 (0.5 - 1) = 2, start = [2.5, 1] -> MATLAB [3, 1].
    s = sync_stream({"C1": OffsetFile(2, 1, 2), "C2": OffsetFile(1, 2, 2)})
    assert s.start == (3, 1) and s.t0 == 2.0 and s.scale == 2.0
    assert s.exact_image_position(1, "C1") == 2.5


def test_unequal_scales_are_averaged():
    s = sync_stream({"C1": OffsetFile(10, 20, 2.0), "C2": OffsetFile(10, 20, 1.9)})
    assert s.scale == pytest.approx(1.95, abs=1e-15)
    assert s.t0 == pytest.approx(20 - 1.95 * 9, abs=1e-12)
    assert s.start == (1, 1)
    np.testing.assert_allclose(s.mocap_position([1, 101]), [2.45, 2.45 + 195.0])


def test_missing_and_unreadable_files_disable_their_camera(tmp_path, caplog):
    write_ofs(tmp_path / "C2.ofs", SECTION_4_4["C2"])
    write_ofs(tmp_path / "C3.ofs", SECTION_4_4["C3"])
    (tmp_path / "C4.ofs").mkdir()  # exists but cannot be read as a file
    paths = {c: tmp_path / f"{c}.ofs" for c in ("C1", "C2", "C3", "C4")}
    with caplog.at_level(logging.WARNING, logger="hppf_ros.data.humaneva.sync"):
        s = load_sync_stream(paths)
    assert s.enabled == (False, True, True, False)
    assert set(s.disabled) == {"C1", "C4"} and "C1.ofs" in s.disabled["C1"]
    assert "camera C1 disabled" in caplog.text
    # C2 anchors T0 = 4; starts [1e6, 7, 8.75] -> -7+1 -> T0 = -8 < 1 -> +4.5 -> round.
    assert s.t0 == 1.0 and s.scale == 2.0
    assert s.start[1:3] == (6, 7) and s.start[0] == 999999
    np.testing.assert_array_equal(s.image_indices(2), [NO_IMAGE, 7, 8, NO_IMAGE])
    with pytest.raises(HumanEvaError, match="C1 is disabled"):
        s.image_index(1, "C1")
    with pytest.raises(HumanEvaError, match="unknown camera"):
        s.image_index(1, "BW1")


def test_a_disabled_middle_camera_changes_the_common_start():
    s = sync_stream({"C1": SECTION_4_4["C1"], "C2": None, "C3": SECTION_4_4["C3"]})
    # start = [7, 1e6, 8.25] -> m = 7 -> T0 = 3 - 2 * 6 = -9 < 1 -> start + 5 -> [6, ..., 7.25]
    assert s.start[0] == 6 and s.start[2] == 7 and s.t0 == 1.0


def test_no_camera_enabled():
    s = sync_stream({"C1": None, "C2": None})
    assert s.t0 == 1.0 and s.scale == 1.0 and s.start == (1, 1)
    np.testing.assert_array_equal(s.image_indices([1, 2]), NO_IMAGE)


def test_truncated_and_malformed_files_raise_naming_the_file(tmp_path):
    bad = tmp_path / "Walking_1_(C2).ofs"
    bad.write_text("7.000000 \n3.000000 \n")
    with pytest.raises(HumanEvaError, match=r"Walking_1_\(C2\)\.ofs: truncated .*found 2"):
        read_ofs(bad)
    good = tmp_path / "C1.ofs"
    write_ofs(good, SECTION_4_4["C1"])
    with pytest.raises(HumanEvaError, match="truncated"):
        load_sync_stream({"C1": good, "C2": bad})
    lax = load_sync_stream({"C1": good, "C2": bad}, strict=False)  # the toolbox's catch-all
    assert lax.enabled == (True, False) and "truncated" in lax.disabled["C2"]
    for text, message in [("7 3 abc\n", "mc_sc must be a decimal number"),
                          ("7 nan 2\n", "mc_st must be a decimal number"),
                          ("7 3 0\n", "mc_sc .* must be > 0"),
                          ("", "found 0")]:
        bad.write_text(text)
        with pytest.raises(HumanEvaError, match=message):
            read_ofs(bad)
    bad.write_bytes(b"7 3 2\xff\n")
    with pytest.raises(HumanEvaError, match="non-ASCII"):
        read_ofs(bad)
    with pytest.raises(FileNotFoundError):
        read_ofs(tmp_path / "missing.ofs")


def test_read_accepts_any_whitespace_and_ignores_trailing_values(tmp_path, caplog):
    f = tmp_path / "x.ofs"
    f.write_text("  12\t-3.25e0\r\n2.0137  99 \n")
    with caplog.at_level(logging.WARNING, logger="hppf_ros.data.humaneva.sync"):
        assert read_ofs(f) == OffsetFile(12.0, -3.25, 2.0137)
    assert "ignoring 1 values" in caplog.text
    write_ofs(f, OffsetFile(9, 4.5, 1.987654))
    assert f.read_text() == "9.000000 \n4.500000 \n1.987654 \n"
    assert read_ofs(f) == OffsetFile(9.0, 4.5, 1.987654)
    with pytest.raises(HumanEvaError, match="mc_sc"):
        write_ofs(f, OffsetFile(1, 1, -2))


def test_replay_stamps():
    assert video_stamp_ns(1) == 0
    assert video_stamp_ns(2) == 16_666_667
    assert video_stamp_ns(4) == 50_000_000
    assert video_stamp_ns(61) == 1_000_000_000
    frames = np.arange(1, 5001)
    stamps = video_stamp_ns(frames)
    assert stamps.dtype == np.int64
    np.testing.assert_array_equal(np.diff(stamps) >= 16_666_666, True)
    np.testing.assert_array_equal(np.abs(stamps - (frames - 1) * 1e9 / 60) <= 0.5, True)
    # The mocap position of frame F carries the same stamp as the video frame.
    s = sync_stream({"C1": OffsetFile(10, 20, 2.0), "C2": OffsetFile(10, 20, 1.9)})
    np.testing.assert_array_equal(s.mocap_stamp_ns(s.mocap_position(frames)), stamps)
    he2 = sync_stream({c: OffsetFile(1, 1, 2) for c in HE2_CAMERAS})
    assert he2.mocap_stamp_ns(3.0) == video_stamp_ns(2)  # mocap row 3 = (3-1)/120 s
    for bad in (0, 1.5, [1, -2]):
        with pytest.raises(ValueError, match="frame ids"):
            video_stamp_ns(bad)
    with pytest.raises(ValueError, match="rate_hz"):
        video_stamp_ns(1, rate_hz=59.94)
