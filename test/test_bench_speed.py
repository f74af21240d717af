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

"""hppf bench speed: the JSON document of a tiny real run, the baseline wrapper, targets.

Timings are printed, never asserted (they depend on the machine and its load).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from hppf_ros.bench import machine, report, speed
from hppf_ros.bench.run import open_sequence, track, tracking_frames
from hppf_ros.cli import main
from hppf_ros.config import FilterConfig, TrackerConfig
from hppf_ros.data.synth.cache import default_sequence
from hppf_ros.estimate import TIMING_STAGES
from hppf_ros.filters import evaluations_per_frame
from hppf_ros.filters.refine import refine_evaluations


@pytest.fixture(scope="module")
def tiny_result():
    # real subprocesses: one configuration and the unbatched baseline, two frames each
    return speed.run_speed([12], [1], ["hppf"], frames=2, baseline_frames=1,
                           log=lambda m: None)


def test_speed_json_shape(tiny_result):
    r = tiny_result
    assert set(r) == {"machine", "results", "baseline", "warm_up", "paper", "targets"}
    # the warm-up compiles the threaded loops too: 64 particles, the one camera asked for
    assert (r["warm_up"]["particles"], r["warm_up"]["cameras"]) == (64, 1)
    assert r["warm_up"]["peak_rss_mb"] > 50
    assert r["machine"]["cpu_count"] >= 1 and r["machine"]["numpy"] == np.__version__
    (row,) = r["results"]
    assert (row["particles"], row["cameras"], row["algorithm"]) == (12, 1, "hppf")
    assert row["frames"] == 2 and row["frames_timed"] == 2
    assert set(row["stages_ms"]) == set(TIMING_STAGES)
    for stage in TIMING_STAGES:
        st = row["stages_ms"][stage]
        assert 0 <= st["median"] <= st["p95"] + 1e-9
    assert row["stages_ms"]["total"]["median"] == pytest.approx(row["median_ms"])
    # the stages add up to (at most) the total
    parts = sum(row["stages_ms"][s]["mean"] for s in TIMING_STAGES if s != "total")
    assert parts <= row["stages_ms"]["total"]["mean"] * 1.01
    # the filter's spend at 12 particles (the budget module) + the tracker's own 10 + 1
    spend = evaluations_per_frame("hppf", 12) + refine_evaluations(FilterConfig())
    assert row["evaluations_per_frame"] == {"part": spend.part, "body": spend.body}
    assert row["evaluations_per_s"] > 0 and row["peak_rss_mb"] > 50
    base = r["baseline"]
    assert base["unbatched"] and (base["particles"], base["cameras"]) == (200, 4)
    assert base["frames"] == 1
    assert r["paper"]["ms_per_frame_200x4"] == 13000.0
    # 200 x 4 and 1000 x 4 were not measured: reported as such, not as met
    assert r["targets"]["median_ms_200x4"]["met"] is None
    assert r["targets"]["median_ms_1000x4"]["met"] is None
    assert r["targets"]["peak_rss_mb"]["measured"] == row["peak_rss_mb"]
    # met or not is the measurement's (numba compiling on a fresh clone's first run can
    # take the 12-particle process past the bound), judged against the 500 MB
    assert r["targets"]["peak_rss_mb"]["target"] == 500.0
    assert r["targets"]["peak_rss_mb"]["met"] == (row["peak_rss_mb"] <= 500.0)
    json.dumps(r)   # JSON-ready
    print(report.speed_text_table(r))
    print(f"baseline 200x4 unbatched: {base['median_ms']:.0f} ms/frame")


def test_ratios_and_targets_from_results():
    stages = {s: {"median": 10.0, "p95": 12.0, "mean": 10.0} for s in TIMING_STAGES}
    results = [
        {"particles": 200, "cameras": 4, "algorithm": "hppf", "median_ms": 25.0,
         "stages_ms": stages, "peak_rss_mb": 300.0},
        {"particles": 1000, "cameras": 4, "algorithm": "hppf", "median_ms": 250.0,
         "stages_ms": stages, "peak_rss_mb": 1600.0},
    ]
    base_stages = dict(stages, likelihood={"median": 400.0, "p95": 400.0, "mean": 400.0})
    baseline = {"particles": 200, "cameras": 4, "algorithm": "hppf", "median_ms": 800.0,
                "stages_ms": base_stages}
    speed.add_ratios(results, baseline)
    assert results[0]["speedup_vs_baseline"] == 32.0
    assert results[0]["likelihood_speedup_vs_baseline"] == 40.0
    assert "speedup_vs_baseline" not in results[1]
    assert results[0]["speedup_vs_paper"] == 520.0          # 13 s / 25 ms
    assert results[1]["paper_ms"] == 65000.0
    t = speed.targets(results)
    # issue 14's goals: 28 ms at 200 x 4, 80 ms at 1000 x 4, at most 500 MB
    assert t["median_ms_200x4"] == {"target": 28.0, "measured": 25.0, "met": True}
    assert t["median_ms_1000x4"] == {"target": 80.0, "measured": 250.0, "met": False}
    assert t["peak_rss_mb"]["measured"] == 1600.0 and t["peak_rss_mb"]["met"] is False
    assert speed.targets([dict(results[0], peak_rss_mb=500.0)])["peak_rss_mb"]["met"] is True
    md = report.speed_markdown({"machine": {}, "results": [
        dict(r, p95_ms=50.0, evaluations_per_s=1.0) for r in results], "baseline": None,
        "targets": t})
    assert "| hppf | 200 | 4 | 25.0 | 50.0 |" in md
    # the report's limits are the JSON's: they once said 50 / 200 ms and 1536 MB while
    # the JSON judged against 28 / 80 / 500 (39 ms was reported "<= 50 ms: not met")
    assert "| median at 200 particles x 4 cameras (hppf) | ≤ 28 ms | 25.0 | **met** |" in md
    assert "| median at 1000 particles x 4 cameras (hppf) | ≤ 80 ms | 250.0 | **not met** |" in md
    assert "| peak resident memory, any configuration | ≤ 500 MB | 1600 | **not met** |" in md


def test_unbatched_likelihood_gives_the_batched_numbers():
    seq = open_sequence(default_sequence(), cameras=["C1", "C2"])
    frames = tracking_frames(seq, 1)
    captured = {}
    track(seq, TrackerConfig(particles=8), frames,
          prepare=lambda t: captured.setdefault("lik", t.filter.likelihood))
    lik = captured["lik"]
    rng = np.random.default_rng(3)
    particles = np.repeat(lik_pose(seq, frames)[None], 6, axis=0)
    particles[:, 3:] += rng.normal(0, 0.05, (6, particles.shape[1] - 3))
    slow = speed.UnbatchedLikelihood(lik)
    for name in ("log_global", "log_parts"):
        args = (particles,) if name == "log_global" else (particles, np.arange(10))
        fast_v = np.asarray(getattr(lik, name)(*args))
        slow_v = np.asarray(getattr(slow, name)(*args))
        assert slow_v.shape == fast_v.shape
        np.testing.assert_allclose(slow_v, fast_v, rtol=1e-4, atol=1e-4)
    # the particles differ, so the per-particle values differ: the comparison is not trivial
    assert np.ptp(np.asarray(lik.log_global(particles))) > 0


def lik_pose(seq, frames):
    from hppf_ros.model.fit import fit_pose, fit_shape

    gt = seq.frame_set(frames[0]).ground_truth
    return fit_pose(gt, fit_shape(gt[None]))


def test_cli_rejects_bad_lists(capsys):
    with pytest.raises(SystemExit):
        main(["bench", "speed", "--particles", "100,x"])
    assert "comma-separated integers" in capsys.readouterr().err
    assert main(["bench", "speed", "--algorithm", "pf", "--frames", "1"]) == 2


def test_peak_rss_is_the_processs_own_not_its_parents():
    # the parent holds 400 MB more; a child's ru_maxrss would carry it over its exec
    ballast = np.ones(400 * 2**20 // 8)
    code = "from hppf_ros.bench.machine import peak_rss_mb; print(peak_rss_mb())"
    child = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           check=True)
    own = machine.peak_rss_mb()
    assert own >= 400 * ballast[-1] and machine.peak_rss_mb(os.getpid()) >= own
    assert 5 < float(child.stdout) < 200
    done = subprocess.Popen([sys.executable, "-c", "pass"])
    done.wait()     # reaped: its /proc entry is gone
    assert machine.peak_rss_mb(done.pid) is None


def test_memory_by_kind_adds_up_to_the_resident_set():
    ballast = np.ones(100 * 2**20 // 8)  # 100 MB of anonymous memory, touched
    mem = machine.memory_mb()
    assert set(mem) == set(machine.MEMORY_FIELDS)
    assert mem["RssAnon"] >= 100 * ballast[-1] and mem["VmHWM"] >= mem["VmRSS"]
    parts = mem["RssAnon"] + mem["RssFile"] + mem["RssShmem"]
    assert abs(parts - mem["VmRSS"]) <= 0.2  # the kernel's sum, rounded per part
    done = subprocess.Popen([sys.executable, "-c", "pass"])
    done.wait()
    assert machine.memory_mb(done.pid) is None


def test_releasing_sequence_drops_only_the_images_already_tracked():
    sequence = open_sequence(default_sequence())
    released = speed.ReleasingSequence(sequence)
    assert released.camera_names == sequence.camera_names
    first, second = (released.frame_set(f) for f in sequence.frame_ids[:2])
    assert all(v.image.size == 0 for v in first.views)           # its step has run
    assert [v.name for v in first.views] == sequence.camera_names  # names, cameras kept
    assert first.ground_truth is not None
    want = sequence.frame_set(sequence.frame_ids[1])
    for got, ref in zip(second.views, want.views, strict=True):
        np.testing.assert_array_equal(got.image, ref.image)         # the last one intact
