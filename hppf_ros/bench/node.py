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
latency the node reports runs from the images' header stamps on the bag's clock): estimates
per second, the node's ``first_estimate_s`` and ``latency_ms.p50/p95`` from its last
``/diagnostics``, and the node's peak RSS (``VmHWM``) in each run. The machine is shared:
repeat and quote ranges (``--repeat``).
"""

from __future__ import annotations

import json
import subprocess
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

from hppf_ros.bench.machine import machine_info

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


class DiagnosticsListener:
    """The newest ``/diagnostics`` key/values of the tracker node, in its own context."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        from hppf_ros.ros import qos

        self.last: dict[str, str] = {}
        self._context = rclpy.Context()
        rclpy.init(context=self._context)
        self._node = rclpy.create_node("hppf_bench_node_diagnostics", context=self._context)
        self._node.create_subscription(DiagnosticArray, "/diagnostics", self._on,
                                       qos.OUTPUT_QOS)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self._executor.spin()
        except ExternalShutdownException:
            pass

    def _on(self, msg: Any) -> None:
        for status in msg.status:
            if status.name.startswith("hppf_tracker"):
                self.last = {kv.key: kv.value for kv in status.values}

    def stop(self) -> None:
        """Shut the context down."""
        self._executor.shutdown(timeout_sec=1.0)
        self._node.destroy_node()
        self._context.try_shutdown()
        self._thread.join(timeout=5.0)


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
             lockstep: bool, timeout_s: float = 600.0) -> dict[str, Any]:
    """The node fed by ``bag_player`` (lock-step, or live at rate 1 with ``/clock``)."""
    from hppf_ros.demo import _ros_environment, _stop, console_script, start_recorder

    env = _ros_environment()
    recorder = start_recorder(cameras[:0], [], print)
    listener = DiagnosticsListener()
    node_args = ["--ros-args", "--params-file", str(params), "-p", "diagnostics_period_s:=0.2"]
    if not lockstep:
        node_args += ["-p", "use_sim_time:=true"]
    node = subprocess.Popen([*console_script("tracker_node"), *node_args], env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    player_args = ["--lockstep"] if lockstep else ["--clock", str(CLOCK_HZ)]
    rss: float | None = None
    try:
        time.sleep(0.0 if lockstep else 3.0)  # live: the node is up before the replay
        player = subprocess.run([*console_script("bag_player"), str(bag), *player_args],
                                env=env, capture_output=True, text=True, timeout=timeout_s,
                                check=False)
        if player.returncode != 0:
            raise RuntimeError(f"bag_player failed: {player.stderr[-2000:]}")
        recorder.wait_for(stamps if lockstep else [], 10.0 if lockstep else 0.0)
        time.sleep(1.5)  # the node's last steps and a /diagnostics after them
        rss = _peak_rss_mb(node.pid)
        diag = dict(listener.last)
    finally:
        _stop(node, "tracker_node", print)
        listener.stop()
        recorder.stop()
    times = sorted(recorder.arrivals.values())
    fps = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 else None

    def number(key: str) -> float | None:
        value = diag.get(key)
        return None if value in (None, "nan") else float(value)

    return {"answered": len(times), "of": len(stamps), "fps": fps,
            "first_estimate_s": number("first_estimate_s"),
            "latency_ms": {k: number(f"latency_ms.{k}") for k in ("p50", "p95", "max")},
            "latency_from": diag.get("latency_ms.from"),
            "dropped": number("frame_sets.dropped"),
            "initialisations": number("initialisations"),
            "backgrounds": {k: v for k, v in diag.items() if k.startswith("background.")},
            "peak_rss_mb": rss}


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
            run: dict[str, Any] = {"track": track_rate(bag, params),
                                   "lockstep": node_run(bag, params, cameras, stamps, True)}
            node_fps = run["lockstep"]["fps"]
            run["ratio"] = None if node_fps is None else node_fps / run["track"]["fps"]
            if live:
                run["live"] = node_run(bag, params, cameras, stamps, False)
            runs.append(run)
    return {"frames": len(stamps), "cameras": cameras, "runs": runs, "machine": machine_info()}


def text(result: dict[str, Any]) -> str:
    """One line per run: the rates, the ratio, latency and memory."""
    lines = []
    for i, r in enumerate(result["runs"]):
        lock, track = r["lockstep"], r["track"]
        line = (f"run {i}: hppf track {track['fps']:.2f} fps ({track['median_ms']:.0f} ms "
                f"median), node lock-step {lock['fps'] or 0:.2f} fps, ratio "
                f"{r['ratio'] or 0:.2f}, node peak RSS {lock['peak_rss_mb']} MB")
        live = r.get("live")
        if live:
            lat = live["latency_ms"]
            line += (f"; live {live['fps'] or 0:.2f} fps ({live['answered']}/{live['of']}), "
                     f"first estimate {live['first_estimate_s']} s, latency p50 {lat['p50']} "
                     f"/ p95 {lat['p95']} ms ({live['latency_from']}), peak RSS "
                     f"{live['peak_rss_mb']} MB")
        lines.append(line)
    return "\n".join(lines)
