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

"""``hppf bench node``: the tracker node's throughput against ``hppf track``, on one bag.

In one run, on the demo's bag (the default synthetic walk, four 656x490 cameras, the
first ``frames`` frame sets): ``hppf track`` (frame sets per second of its wall time), then
the installed ``tracker_node`` fed by ``bag_player --lockstep`` (estimates per second
received by a recorder over real DDS, between the first and the last), their ratio, then
a live replay (``bag_player --rate 1 --clock``, the node on ``use_sim_time``, so the
latency the node reports runs from the images' header stamps on the bag's clock; looped
for ``live_s``): frame sets processed per second, the node's ``first_estimate_s`` and
``latency_ms.p50/p95`` from its last ``/diagnostics``, and the node's peak RSS
(``VmHWM``) in each run. The machine is shared: repeat and quote ranges (``--repeat``).
"""

from __future__ import annotations

import json
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from hppf_ros.bench.machine import machine_info

#: A live replay starts this long after the node (its start-up and warm-up are done) [s].
LIVE_START_S = 6.0
#: A lock-step player's rate that leaves no bag-time pacing between an answer and the next
#: frame set (50 ms of bag time become 0.05 ms).
UNPACED_RATE = 1000.0
#: The player's ``/clock`` rate in live runs [Hz]: the latency's resolution is its period.
CLOCK_HZ = 200.0


def _peak_rss_mb(pid: int) -> float | None:
    """``VmHWM`` of a running process [MB] (None once it is gone)."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return round(int(line.split()[1]) / 1024.0, 1)
    except OSError:
        return None
    return None


def track_rate(bag: Path, params: Path) -> dict[str, Any]:
    """``hppf track`` on ``bag`` with the node's params file: frame sets per wall second."""
    from hppf_ros.demo import console_script

    with tempfile.TemporaryDirectory(prefix="hppf-bench-node-") as tmp:
        summary = Path(tmp) / "summary.json"
        run = subprocess.run([*console_script("hppf"), "track", str(bag), "--config",
                              str(params), "--out", str(Path(tmp) / "out"), "--json",
                              str(summary), "--quiet"], capture_output=True, text=True,
                             check=False)
        if run.returncode != 0:
            raise RuntimeError(f"hppf track failed: {run.stderr[-2000:]}")
        s = json.loads(summary.read_text())
    return {"fps": s["frame_sets"] / s["wall_seconds"], "median_ms": s["median_ms"],
            "frame_sets": s["frame_sets"], "error_3d_abs_mm": s["error_3d_abs_mm"]}


def node_run(bag: Path, params: Path, cameras: list[str], stamps: list[int],
             lockstep: bool, live_s: float = 10.0, timeout_s: float = 600.0,
             rate: float = 1.0) -> dict[str, Any]:
    """The node fed by ``bag_player``: lock-step once, or live (rate 1, ``/clock``) looped.

    Live, the bag loops for ``live_s`` seconds (the default walk lasts 2 s; every pass is one
    cheap re-initialisation, ``restarts``), and the rate is the node's processed frame sets
    per second from its first estimate to the end, from its ``/diagnostics``.
    ``node_log_tail``: the node's last log lines when it answered nothing. ``rate``: the
    lock-step player's rate; after each answer the player still paces the next frame set
    by bag time (one frame interval at rate 1), which ``UNPACED_RATE`` takes out.
    """
    from hppf_ros.demo import (
        DiagnosticsListener,
        _ros_environment,
        _stop,
        console_script,
        start_recorder,
    )

    env = _ros_environment()
    recorder = start_recorder([], [], print)
    listener = DiagnosticsListener()
    node_args = ["--ros-args", "--params-file", str(params), "-p", "diagnostics_period_s:=0.2"]
    if not lockstep:  # a live camera set is known up front: no discovery second
        node_args += ["-p", "use_sim_time:=true", "-p", f"cameras:=[{','.join(cameras)}]"]
    log_file = tempfile.TemporaryFile(mode="w+")  # noqa: SIM115 - closed below
    node = subprocess.Popen([*console_script("tracker_node"), *node_args], env=env,
                            stdout=log_file, stderr=subprocess.STDOUT)
    player_cmd = [*console_script("bag_player"), str(bag)]
    rss: float | None = None
    try:
        if lockstep:
            player = subprocess.run([*player_cmd, "--lockstep", "--rate", str(rate)], env=env,
                                    capture_output=True,
                                    text=True, timeout=timeout_s, check=False)
            if player.returncode != 0:
                raise RuntimeError(f"bag_player failed: {player.stderr[-2000:]}")
            recorder.wait_for(stamps, 10.0)
        else:
            time.sleep(LIVE_START_S)  # the node is up and warm, as it is for a live camera
            looping = subprocess.Popen([*player_cmd, "--clock", str(CLOCK_HZ), "--loop"],
                                       env=env, stdout=subprocess.DEVNULL,
                                       stderr=subprocess.DEVNULL)
            time.sleep(live_s)
            _stop(looping, "bag_player", print)
        time.sleep(1.5)  # the node's last steps and a /diagnostics after them
        rss = _peak_rss_mb(node.pid)
        diag = dict(listener.last)
        history = list(listener.history)
        number = listener.number
    finally:
        _stop(node, "tracker_node", print)
        listener.stop()
        recorder.stop()
    log_file.seek(0)
    node_log = log_file.read().splitlines()
    log_file.close()

    if lockstep:
        times = sorted(recorder.arrivals.values())
        answered = len(times)
        fps = (answered - 1) / (times[-1] - times[0]) if answered > 1 else None
    else:
        done = [(t, int(v["frame_sets.processed"])) for t, v in history]
        started = [(t, n) for t, n in done if n > 0]
        answered = done[-1][1] if done else 0
        fps = ((started[-1][1] - started[0][1]) / (started[-1][0] - started[0][0])
               if len(started) > 1 and started[-1][0] > started[0][0] else None)
    return {"answered": answered, "of": len(stamps), "fps": fps,
            "first_estimate_s": number("first_estimate_s"),
            "latency_ms": {k: number(f"latency_ms.{k}") for k in ("p50", "p95", "max")},
            "latency_from": diag.get("latency_ms.from"),
            "dropped": number("frame_sets.dropped"),
            "initialisations": number("initialisations"), "restarts": number("restarts"),
            "backgrounds": {k: v for k, v in diag.items() if k.startswith("background.")},
            "peak_rss_mb": rss,
            "node_log_tail": node_log[-15:] if answered == 0 else []}


