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
    assert summary["n_frames"] == 5 and summary["background"] == "recorded"
    assert summary["cameras"] == ["C1", "C2", "C3", "C4"]
    frames = summary["frames"]
    assert frames[0]["error_3d_mm"] < 15               # the fitted initial pose
    assert all(f["error_3d_mm"] < 200 for f in frames)
    assert set(frames[1]["error_2d_px"]) == {"C1", "C2", "C3", "C4"}
    assert frames[1]["evaluations"] == {"part": 310, "body": 31}
    assert summary["mean_error_3d_mm"] == pytest.approx(
        np.mean([f["error_3d_mm"] for f in frames[1:]]))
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
    assert list(msg.name) == rep155.joint_names("b1") and len(msg.position) == 24


def test_track_reports_bad_input(bag, tmp_path, capsys):
    assert main(["track", str(bag), "--cameras", "C9", "--quiet"]) == 2
    assert "C9" in capsys.readouterr().err
    bad = tmp_path / "pose.npy"
    np.save(bad, np.zeros((3, 3)))
    assert main(["track", str(bag), "--init", str(bad), "--quiet"]) == 2
    assert "pose.npy" in capsys.readouterr().err
