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
a live replay of issue 14's case (``LIVE_SEQUENCE``, a 16 s walk played once by
``bag_player --rate 1 --clock`` into a node already up, on ``use_sim_time``, so the latency
it reports runs from the images' header stamps on the bag's clock): frame sets processed
per second, the node's ``first_estimate_s``, ``latency_ms.p50/p95`` and ``step_ms`` from
its last ``/diagnostics``, the player's and the node's CPU seconds, and the node's peak
RSS (``VmHWM``) in each run, with its memory by kind at the end (``memory_mb``: anonymous,
file-backed, shared). The machine is shared: repeat and quote ranges (``--repeat``).
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import tempfile
import time
from pathlib import Path
from typing import Any

from hppf_ros.bench.machine import machine_info, memory_mb, peak_rss_mb

#: A live replay starts this long after the node (its start-up and warm-up are done) [s].
LIVE_START_S = 6.0
#: A lock-step player's rate that leaves no bag-time pacing between an answer and the next
#: frame set (50 ms of bag time become 0.05 ms).
UNPACED_RATE = 1000.0
#: The player's ``/clock`` rate in live runs [Hz]: the latency's resolution is its period.
CLOCK_HZ = 200.0
#: The live replay's sequence: issue 14's case, a 16 s walk (``hppf bench accuracy``'s
#: ``walking-long``, 333 frame sets at 20 per second) played once at rate 1.
LIVE_SEQUENCE = "walking-long"


