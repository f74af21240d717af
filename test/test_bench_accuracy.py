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

"""hppf bench accuracy: the quick regression bound, resuming, plans, budgets and the report.

The quick run is real (walking synthetic sequence, 10 frames, the real tracker). Its HPPF
error is bounded, not its time.
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from hppf_ros.bench import accuracy
from hppf_ros.cli import main
from hppf_ros.config import FilterConfig
from hppf_ros.filters import evaluations_per_frame
from hppf_ros.filters.refine import refine_evaluations

#: The quick run's HPPF mean 3D error (4 cameras, 200 particles, 10 frames) must stay
#: below this. Measured 47.1 mm when this bound was set (tracker of commit 58baffe; the
#: APF 74.2, the SIR 78.4 mm); the margin absorbs seed-level noise (the tracker's own
#: 30-frame seeds spread 52-68 mm), a tracker that loses the body lands far above it.
QUICK_BOUND_MM = 80.0


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    out = tmp_path_factory.mktemp("acc")
    logs: list[str] = []
    result = accuracy.run_accuracy(accuracy.quick_plan(), out, log=logs.append)
    return out, result, logs


def test_quick_regression_bound(quick):
    _out, result, _logs = quick
    cells = {(c["experiment"], c["algorithm"], c["camera_set"]): c for c in result["aggregate"]}
    hppf = cells[("particles", "hppf", "C1 C2 C3 C4")]
    print({k: (c["abs_mean"], c["px_mean"]) for k, c in cells.items()})
    assert hppf["frames"] == accuracy.QUICK_FRAMES and hppf["n_seeds"] == 1
    assert hppf["abs_mean"] < QUICK_BOUND_MM
    # two views lose depth: never better than four (the paper's table 3 direction)
    assert cells[("cameras", "hppf", "C1 C2")]["abs_mean"] > 0.8 * hppf["abs_mean"]
    # the APF got the HPPF's budget in particles x layers
    assert cells[("particles", "apf", "C1 C2 C3 C4")]["particles"] == 40
    run = next(r for r in result["runs"] if r["algorithm"] == "hppf"
               and r["camera_set"] == "C1 C2 C3 C4")
    assert len(run["per_frame_3d_mm"]) == accuracy.QUICK_FRAMES
    assert set(run["per_frame_group_3d_mm"]) == {"torso", "arms", "legs"}
    # the filter's per-frame spend (the budget module's count) + the refinement's, whose
    # scores also give the tracker's confidences
    spend = evaluations_per_frame("hppf", 200) + refine_evaluations(FilterConfig())
    assert run["evaluations_per_frame"]["part"] == spend.part == 2740
    json.dumps(result)


def test_resume_skips_journalled_runs(quick):
    out, first, _ = quick
    logs: list[str] = []
    again = accuracy.run_accuracy(accuracy.quick_plan(), out, log=logs.append)
    assert "quick: 4 runs, 4 already done" in logs[0]
    assert again["aggregate"] == first["aggregate"]
    assert len((out / "runs.jsonl").read_text().splitlines()) == 4


def test_report_files(quick, tmp_path):
    _out, result, _ = quick
    files = accuracy.write_report(result, tmp_path / "report")
    md = (tmp_path / "report" / "accuracy.md").read_text()
    assert "## Table 2: particles at equal likelihood budgets" in md
    assert "| P (budget) | HPPF | APF | SIR |" in md
    assert "## Table 3: cameras" in md and "| C1 C2 | HPPF |" in md
    assert "## Goals" in md and "≤ 30 mm" in md
    pngs = [f for f in files if f.suffix == ".png"]
    assert {p.name for p in pngs} == {"error_over_time.png", "error_per_camera_set.png"}
    for p in pngs:
        img = cv2.imread(str(p))
        assert img is not None and img.shape[0] > 100 and img.shape[1] > 100
        assert f"]({p.name})" in md


def test_full_plan_layout_and_sharing():
    plan = accuracy.full_plan(seeds=3)
    counts = {k: len(v) for k, v in plan.experiments.items()}
    assert counts == {"motion": 4 * 3 * 3, "particles": 5 * 3 * 3, "cameras": 4 * 3 * 3,
                      "sequences": 3 * 3 * 3, "imaging": 3 * 2 * 3, "long": 2 * 3,
                      "turn": 1 * 3}
    # shared runs are run once: walking HPPF at budget 200, C=80, D=3, 4 cameras is in
    # motion, particles, sequences and imaging (3 x 3 seeds extra); APF and SIR at that
    # budget in particles and sequences (2 filters x 3 seeds extra); the clean jogging and
    # punching HPPF runs in sequences and imaging (2 x 3 seeds extra)
    runs = plan.runs()
    assert len(runs) == sum(counts.values()) - 3 * 3 - 2 * 3 - 2 * 3
    # the clean runs keep the keys (and hence the journalled results) they had
    assert "walking|C1+C2+C3+C4|hppf|B200|C80|D3|s0|fNone|heldout" in {r.key for r in runs}
    assert accuracy.test_clips("walking-long")[0] == "cmu_07_01_walk"
    assert accuracy.test_clips("walking-turn") == ("cmu_07_01_walk", "cmu_07_02_walk")
    assert "walking-turn|C1+C2+C3+C4|hppf|B200|C80|D3|s2|fNone|heldout" in {
        r.key for r in plan.experiments["turn"]}
    # the turn is not in the quick subset make test runs
    assert {r.sequence for r in accuracy.quick_plan().runs()} == {"walking"}
    assert accuracy.test_clips("punching+realistic") == ("cmu_02_05_punch",)
    assert len({r.key for r in runs}) == len(runs)
    with pytest.raises(ValueError, match="seeds"):
        accuracy.full_plan(seeds=0)


def test_equal_budgets():
    spec = accuracy.RunSpec("walking", accuracy.ALL_CAMERAS, "apf", 1000)
    assert accuracy.particles_for(spec, layers=5) == 200
    assert accuracy.particles_for(accuracy.RunSpec("walking", ("C1",), "sir", 50), 5) == 50


def test_goals_from_cells():
    base = dict(sequence="walking", camera_set="C1 C2 C3 C4", budget_particles=200,
                max_frame_mm=80.0, clusters=80, length=3)
    # a motion-model-table cell (C = 20) listed first must not be taken for the goal
    cells = [dict(base, algorithm="hppf", abs_mean=90.0, frames_over_100mm=5, clusters=20),
             dict(base, algorithm="hppf", abs_mean=28.0, frames_over_100mm=0),
             dict(base, algorithm="apf", abs_mean=40.0, frames_over_100mm=2)]
    g = {x["goal"].split(",")[0]: x for x in accuracy.goals(cells)}
    assert g["mean 3D error"]["met"] and g["no frame lost (none above 100 mm)"]["met"]
    apf = g["HPPF below the APF at the same budget (walking"]
    assert apf["met"] and "+30.0%" in apf["reached"]
    cells[1]["abs_mean"] = 35.0
    g = {x["goal"].split(",")[0]: x for x in accuracy.goals(cells)}
    assert not g["mean 3D error"]["met"] and g["mean 3D error"]["gap"] == "5.0 mm"


def test_cli_unknown_experiment(capsys):
    assert main(["bench", "accuracy", "--only", "tables"]) == 2
    assert "unknown experiments ['tables']" in capsys.readouterr().err


def test_worst_stretch_and_condition_goals():
    # 60 frames at 50 mm with a 2 s (40-frame) stretch at 90 mm inside, one missing frame
    per_frame = [50.0] * 10 + [90.0] * 40 + [50.0] * 10
    per_frame[5] = None
    assert accuracy.worst_stretch_mm([{"per_frame_3d_mm": per_frame}]) == 90.0
    assert accuracy.worst_stretch_mm([{"per_frame_3d_mm": [1.0] * 39}]) is None
    cells = [dict(experiment="imaging", sequence="walking", abs_mean=40.0),
             dict(experiment="imaging", sequence="walking+realistic", abs_mean=48.0),
             dict(experiment="long", sequence="walking-long", abs_mean=44.0, frames=300,
                  worst_2s_mm=85.0)]
    g = {x["goal"]: x for x in accuracy.condition_goals(cells)}
    real = g["realistic imaging vs clean, walking (HPPF, 200, 4 cameras)"]
    assert not real["met"] and real["reached"].startswith("1.20 x") and real["gap"] == "0.05 x"
    long = g["full length vs short, walking-long (300 frames)"]
    assert long["met"] and long["reached"].startswith("1.10 x")
    stretch = g["no 2 s stretch above 80 mm, walking-long"]
    assert not stretch["met"] and stretch["gap"] == "5.0 mm"


def test_long_walk_joins_the_root_path_and_the_gait_and_stays_in_the_room():
    from hppf_ros.data.clips import concatenate_clips, load_clip, phase_start

    names, turn_deg, turn_s, match_s = accuracy.CLIP_SEQUENCES["walking-long"]
    clips = [load_clip(n) for n in names]
    joined = concatenate_clips(clips, "walking-long", turn_deg, turn_s, match_s)
    assert joined.seconds >= 15.0
    # each later walk starts where its gait goes on from the previous one's end
    starts = [0] + [phase_start(a, b, match_s) for a, b in zip(clips, clips[1:], strict=False)]
    assert all(0 <= k < match_s * 120 for k in starts)
    lengths = [c.n_frames - k for c, k in zip(clips, starts, strict=True)]
    assert joined.n_frames == sum(lengths)
    joins = np.cumsum(lengths)[:-1]
    pelvis = joined.joints15[:, 0, :2]
    step = np.linalg.norm(np.diff(pelvis, axis=0), axis=1)
    # at each join the pelvis stays put (one 120 Hz step of a walk is ~12 mm)
    assert step[joins - 1].max() < 1e-9 and step.max() < 0.05
    # and no joint jumps as at a cut: measured 80-134 mm in the join's sample against
    # 35-51 mm within a walk, and 676 mm joined without the phase search
    move = np.linalg.norm(np.diff(joined.joints15, axis=0), axis=2).max(axis=1)
    assert move[joins - 1].max() < 0.15
    cut = concatenate_clips(clips, "cut", turn_deg, turn_s)
    cut_joins = np.cumsum([c.n_frames for c in clips])[:-1]
    assert np.linalg.norm(np.diff(cut.joints15, axis=0), axis=2).max(axis=1)[
        cut_joins - 1].max() > 0.5
    # back and forth: the whole path fits a 3 x 5 m floor
    assert np.ptp(pelvis, axis=0).max() < 5.0
    # the clip's own steps are kept (turned): per-sample pelvis speed and the body's shape
    second = clips[1].joints15[starts[1]:]
    own = np.linalg.norm(np.diff(second[:, 0, :2], axis=0), axis=1)
    np.testing.assert_allclose(step[joins[0]:joins[1] - 1], own, atol=1e-9)
    width = np.linalg.norm(second[:, 8] - second[:, 11], axis=1)
    np.testing.assert_allclose(np.linalg.norm(joined.joints15[joins[0]:joins[1], 8]
                                              - joined.joints15[joins[0]:joins[1], 11],
                                              axis=1), width, atol=1e-9)
    # and the heading turns round smoothly over the first second: <= 3 deg per sample
    hips = joined.joints15[:, 8, :2] - joined.joints15[:, 11, :2]
    yaw = np.unwrap(np.arctan2(hips[:, 1], hips[:, 0]))
    turn = yaw[joins[0] + 120] - yaw[joins[0] - 1]
    own_turn = np.unwrap(np.arctan2(*(second[[0, 120], 8, :2]
                                      - second[[0, 120], 11, :2]).T[::-1]))
    assert abs(abs(turn - (own_turn[1] - own_turn[0])) - np.pi) < 1e-6
    assert np.abs(np.diff(yaw[joins[0] - 1:joins[0] + 121])).max() < np.radians(3.0)


def test_turning_walk_is_the_long_walks_first_join(tmp_path):
    from hppf_ros.data.clips import load_clip, phase_start

    turn = accuracy.joined_clip("walking-turn")
    first, second = (load_clip(n) for n in accuracy.test_clips("walking-turn"))
    # 07_01 whole (316 samples), then 07_02 from the sample that goes on with its gait
    # (72 of 329): 573 samples at 120 Hz, 4.78 s, 96 frame sets at 20 fps
    start = phase_start(first, second, accuracy.WALK_JOIN[2])
    assert (first.n_frames, second.n_frames, start) == (316, 329, 72)
    assert turn.n_frames == 573 and turn.fps == 120.0
    # the same samples as the long walk's first two clips: one way of joining for both
    long = accuracy.joined_clip("walking-long")
    np.testing.assert_array_equal(turn.joints15, long.joints15[:573])
    # the heading turns by the declared 180 degrees (besides the clip's own turning) over
    # the second after the join, and not before it
    hips = turn.joints15[:, 8, :2] - turn.joints15[:, 11, :2]
    yaw = np.unwrap(np.arctan2(hips[:, 1], hips[:, 0]))
    own = second.joints15[[start, start + 120]]
    own_hips = own[:, 8, :2] - own[:, 11, :2]
    own_turn = np.diff(np.unwrap(np.arctan2(own_hips[:, 1], own_hips[:, 0])))[0]
    assert abs(abs(yaw[316 + 120] - yaw[315] - own_turn) - np.pi) < 1e-6
    # deterministic, and cached as one file that reads back as the same clip
    path = accuracy.joined_clip_path("walking-turn", tmp_path)
    assert path == accuracy.joined_clip_path("walking-turn", tmp_path)
    assert path.name.startswith("walking-turn-")
    np.testing.assert_array_equal(load_clip(path).joints15, turn.joints15)