def run_node_bench(frames: int = 40, repeat: int = 1, live: bool = True,
                   cache_dir: Path | None = None) -> dict[str, Any]:
    """Every measurement of the module docstring, ``repeat`` times on one bag."""
    from hppf_ros.data.bag.reader import BagReader
    from hppf_ros.data.synth.cache import default_sequence
    from hppf_ros.demo import convert, node_parameters

    root = default_sequence(cache_dir)
    runs = []
    with tempfile.TemporaryDirectory(prefix="hppf-bench-node-") as tmp:
        bag = Path(tmp) / "bag"
        convert(root, bag, frames)
        with BagReader(bag) as reader:
            stamps = sorted(reader.ground_truth())
            cameras = list(dict(reader.cameras))
        params = node_parameters(cameras, Path(tmp) / "node.yaml")
        for _ in range(repeat):
            run: dict[str, Any] = {
                "track": track_rate(bag, params),
                "lockstep": node_run(bag, params, cameras, stamps, True),
                "lockstep_unpaced": node_run(bag, params, cameras, stamps, True,
                                             rate=UNPACED_RATE)}
            for key in ("lockstep", "lockstep_unpaced"):
                node_fps = run[key]["fps"]
                run[f"ratio_{key}"] = (None if node_fps is None
                                       else node_fps / run["track"]["fps"])
            if live:
                run["live"] = node_run(bag, params, cameras, stamps, False)
            runs.append(run)
    return {"frames": len(stamps), "cameras": cameras, "runs": runs, "machine": machine_info()}


def text(result: dict[str, Any]) -> str:
    """One line per run: the rates, the ratio, latency and memory."""
    lines = []
    for i, r in enumerate(result["runs"]):
        lock, track = r["lockstep"], r["track"]
        unpaced = r["lockstep_unpaced"]
        line = (f"run {i}: hppf track {track['fps']:.2f} fps ({track['median_ms']:.0f} ms "
                f"median), node lock-step {lock['fps'] or 0:.2f} fps (ratio "
                f"{r['ratio_lockstep'] or 0:.2f}), unpaced {unpaced['fps'] or 0:.2f} fps "
                f"(ratio {r['ratio_lockstep_unpaced'] or 0:.2f}), node peak RSS "
                f"{lock['peak_rss_mb']} MB")
        live = r.get("live")
        if live:
            lat = live["latency_ms"]
            line += (f"; live {live['fps'] or 0:.2f} fps ({live['answered']}/{live['of']}), "
                     f"first estimate {live['first_estimate_s']} s, latency p50 {lat['p50']} "
                     f"/ p95 {lat['p95']} ms ({live['latency_from']}), peak RSS "
                     f"{live['peak_rss_mb']} MB")
        lines.append(line)
    return "\n".join(lines)
