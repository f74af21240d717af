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

"""``hppf track`` end to end: a converted synthetic bag in, a result bag and JSON out."""

from __future__ import annotations

import json

import numpy as np
import pytest

from hppf_ros import rep155
from hppf_ros.cli import main
from hppf_ros.data.bag.humaneva2bag import convert_sequence
from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.humaneva import HumanEvaSequence
from hppf_ros.data.messages import header_stamp_ns, pose_array_to_joints
from hppf_ros.data.synth.cache import default_sequence


def src_ground_truth(path):
    with BagReader(path) as src:
        return src.ground_truth()


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    seq = HumanEvaSequence(default_sequence(), "S2", "Combo", 1)
    out = tmp_path_factory.mktemp("bags") / "walk.bag"
    convert_sequence(seq, out, step=3, first=1, last=13, progress=False)   # 5 frame sets
    return out


def test_track_writes_result_bag_and_summary(bag, tmp_path):
    out, js = tmp_path / "result.bag", tmp_path / "summary.json"
    rc = main(["track", str(bag), "--particles", "30", "--seed", "3", "--out", str(out),
               "--json", str(js), "--quiet", "--body-id", "b1"])
    assert rc == 0
    summary = json.loads(js.read_text())
    assert summary["frame_sets"] == 5 and summary["background"] == "recorded"
    assert summary["cameras"] == ["C1", "C2", "C3", "C4"]
    steps = summary["steps"]
    assert [s["event"] for s in steps] == ["initialised"] + ["tracked"] * 4
    assert summary["initialisations"] == 1 and summary["track_losses"] == 0
    assert summary["frames"] == 4                      # the initial pose is not scored
    assert all(e < 200 for e in summary["per_frame_3d_mm"])
    assert set(summary["error_2d_px_per_camera"]) == {"C1", "C2", "C3", "C4"}
    # 30 particles x (10 parts + the level-1 thighs) + the refinement's 34 poses x 10 parts
    assert steps[1]["evaluations"] == {"part": 700, "body": 64}
    assert summary["evaluations_per_frame"] == {"part": 700, "body": 64}
    assert summary["error_3d_abs_mm"] == pytest.approx(
        np.mean(summary["per_frame_3d_mm"]), abs=1e-3)
    assert {"observation", "likelihood", "total"} <= set(summary["mean_timings_ms"])
    with BagReader(bag) as src:
        stamps = sorted({header_stamp_ns(m) for _, _, m in src.messages(["/C1/image_raw"])})
    with BagReader(out) as res:
        joints = list(res.messages(["/hppf_tracker/joints"]))
        states = list(res.messages([rep155.joint_states_topic("b1")]))
    assert [header_stamp_ns(m) for _, _, m in joints] == stamps
    assert [t for _, t, _ in states] == stamps
    first = pose_array_to_joints(joints[0][2], "/hppf_tracker/joints")
    gt = next(iter(src_ground_truth(bag).values()))
    assert np.linalg.norm(first - gt, axis=1).mean() < 0.015     # the fitted initial pose
    msg = states[-1][2]
    assert list(msg.name) == rep155.joint_names("b1") and len(msg.position) == len(msg.name)


def test_track_reports_bad_input(bag, tmp_path, capsys):
    assert main(["track", str(bag), "--cameras", "C9", "--quiet"]) == 2
    assert "C9" in capsys.readouterr().err
    bad = tmp_path / "pose.npy"
    np.save(bad, np.zeros((3, 3)))
    assert main(["track", str(bag), "--init", str(bad), "--quiet"]) == 2
    assert "pose.npy" in capsys.readouterr().err


def test_track_reports_a_damaged_bag_and_skips_its_frame_sets(bag, tmp_path, capsys):
    import shutil

    damaged = tmp_path / "damaged.bag"
    shutil.copytree(bag, damaged)
    (mcap,) = damaged.glob("*.mcap")
    data = bytearray(mcap.read_bytes())
    middle = len(data) * 4 // 5       # in the frame sets (the background frames come first)
    data[middle:middle + 200_000] = np.random.default_rng(0).integers(
        0, 256, 200_000, dtype=np.uint8).tobytes()
    mcap.write_bytes(bytes(data))
    js = tmp_path / "damaged.json"
    assert main(["track", str(damaged), "--particles", "20", "--json", str(js),
                 "--quiet"]) == 0
    summary = json.loads(js.read_text())
    assert summary["damaged_regions"] and summary["frame_sets_damaged"] >= 1
    assert summary["frame_sets"] == 5 - summary["frame_sets_damaged"]
    assert "damaged region" in capsys.readouterr().out


def _track_joints(bag, out, *extra):
    """``hppf track`` (3 frame sets, 30 particles): (joints per frame set, summary)."""
    js = out.with_suffix(".json")
    assert main(["track", str(bag), "--particles", "30", "--seed", "3", "--frames", "3",
                 "--out", str(out), "--json", str(js), "--quiet", *extra]) == 0
    with BagReader(out) as res:
        joints = [pose_array_to_joints(m, "j") for _, _, m in
                  res.messages(["/hppf_tracker/joints"])]
    return np.stack(joints), json.loads(js.read_text())


def test_track_uses_the_bags_background_frames_first(bag, tmp_path):
    root = default_sequence()
    seq = HumanEvaSequence(root, "S2", "Combo", 1)
    bare, few = tmp_path / "bare.bag", tmp_path / "few.bag"
    convert_sequence(seq, bare, step=3, first=1, last=7, progress=False, background_frames=0)
    convert_sequence(seq, few, step=3, first=1, last=7, progress=False, background_frames=3)
    with BagReader(bag) as b:
        carried = b.backgrounds()
    assert {c: len(f) for c, f in carried.items()} == {c: 10 for c in seq.camera_names}
    for cam in seq.camera_names:   # all of the tree's frames, so both models are the same
        np.testing.assert_array_equal(np.stack(carried[cam]), np.stack(list(seq.background(cam))))

    from_bag, s_bag = _track_joints(bag, tmp_path / "a")
    from_root, s_root = _track_joints(bare, tmp_path / "b", "--background", str(root))
    from_source, s_source = _track_joints(bare, tmp_path / "c")
    adaptive, s_adaptive = _track_joints(bag, tmp_path / "d", "--adaptive-background")
    cams = seq.camera_names
    assert s_bag["background_sources"] == dict.fromkeys(cams, "bag")
    assert s_root["background_sources"] == dict.fromkeys(cams, "--background")
    assert s_source["background_sources"] == dict.fromkeys(cams, "source_root")
    assert s_adaptive["background_sources"] == dict.fromkeys(cams, "adaptive")
    assert s_adaptive["background"] == "adaptive" and s_bag["background"] == "recorded"
    np.testing.assert_array_equal(from_bag, from_root)
    np.testing.assert_array_equal(from_bag, from_source)
    assert np.abs(from_bag[1:] - adaptive[1:]).max() > 1e-6   # the model matters

    # The bag's 3 frames win over the tree's 10 given with --background.
    few_root, s_few = _track_joints(few, tmp_path / "e", "--background", str(root))
    few_alone, _ = _track_joints(few, tmp_path / "f")
    assert s_few["background_sources"] == dict.fromkeys(cams, "bag")
    np.testing.assert_array_equal(few_root, few_alone)
