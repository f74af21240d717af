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

"""Synthetic sequences with the subject absent: empty room, no ground truth, rest unchanged."""

import dataclasses
import hashlib
import json

import cv2
import numpy as np
import pytest
import scipy.io

from hppf_ros.cli import main
from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.clips import load_clip
from hppf_ros.data.humaneva import HumanEvaSequence
from hppf_ros.data.synth.cache import cache_key
from hppf_ros.data.synth.render import CameraRays
from hppf_ros.data.synth.rig import RigSpec
from hppf_ros.data.synth.writer import (
    SynthError,
    SynthParams,
    absent_frames,
    params_record,
    plan_sequence,
    write_sequence,
)

CLIP = "cmu_07_01_walk"
BASE = SynthParams(seconds=0.4, n_background=2, rig=RigSpec(n_cameras=2, width=164, height=123))
#: 0.1 s <= (F - 1) / 60 < 0.2 s: frames 7..12
WINDOW = ((0.1, 0.2),)
ABSENT = list(range(7, 13))
SEED = 4


def _read_rgb(path):
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert img is not None, path
    return img[..., ::-1].astype(float)


def _hashes(root):
    """Hash of every file; a .mat by its markers (savemat stamps the time in the header)."""
    out = {}
    for p in sorted(root.rglob("*")):
        if p.is_file():
            data = scipy.io.loadmat(p)["Markers"].tobytes() if p.suffix == ".mat" \
                else p.read_bytes()
            out[str(p.relative_to(root))] = hashlib.sha256(data).hexdigest()
    return out


@pytest.fixture(scope="module")
def clip():
    return load_clip(CLIP)


@pytest.fixture(scope="module")
def pair(clip, tmp_path_factory):
    """The same sequence (same seed) rendered without and with the absence window."""
    plain = tmp_path_factory.mktemp("plain")
    absent = tmp_path_factory.mktemp("absent")
    write_sequence(clip, plain, BASE, np.random.default_rng(SEED))
    result = write_sequence(clip, absent, dataclasses.replace(BASE, absent_s=WINDOW),
                            np.random.default_rng(SEED))
    return plain, absent, result


def test_window_frames_show_the_empty_room_and_the_others_the_subject(pair, clip):
    _, root, result = pair
    assert [int(f) + 1 for f in np.flatnonzero(result.absent)] == ABSENT
    plan = plan_sequence(clip, BASE, np.random.default_rng(SEED))
    for cam in plan.cameras:
        clean, _ = plan.scene.render(CameraRays.of(cam))
        folder = root / "S2" / "Image_Data" / f"Combo_1_({cam.name})"
        for f in range(1, plan.n_frames + 1):
            change = np.abs(_read_rgb(folder / f"img_{f:04d}.png") - clean * 255.0).sum(axis=2)
            # sensor noise (sigma 2 levels per channel) stays far below 40 summed levels
            foreground = float(np.mean(change > 40))
            if f in ABSENT:
                assert foreground < 1e-3, (cam.name, f, foreground)
            else:
                assert foreground > 0.02, (cam.name, f, foreground)
        # an absent frame is the background recording's equal: the same room, the same noise
        bg = _read_rgb(root / "S2" / "Background" / f"Background_1_({cam.name})"
                       / "img_0001.png")
        frame = _read_rgb(folder / f"img_{ABSENT[0]:04d}.png")
        assert abs(float((frame - bg).mean())) < 0.1
        assert 2.5 < float((frame - bg).std()) < 3.3    # two independent sigma-2 noises


def test_window_frames_have_no_ground_truth_in_the_reader_or_the_bag(pair, tmp_path):
    plain_root, root, result = pair
    plain = HumanEvaSequence(plain_root, "S2", "Combo", 1)
    seq = HumanEvaSequence(root, "S2", "Combo", 1)
    assert seq.frame_ids == plain.frame_ids == list(range(1, 25))
    for f in seq.frame_ids:
        if f in ABSENT:
            assert seq.joints15(f) is None and seq.frame_set(f).ground_truth is None
            assert np.isnan(result.targets_m[f - 1]).all()
        else:
            np.testing.assert_array_equal(seq.joints15(f), plain.joints15(f))
    bag = tmp_path / "bag"
    assert main(["humaneva2bag", str(root), "--subject", "S2", "--action", "Combo",
                 "--trial", "1", "--out", str(bag), "--step", "1", "--no-progress"]) == 0
    with BagReader(bag) as reader:
        sets = list(reader.frame_sets())
        with_gt = sorted(fs.frame for fs in sets if fs.ground_truth is not None)
        assert len(reader.ground_truth()) == 24 - len(ABSENT)
        assert reader.custom_data["ground_truth_frames"] == str(24 - len(ABSENT))
    assert [fs.frame for fs in sets] == list(range(1, 25))
    assert with_gt == [f for f in range(1, 25) if f not in ABSENT]


