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

"""End to end: a fabricated HumanEva-II tree -> ``hppf humaneva2bag`` -> bag -> BagReader.

The tree is written with the project's own HumanEva writers (``write_cal``, ``write_ofs``)
and PNGs from OpenCV, so the converter reads real files; the bag is checked with our
reader and, for MCAP, with the independent ``mcap`` + ``mcap-ros2-support`` libraries.
"""

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.rosbag2 import Reader

from hppf_ros.camera import Camera, read_cal, write_cal
from hppf_ros.camera.model import orthonormalise_rotation
from hppf_ros.cli import main
from hppf_ros.data.bag import topics as tp
from hppf_ros.data.bag.codec import deserialize
from hppf_ros.data.bag.humaneva2bag import convert_sequence, parse_frame_range, select_frames
from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.clips import load_clip
from hppf_ros.data.humaneva.sequence import HumanEvaSequence
from hppf_ros.data.humaneva.sync import OffsetFile, write_ofs
from hppf_ros.data.synth.rig import RigSpec
from hppf_ros.data.synth.writer import SynthParams, write_sequence
from hppf_ros.joints import JOINT_NAMES

W, H = 40, 30
N_FRAMES = 8
CAMS = ("C1", "C2")


def _make_tree(root: Path, rng: np.random.Generator) -> dict:
    """S2 Combo 1 with two cameras and N_FRAMES PNG frames each; returns the images."""
    subject = root / "S2"
    for sub in ("Calibration_Data", "Sync_Data", "Image_Data"):
        (subject / sub).mkdir(parents=True)
    images = {}
    for i, name in enumerate(CAMS):
        az = 0.8 + 1.7 * i
        cam = Camera.look_at(name, [4.0 * np.cos(az), 4.0 * np.sin(az), 1.45 + 0.1 * i],
                             [0.0, 0.0, 1.0], W, H, fx=38.123457 + i, fy=37.5, cx=19.5,
                             cy=14.25, skew=0.0, dist=np.array([-0.21, 0.03, 1e-4, -2e-4, 0.0]))
        write_cal(subject / "Calibration_Data" / f"{name}.cal", cam.to_cal())
        write_ofs(subject / "Sync_Data" / f"Combo_1_({name}).ofs", OffsetFile(1.0, 1.0, 2.0))
        img_dir = subject / "Image_Data" / f"Combo_1_({name})"
        img_dir.mkdir()
        for k in range(1, N_FRAMES + 1):
            rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
            assert cv2.imwrite(str(img_dir / f"img_{k:04d}.png"), rgb[:, :, ::-1])
            images[(name, k)] = rgb
    return images


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    root = tmp_path_factory.mktemp("humaneva")
    images = _make_tree(root, np.random.default_rng(7))
    return root, images


def _convert(root, out, *extra) -> int:
    return main(["humaneva2bag", str(root), "--subject", "S2", "--action", "Combo",
                 "--trial", "1", "--out", str(out), "--no-progress", *extra])


