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

"""hppf demo: a real end-to-end smoke run (installed tracker_node + bag_player over DDS,
3 tracked frame sets) and the summary/report writers on known numbers."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import yaml

from hppf_ros import demo
from hppf_ros.camera import Camera
from hppf_ros.cli import main


def test_demo_smoke_through_the_node(tmp_path, capsys):
    report = tmp_path / "report"
    assert main(["demo", "--report", str(report), "--frames", "3", "--timeout", "240"]) == 0
    out = capsys.readouterr().out
    assert "tracked 3 frame sets through tracker_node over DDS" in out
    doc = json.loads((report / "demo.json").read_text())
    s = doc["summary"]
    assert s["frames"] == 3 and len(s["per_frame_3d_mm"]) == 3
    # three frames after a ground-truth start: far from lost
    assert s["error_3d_abs_mm"] < 100.0
    assert set(s["per_group_3d_mm"]) == {"torso", "arms", "legs"}
    assert doc["facts"]["node_command"].endswith("tracker_node")
    md = (report / "demo.md").read_text()
    assert "| torso |" in md and "frames per second" in md
    for name in ("error_over_time", "skeleton_3d", "overlay_C1", "overlay_C2", "overlay_C3",
                 "overlay_C4"):
        img = cv2.imread(str(report / f"{name}.png"))
        assert img is not None, name
        assert f"({name}.png)" in md
    overlay = cv2.imread(str(report / "overlay_C1.png"))
    assert overlay.shape == (490, 656, 3)
    assert not (report / "demo_bag").exists()      # the bag went to a temporary folder


def _camera() -> Camera:
    return Camera.look_at("C1", np.array([0.0, -5.0, 1.5]), np.array([0.0, 0.0, 1.0]),
                          656, 490, fx=500.0, fy=500.0, cx=328.0, cy=245.0)


def test_summarise_and_report_on_known_numbers(tmp_path):
    rng = np.random.default_rng(0)
    base = rng.normal(0, 0.3, (15, 3)) + np.array([0.0, 0.0, 1.0])
    stamps = [1000, 2000, 3000, 4000]
    gt = {s: base + 0.01 * i for i, s in enumerate(stamps)}
    est = {s: gt[s].copy() for s in stamps}
    est[2000][2:8, 0] += 0.030          # arms 30 mm off in frame 2
    est[3000][:, 2] += 0.050            # everything 50 mm up in frame 3
    arrivals = {1000: 0.0, 2000: 1.0, 3000: 1.5, 4000: 2.0}
    s = demo.summarise(gt, est, [_camera()], arrivals)
    assert s["frames"] == 3 and s["stamps_ns"] == [2000, 3000, 4000]   # init not scored
    assert s["per_frame_3d_mm"] == pytest.approx([30 * 6 / 15, 50.0, 0.0])
    assert s["per_group_3d_mm"]["arms"] == pytest.approx((30 + 50 + 0) / 3, abs=1e-3)
    assert s["per_group_3d_mm"]["legs"] == pytest.approx(50 / 3, abs=1e-3)
    assert s["error_3d_rel_mm"] < s["error_3d_abs_mm"]   # the shift is all pelvis
    assert s["fps"] == pytest.approx(2 / 1.0)
    image = np.full((490, 656, 3), 90, np.uint8)
    facts = {"sequence": "test", "bag_frames": 4, "convert_s": 0.1, "replay_s": 1.0,
             "node_command": "tracker_node", "machine": {}, "total_s": 3.0}
    files = demo.write_report(tmp_path, s, gt, est, {"C1": {3000: image}}, 3000, facts)
    assert {f.name for f in files} == {"demo.md", "demo.json", "error_over_time.png",
                                       "overlay_C1.png", "skeleton_3d.png"}
    md = (tmp_path / "demo.md").read_text()
    assert "| arms | 26.7 |" in md and "2.00 frames per second" in md
    assert cv2.imread(str(tmp_path / "overlay_C1.png")).shape == (490, 656, 3)
    text = demo.summary_text({"summary": s, "facts": facts})
    assert "arms      26.7 mm" in text


def test_node_parameters_file(tmp_path):
    path = demo.node_parameters(["C1", "C2"], tmp_path / "p.yaml")
    p = yaml.safe_load(path.read_text())["hppf_tracker"]["ros__parameters"]
    assert p["qos_overrides"]["/C2/camera_info"] == {"subscription": {"reliability": "reliable"}}
    assert p["filter"]["lost_frames"] >= 1_000_000


def test_missing_console_script_is_named():
    with pytest.raises(demo.DemoError, match="no_such_tool_xyz.*make setup"):
        demo.console_script("no_such_tool_xyz")