def test_absence_changes_only_the_window_frames_mocap_and_manifest(pair):
    plain_root, root, _ = pair
    a, b = _hashes(plain_root), _hashes(root)
    assert a.keys() == b.keys()
    differ = sorted(k for k in a if a[k] != b[k])
    window_images = [f"S2/Image_Data/Combo_1_(C{c})/img_{f:04d}.png"
                     for c in (1, 2) for f in ABSENT]
    assert differ == sorted(window_images + ["S2/Mocap_Data/Combo_1.mat",
                                             "synth_S2_Combo_1.json"])
    plain_info = json.loads((plain_root / "synth_S2_Combo_1.json").read_text())
    info = json.loads((root / "synth_S2_Combo_1.json").read_text())
    assert "absent_s" not in plain_info["params"] and "absent_frames" not in plain_info
    assert info["params"]["absent_s"] == [[0.1, 0.2]] and info["absent_frames"] == ABSENT
    # the window's mocap rows (2F - 1 and 2F, 1-based) are zeros: markers lost
    plain_m = scipy.io.loadmat(plain_root / "S2" / "Mocap_Data" / "Combo_1.mat")["Markers"]
    m = scipy.io.loadmat(root / "S2" / "Mocap_Data" / "Combo_1.mat")["Markers"]
    rows = np.array([r for f in ABSENT for r in (2 * f - 2, 2 * f - 1)])
    assert not m[rows].any() and (np.abs(plain_m[rows]).sum(axis=(1, 2)) > 0).all()
    np.testing.assert_array_equal(np.delete(m, rows, axis=0), np.delete(plain_m, rows, axis=0))
    assert {k: v for k, v in info.items() if k not in ("params", "absent_frames")} == \
        {k: v for k, v in plain_info.items() if k != "params"}


def test_cache_key_changes_only_with_absence():
    record = params_record(SynthParams())
    assert "absent_s" not in record and "imaging" not in record
    assert record == {k: v for k, v in dataclasses.asdict(SynthParams()).items()
                      if k not in ("absent_s", "imaging")}
    key = cache_key(CLIP, 0, SynthParams())
    assert cache_key(CLIP, 0, SynthParams(absent_s=())) == key
    assert cache_key(CLIP, 0, SynthParams(absent_s=((0.0, 1.0),))) != key
    assert cache_key(CLIP, 0, SynthParams(absent_s=((0.0, 1.0),))) != \
        cache_key(CLIP, 0, SynthParams(absent_s=((0.0, 1.5),)))


def test_windows_select_frames_by_their_time():
    # frame F is at (F - 1) / 60 s: [0.05, 0.1) holds frames 4..6; a window may run past the end
    np.testing.assert_array_equal(np.flatnonzero(absent_frames(10, ((0.05, 0.1),))) + 1,
                                  [4, 5, 6])
    np.testing.assert_array_equal(np.flatnonzero(absent_frames(10, ((0.0, 0.02), (0.12, 9.0))))
                                  + 1, [1, 2, 9, 10])
    assert not absent_frames(10, ()).any()
    with pytest.raises(SynthError, match=r"--absent 0.2:0.3: starts after the sequence's end"):
        absent_frames(10, ((0.2, 0.3),))
    with pytest.raises(SynthError, match=r"--absent 0.1:0.1: need 0 <= start < end"):
        absent_frames(10, ((0.1, 0.1),))


def test_command_line_absent_flag(tmp_path, capsys):
    args = ["synth", "--clip", CLIP, "--out", str(tmp_path / "a"), "--seconds", "0.1",
            "--cameras", "1", "--width", "82", "--height", "62"]
    assert main(args + ["--absent", "0:0.05"]) == 0
    assert "(subject absent in 3)" in capsys.readouterr().out
    info = json.loads((tmp_path / "a" / "synth_S2_Combo_1.json").read_text())
    assert info["absent_frames"] == [1, 2, 3]
    for bad, message in (("1:x", "expected START:END seconds"),
                         ("0.3:0.2", "window '0.3:0.2': need 0 <= START < END")):
        with pytest.raises(SystemExit) as exc:
            main(args[:4] + [str(tmp_path / "b")] + args[5:] + ["--absent", bad])
        assert exc.value.code == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err
    assert main(args[:4] + [str(tmp_path / "c")] + args[5:] + ["--absent", "0.5:1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["hppf synth: --absent 0.5:1: starts after the sequence's end (0.100 s, "
                   "6 frames)"]
    assert not (tmp_path / "b").exists() and not (tmp_path / "c" / "S2").exists()