@pytest.fixture(scope="module")
def bags(tree, tmp_path_factory):
    root, _ = tree
    out = tmp_path_factory.mktemp("bags")
    paths = {}
    for storage in ("mcap", "sqlite3"):
        paths[storage] = out / f"s2_{storage}"
        assert _convert(root, paths[storage], "--storage", storage, "--step", "3") == 0
    return paths


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_bag_reads_back_images_calibration_and_stamps(tree, bags, storage):
    root, images = tree
    bag = bags[storage]
    assert sorted(p.name for p in bag.parent.iterdir() if p.name.startswith(".")) == []
    with BagReader(bag) as r:
        assert r.metadata["storage_identifier"] == storage
        assert r.camera_names == list(CAMS)
        sets = list(r.frame_sets())
        custom = r.custom_data
    frames = [1, 4, 7]  # every third of 1..8
    assert [fs.frame for fs in sets] == frames
    assert [fs.stamp_ns for fs in sets] == [tp.frame_stamp_ns(f) for f in frames]
    assert sets[1].stamp_ns - sets[0].stamp_ns == 50_000_000  # 3 frames at 60 Hz
    for fs in sets:
        assert fs.ground_truth is None  # this tree has no mocap
        for v in fs.views:
            np.testing.assert_array_equal(v.image, images[(v.name, fs.frame)])
    for name in CAMS:
        cal = read_cal(root / "S2" / "Calibration_Data" / f"{name}.cal")
        cam = sets[0].view(name).camera
        assert (cam.width, cam.height) == (W, H)
        np.testing.assert_allclose([cam.fx, cam.fy], cal.fc, atol=1e-9, rtol=0)
        np.testing.assert_allclose([cam.cx, cam.cy], cal.cc, atol=1e-9, rtol=0)
        assert cam.skew == pytest.approx(cal.alpha_c, abs=1e-9)
        np.testing.assert_allclose(cam.dist, cal.kc, atol=1e-9, rtol=0)
        np.testing.assert_allclose(cam.R, orthonormalise_rotation(cal.R), atol=1e-9, rtol=0)
        np.testing.assert_allclose(cam.t, cal.T / 1000.0, atol=1e-9, rtol=0)  # metres
    assert json.loads(custom["cameras"]) == list(CAMS)
    assert (custom["subject"], custom["action"], custom["trial"]) == ("S2", "Combo", "1")
    assert (custom["frame_first"], custom["frame_last"], custom["frame_step"]) == ("1", "7", "3")
    assert custom["frames_skipped"] == "0" and custom["package_version"]
    assert Path(custom["source_root"]) == root.resolve()
    assert int(custom["stamp_epoch_ns"]) == tp.HUMANEVA_EPOCH_NS


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_every_message_of_a_frame_set_has_one_stamp_equal_to_bag_time(bags, storage):
    with Reader(bags[storage]) as r:
        by_time: dict[int, list[str]] = {}
        for conn, t, raw in r.messages():
            msg = deserialize(raw, conn.msgtype)
            if conn.topic == tp.TF_STATIC:
                stamps = {tf.header.stamp.sec * 10**9 + tf.header.stamp.nanosec
                          for tf in msg.transforms}
                assert stamps == {t}
                assert [tf.child_frame_id for tf in msg.transforms] == [
                    "C1_optical_frame", "C2_optical_frame"]
            else:
                assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == t
                assert msg.header.frame_id == f"{conn.topic.split('/')[1]}_optical_frame"
            by_time.setdefault(t, []).append(conn.topic)
        qos = {c.topic: c.ext.offered_qos_profiles[0] for c in r.connections}
    want = sorted(tp.image_topic(c) for c in CAMS) + sorted(tp.camera_info_topic(c)
                                                             for c in CAMS)
    times = sorted(by_time)
    assert times == [tp.frame_stamp_ns(f) for f in (1, 4, 7)]
    assert sorted(by_time[times[0]]) == sorted([*want, tp.TF_STATIC])
    for t in times[1:]:
        assert sorted(by_time[t]) == sorted(want)
    assert (qos[tp.TF_STATIC].durability.name, qos[tp.TF_STATIC].depth) == ("TRANSIENT_LOCAL", 1)
    assert qos["/C1/image_raw"].durability.name == "VOLATILE"


@pytest.mark.parametrize("storage,suffix", [("mcap", ".mcap"), ("sqlite3", ".db3")])
def test_bare_storage_file_keeps_custom_data_and_frames(tree, bags, storage, suffix):
    _, images = tree
    (bare,) = bags[storage].glob(f"*{suffix}")
    with BagReader(bare) as r, BagReader(bags[storage]) as whole:
        assert r.custom_data == whole.custom_data
        assert r.metadata["storage_identifier"] == storage
        sets = list(r.frame_sets(["C2"]))
    assert [fs.frame for fs in sets] == [1, 4, 7]
    np.testing.assert_array_equal(sets[2].views[0].image, images[("C2", 7)])


def test_mcap_is_readable_by_the_independent_mcap_libraries(bags):
    bag = bags["mcap"]
    (mcap_file,) = bag.glob("*.mcap")
    counts: dict[str, int] = {}
    stamps: dict[str, list[int]] = {}
    with open(mcap_file, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            assert schema.encoding == "ros2msg" and channel.message_encoding == "cdr"
            if channel.topic == tp.TF_STATIC:
                header = decoded.transforms[0].header
                assert decoded.transforms[1].child_frame_id == "C2_optical_frame"
            else:
                header = decoded.header
            stamp = header.stamp.sec * 10**9 + header.stamp.nanosec
            assert stamp == message.log_time == message.publish_time
            stamps.setdefault(channel.topic, []).append(stamp)
            if channel.topic == "/C2/camera_info":
                assert decoded.distortion_model == "plumb_bob" and decoded.width == W
            if channel.topic == "/C1/image_raw":
                assert (decoded.encoding, decoded.height, decoded.step) == ("rgb8", H, 3 * W)
    assert counts == {tp.TF_STATIC: 1, "/C1/image_raw": 3, "/C1/camera_info": 3,
                      "/C2/image_raw": 3, "/C2/camera_info": 3}
    assert stamps["/C1/image_raw"] == stamps["/C2/camera_info"] == [
        tp.frame_stamp_ns(f) for f in (1, 4, 7)]


def test_existing_output_refused_and_force_replaces(tree, tmp_path, capsys):
    root, _ = tree
    bag = tmp_path / "bag"
    assert _convert(root, bag, "--frames", "2:3", "--step", "1") == 0
    assert _convert(root, bag, "--frames", "5:6") == 2
    assert f"{bag} exists already" in capsys.readouterr().err
    with BagReader(bag) as r:
        assert [fs.frame for fs in r.frame_sets()] == [2, 3]  # untouched
    assert _convert(root, bag, "--frames", "5:6", "--cameras", "C2", "--force") == 0
    with BagReader(bag) as r:
        assert [(fs.frame, fs.camera_names) for fs in r.frame_sets()] == [(5, ["C2"])]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bag"]


class _InterruptedSequence(HumanEvaSequence):
    """A real sequence whose third frame is interrupted (as Ctrl-C or a crash would)."""

    exc: BaseException = KeyboardInterrupt()

    def frame_set(self, frame):
        if frame == 3:
            raise self.exc
        return super().frame_set(frame)


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), RuntimeError("not skippable")])
def test_interrupted_conversion_leaves_no_bag_and_no_temp_dir(tree, tmp_path, exc):
    root, _ = tree
    seq = _InterruptedSequence(root, "S2", "Combo", 1)
    seq.exc = exc
    with pytest.raises(type(exc)):
        convert_sequence(seq, tmp_path / "bag", step=1, progress=False)
    assert list(tmp_path.iterdir()) == []