def thread_cpu_s(pid: int) -> dict[str, float]:
    """CPU seconds (user + system) of a running process's threads, summed by kernel name.

    The node names its executor and worker threads (``hppf_executor``, ``hppf_worker``);
    Fast DDS names its own (``dds.*``); the rest carry the program's name. Empty once the
    process is gone.
    """
    tick = os.sysconf("SC_CLK_TCK")
    out: dict[str, float] = {}
    try:
        tasks = list(Path(f"/proc/{pid}/task").iterdir())
    except OSError:
        return out
    for task in tasks:
        try:
            name = (task / "comm").read_text().strip()
            fields = (task / "stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue  # the thread ended meanwhile
        out[name] = out.get(name, 0.0) + (int(fields[11]) + int(fields[12])) / tick
    return out


def _cpu_delta(before: dict[str, float], after: dict[str, float]) -> dict[str, float]:
    return {k: round(v - before.get(k, 0.0), 2) for k, v in sorted(after.items())
            if v - before.get(k, 0.0) >= 0.01}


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


def _wait_with_usage(proc: subprocess.Popen, timeout_s: float) -> float:
    """Wait for ``proc`` to end (SIGINT at ``timeout_s``); its CPU seconds (user + system)."""
    deadline = time.monotonic() + timeout_s
    while True:
        pid, status, usage = os.wait4(proc.pid, os.WNOHANG)
        if pid == proc.pid:
            proc.returncode = os.waitstatus_to_exitcode(status)
            return usage.ru_utime + usage.ru_stime
        if time.monotonic() > deadline and proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            deadline = float("inf")
        time.sleep(0.05)


def node_run(bag: Path, params: Path, cameras: list[str], stamps: list[int],
             lockstep: bool, timeout_s: float = 600.0, rate: float = 1.0) -> dict[str, Any]:
    """The node fed by ``bag_player``: lock-step, or live (rate 1, ``/clock``), once.

    The rate is the estimates per second received by a recorder over DDS, from the first
    to the last. Live, the bag plays once at its own pace into a node that is already up
    and warm (as it is for a live camera), so the rate is what the node keeps up with; the
    player's and the node's CPU seconds over the replay say who took the cores (the node's
    by thread: ``thread_cpu_s``). ``node_log_tail``: the node's last log lines when it
    answered nothing. ``rate``: the lock-step player's rate (``UNPACED_RATE``: no bag-time
    pacing at all).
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
    memory: dict[str, float] | None = None
    live: dict[str, Any] = {}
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
            cpu_before, start = thread_cpu_s(node.pid), time.monotonic()
            playing = subprocess.Popen([*player_cmd, "--clock", str(CLOCK_HZ)], env=env,
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            live["player_cpu_s"] = round(_wait_with_usage(playing, timeout_s), 2)
            live["replay_s"] = round(time.monotonic() - start, 2)
            live["node_cpu_s"] = _cpu_delta(cpu_before, thread_cpu_s(node.pid))
        time.sleep(1.5)  # the node's last steps and a /diagnostics after them
        rss = peak_rss_mb(node.pid)
        memory = memory_mb(node.pid)
        diag = dict(listener.last)
        number = listener.number
    finally:
        _stop(node, "tracker_node", print)
        listener.stop()
        recorder.stop()
    log_file.seek(0)
    node_log = log_file.read().splitlines()
    log_file.close()

    times = sorted(recorder.arrivals.values())
    answered = len(times)
    fps = (answered - 1) / (times[-1] - times[0]) if answered > 1 else None
    return {"answered": answered, "of": len(stamps), "fps": fps,
            "first_estimate_s": number("first_estimate_s"),
            "latency_ms": {k: number(f"latency_ms.{k}") for k in ("p50", "p95", "max")},
            "latency_from": diag.get("latency_ms.from"),
            "step_ms": {k: number(f"step_ms.{k}") for k in ("p50", "p95")},
            "dropped": number("frame_sets.dropped"),
            "initialisations": number("initialisations"), "restarts": number("restarts"),
            "backgrounds": {k: v for k, v in diag.items() if k.startswith("background.")},
            "peak_rss_mb": rss, "memory_mb": memory, **live,
            "node_log_tail": node_log[-15:] if answered == 0 else []}


def long_bag(out: Path, sequence: str = LIVE_SEQUENCE,
             cache_dir: Path | None = None) -> tuple[Path, list[int], list[str]]:
    """``sequence`` (a long synthetic one, rendered once and cached) as a bag at ``out``.

    Its frame set stamps and cameras. Every 3rd frame, as the demo's bag: 20 sets per
    second of bag time.
    """
    from hppf_ros.bench.accuracy import sequence_root
    from hppf_ros.data.bag.reader import BagReader
    from hppf_ros.demo import convert

    if not out.exists():
        convert(sequence_root(sequence, cache_dir), out, None)
    with BagReader(out) as reader:
        return out, sorted(reader.ground_truth()), list(dict(reader.cameras))


def run_node_bench(frames: int = 40, repeat: int = 1, live: bool = True,
                   cache_dir: Path | None = None, live_bag: Path | None = None
                   ) -> dict[str, Any]:
    """Every measurement of the module docstring, ``repeat`` times on the same bags.

    ``live_bag``: where the live sequence's bag is kept between benches (converting it
    takes ~1 min; default: a temporary one).
    """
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
        if live:
            long = long_bag(live_bag or Path(tmp) / "live", cache_dir=cache_dir)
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
                run["live"] = node_run(long[0], params, long[2], long[1], False)
                run["goals_live"] = live_goals(run)
            runs.append(run)
    return {"frames": len(stamps), "cameras": cameras, "runs": runs,
            "live_sequence": LIVE_SEQUENCE if live else None, "machine": machine_info()}


def live_goals(run: dict[str, Any]) -> dict[str, Any]:
    """Issue 14's live goals on one run: rate >= 0.9 x min(20, lock-step), p95 <= 2 x step.

    The filter's time per frame is ``hppf track``'s median step in the same run, and the
    node's own median step in the live replay (``step_ms.p50``, which includes the
    competition for the cores with the player).
    """
    live, lock = run["live"], run["lockstep"]
    target = 0.9 * min(20.0, lock["fps"] or 0.0)
    p95 = live["latency_ms"]["p95"]
    track_ms, step_ms = run["track"]["median_ms"], live["step_ms"]["p50"]
    return {"rate_fps": live["fps"], "rate_target_fps": round(target, 2),
            "rate_met": live["fps"] is not None and live["fps"] >= target,
            "p95_ms": p95, "p95_over_track_step": None if p95 is None else p95 / track_ms,
            "p95_over_node_step": None if p95 is None or not step_ms else p95 / step_ms,
            "p95_met": p95 is not None and p95 <= 2.0 * track_ms}


def _kinds(memory: dict[str, float] | None) -> str:
    """``anon 300 / file 150 / shm 8 MB at the end`` from :func:`memory_mb`'s fields."""
    if not memory:
        return "memory by kind unknown"
    return (f"anon {memory.get('RssAnon')} / file {memory.get('RssFile')} / shm "
            f"{memory.get('RssShmem')} MB at the end")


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
            lat, goals = live["latency_ms"], r["goals_live"]
            line += (f"; live {live['fps'] or 0:.2f} fps ({live['answered']}/{live['of']}, "
                     f"goal {goals['rate_target_fps']}), first estimate "
                     f"{live['first_estimate_s']} s, latency p50 {lat['p50']} / p95 "
                     f"{lat['p95']} ms ({live['latency_from']}; node step p50 "
                     f"{live['step_ms']['p50']} ms), peak RSS {live['peak_rss_mb']} MB "
                     f"({_kinds(live.get('memory_mb'))}), "
                     f"CPU s player {live['player_cpu_s']} / node {live['node_cpu_s']}")
        lines.append(line)
    return "\n".join(lines)
