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

"""hppf bench init --quick: a start without ground truth locks, an empty room stays empty.

The quick run is real: the installed ``hppf`` script, the default synthetic walk with its
ground truth taken off, detection and the 200-particle tracker, and an empty room rendered
by ``hppf synth``'s absence. Its numbers are asserted, not its time.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hppf_ros.bench import init


def _hppf() -> str:
    script = Path(sys.executable).with_name("hppf")
    return str(script) if script.is_file() else shutil.which("hppf")


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("init")
    proc = subprocess.run([_hppf(), "bench", "init", "--quick", "--json", str(out / "i.json"),
                           "--markdown", str(out / "i.md")],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads((out / "i.json").read_text()), (out / "i.md").read_text(), proc.stdout


def test_quick_start_locks_within_k_without_ground_truth(quick):
    result, _, _ = quick
    start = next(r for r in result["runs"] if r["kind"] == "start")
    print({k: start[k] for k in ("per_frame_mm", "gt_per_frame_mm", "events")})
    assert result["mode"] == "quick" and start["sequence"] == "walking"
    assert len(start["frames"]) == len(start["per_frame_mm"]) == init.QUICK_FRAME_SETS
    # the session found the body itself: skipped frame sets while the person had not yet
    # moved far enough to show their heading (at most 2), then initialised by detection
    first = start["events"].index("initialised")
    assert first == start["heading_waits"] <= 2
    assert set(start["events"][:first]) <= {"skipped"} and start["initialisations"] >= 1
    assert len(start["detection_s"]) >= 1 and min(start["detection_s"]) > 0
    assert start["locked"] and 1 <= start["frame_sets_to_lock"] <= init.LOCK_WITHIN
    errors = np.array(start["per_frame_mm"], float)
    assert errors[start["frame_sets_to_lock"] - 1] < init.LOCK_MM
    assert not np.any(errors[:start["frame_sets_to_lock"] - 1] < init.LOCK_MM)  # NaN: none
    # the reference run started at the ground truth: no error at its init frame, then real
    gt = start["gt_per_frame_mm"]
    assert gt[0] is None and all(0 < e < init.LOCK_MM for e in gt[1:])
    after = slice(start["frame_sets_to_lock"], None)
    assert start["error_after_lock_mm"] == pytest.approx(np.mean(errors[after]), abs=0.01)
    assert start["error_ratio"] == pytest.approx(
        start["error_after_lock_mm"] / start["gt_error_after_lock_mm"], rel=1e-3)


def test_quick_empty_room_has_no_false_detection(quick):
    result, _, _ = quick
    empty = next(r for r in result["runs"] if r["kind"] == "empty")
    frames = round(init.QUICK_EMPTY_SECONDS * 60)
    assert empty["frame_sets"] == frames == len(empty["frames"])
    assert empty["false_detections"] == 0 and empty["frame_sets_with_estimate"] == 0
    assert len(empty["empty_detection_s"]) == frames and not empty["detection_s"]  # all searched
    assert result["summary"]["empty"]["false_detections"] == 0


def test_quick_summary_goals_and_markdown(quick):
    result, md, stdout = quick
    s = result["summary"]
    assert s["start"]["cases"] == 1 and s["start"]["lock_rate"] == 1.0
    assert s["return"]["cases"] == 0 and s["return"]["reacquire_rate"] is None
    start = next(r for r in result["runs"] if r["kind"] == "start")
    assert s["detection"]["attempts"] == len(start["detection_s"])
    assert s["detection_empty"]["attempts"] == 24
    names = [g["goal"] for g in result["goals"]]
    assert len(names) == 4 and names[0].startswith("lock (< 100 mm) within 5")
    assert result["goals"][0]["met"] is True
    assert "0 over 24 frame sets" in result["goals"][2]["reached"]
    assert not result["goals"][2]["met"]        # 24 < 200 frame sets: the quick run is short
    assert "| walking | 1 | 1.0 |" in md and md.rstrip().endswith("<!-- written by hppf_ros -->")
    assert stdout.count("goal: ") == 4


def test_lock_index_is_the_first_error_below_the_threshold():
    errors = np.array([np.nan, 130.0, 100.0, 99.9, 40.0, 120.0])
    assert init.lock_index(errors) == 3
    assert init.lock_index(errors, 4) == 4
    assert init.lock_index(errors[:3]) is None


def test_bad_arguments_and_foreign_outputs_are_refused(tmp_path):
    proc = subprocess.run([_hppf(), "bench", "init", "--seeds", "0"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert proc.stderr.strip().splitlines() == [
        "hppf bench init: error: --seeds, --starts and --jobs must be >= 1 (got 0, 3, 1)"]
    foreign = tmp_path / "mine.json"
    foreign.write_text("{}\n")
    proc = subprocess.run([_hppf(), "bench", "init", "--quick", "--json", str(foreign),
                           "--force"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert "refusing to replace a file that hppf_ros did not write" in proc.stderr
    assert foreign.read_text() == "{}\n"