def test_missing_cal_is_named_and_writes_no_bag(tree, tmp_path, capsys):
    root, _ = tree
    broken = tmp_path / "broken"
    _make_tree(broken, np.random.default_rng(1))
    (broken / "S2" / "Calibration_Data" / "C2.cal").unlink()
    out = tmp_path / "bag"
    assert _convert(broken, out) == 2
    assert "C2.cal" in capsys.readouterr().err
    assert not out.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken"]


def test_unreadable_frame_is_skipped_counted_and_reported(tmp_path, capsys, caplog):
    root = tmp_path / "tree"
    images = _make_tree(root, np.random.default_rng(3))
    (root / "S2" / "Image_Data" / "Combo_1_(C2)" / "img_0004.png").write_bytes(b"not a png")
    out = tmp_path / "bag"
    assert _convert(root, out, "--step", "3") == 0
    err = capsys.readouterr().err
    assert "1 skipped" in err and "skipped frames (unreadable images): [4]" in err
    (warning,) = [r for r in caplog.records if "skipped" in r.getMessage()]
    assert "frame 4 skipped" in warning.getMessage() and "img_0004.png" in warning.getMessage()
    with BagReader(out) as r:
        frames = [fs.frame for fs in r.frame_sets()]
        assert (r.custom_data["frames_skipped"], r.custom_json("skipped_frames")) == ("1", [4])
        assert r.custom_data["frames_written"] == "2"
        fs7 = list(r.frame_sets(["C1"]))[-1]
    assert frames == [1, 7]
    np.testing.assert_array_equal(fs7.views[0].image, images[("C1", 7)])


def test_frame_selection_helpers():
    ids = list(range(1, 21))
    assert select_frames(ids, 3) == [1, 4, 7, 10, 13, 16, 19]
    assert select_frames(ids, 2, first=5, last=10) == [5, 7, 9]
    assert parse_frame_range("5:") == (5, None) and parse_frame_range(":9") == (None, 9)
    with pytest.raises(ValueError, match="no frames in 30..40"):
        select_frames(ids, 1, 30, 40)
    with pytest.raises(ValueError, match="last frame 2 before first 5"):
        parse_frame_range("5:2")
    with pytest.raises(ValueError, match="step must be >= 1"):
        select_frames(ids, 0)


def test_synthetic_sequence_ground_truth_round_trip(tmp_path):
    """A tiny synthetic sequence (real mocap files) -> /ground_truth/joints -> reader."""
    rig = RigSpec(n_cameras=2, width=164, height=122, focal_px=191.0)
    result = write_sequence(load_clip("cmu_02_01_walk"), tmp_path / "synth",
                            SynthParams(seconds=0.1, rig=rig, n_background=1),
                            np.random.default_rng(0))
    out = tmp_path / "bag"
    assert _convert(tmp_path / "synth", out, "--step", "2") == 0
    sequence = HumanEvaSequence(tmp_path / "synth", "S2", "Combo", 1)
    with BagReader(out) as r:
        sets = list(r.frame_sets())
        by_stamp = r.ground_truth()
        assert r.custom_json("joint_order") == list(JOINT_NAMES)
        assert r.topics[tp.GROUND_TRUTH_JOINTS] == (tp.POSE_ARRAY_TYPE, 3)
        assert r.custom_data["ground_truth_frames"] == "3"
    assert [fs.frame for fs in sets] == [1, 3, 5]
    for fs in sets:
        direct = sequence.frame_set(fs.frame)
        assert fs.stamp_ns - tp.HUMANEVA_EPOCH_NS == direct.stamp_ns  # same (F-1)/60 s
        want = direct.ground_truth
        np.testing.assert_array_equal(fs.ground_truth, want)
        np.testing.assert_array_equal(by_stamp[fs.stamp_ns], want)
        # the joints the synthetic construction targets (head excepted), in metres
        np.testing.assert_allclose(fs.ground_truth[:14], result.targets_m[fs.frame - 1][:14],
                                   atol=1e-6)
        for v in fs.views:
            np.testing.assert_array_equal(v.image, direct.view(v.name).image)
