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

"""The demonstration pipeline behind ``make demo`` / ``hppf demo``, end to end over real DDS.

1. the default synthetic sequence (``cmu_07_01_walk``, four 656x490 cameras, HumanEva-II
   layout) is rendered, or reused from the cache;
2. it is converted to a rosbag2 MCAP bag by the same code as ``hppf humaneva2bag``;
3. the installed ``tracker_node`` console script runs as a subprocess, and the installed
   ``bag_player --lockstep`` replays the bag to it (lockstep: the player waits for each
   estimate, so no frame set is dropped however slow the machine); the node initialises
   from the bag's ``/ground_truth/joints`` of the first frame set;
4. a recorder in this process (``hppf_ros.ros.recorder``) collects the node's ``~/joints``
   and its ``~/overlay/<cam>`` images of one snapshot frame: the overlays are the node's own
   drawing (``hppf_ros.ros.outputs.overlay``), not a second implementation;
5. the estimates are scored against the bag's ground truth (HumanEva metric, per joint
   group) and a report folder is written: ``demo.md`` with the numbers, ``demo.json``,
   ``error_over_time.png``, ``overlay_<cam>.png`` for every camera, ``skeleton_3d.png``.
   The folder is checked before step 1 and built under a temporary name, so it appears
   whole or not at all; an existing one is replaced only with ``force`` and only if a
   demo wrote it (``hppf_ros.data.outputs``).

Frames per second are estimates received per second of wall time between the first and
the last tracked estimate: with lockstep this is the node's throughput including DDS
transport, not the bench's per-frame median (``hppf bench speed``).
"""

from __future__ import annotations

import dataclasses
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros.errors import HppfError
from hppf_ros.evaluate.scores import score
from hppf_ros.ros import dds

SUBJECT, ACTION, TRIAL = "S2", "Combo", 1
NODE_NAME = "hppf_tracker"


class DemoError(RuntimeError, HppfError):
    """A demo stage failed; the message names the stage and what to look at."""


@dataclasses.dataclass
class DemoOptions:
    """``frames``: tracked frame sets after the initialisation one (None: the whole sequence).

    ``timeout_s``: limit for the replay; ``snapshot``: index of the tracked frame whose
    overlays are saved (None: the middle one); ``keep_bag``: keep the converted bag in the
    report folder instead of a temporary one; ``force``: replace an existing report folder
    (one a demo wrote).
    """

    report_dir: Path = Path("report")
    frames: int | None = None
    timeout_s: float = 600.0
    snapshot: int | None = None
    keep_bag: bool = False
    cache_dir: Path | None = None
    force: bool = False


def console_script(name: str) -> list[str]:
    """The installed console script ``name`` next to this interpreter (``make setup``)."""
    path = Path(sys.executable).parent / name
    if not (path.is_file() and os.access(path, os.X_OK)):
        found = shutil.which(name)
        if found is None:
            raise DemoError(f"console script {name!r} is not installed next to "
                            f"{sys.executable} nor on PATH: run `make setup` (pip install -e .)")
        path = Path(found)
    return [str(path)]


def _ros_environment() -> dict[str, str]:
    """Loopback-only DDS for the demo's processes; the caller's settings win.

    The caller's ``ROS_DOMAIN_ID`` is kept (pytest sets its own per session). No Fast DDS
    profile is set here: the node and the player choose their transport themselves
    (:mod:`hppf_ros.ros.dds`), exactly as when a user starts them.
    """
    env = dict(os.environ)
    env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    env.setdefault("PYTHONUNBUFFERED", "1")
    return env


def convert(root: Path, bag: Path, frames: int | None) -> Any:
    """Default sequence -> bag with the ``hppf humaneva2bag`` converter (every 3rd frame)."""
    from hppf_ros.data.bag.humaneva2bag import convert_sequence, select_frames
    from hppf_ros.data.humaneva.sequence import HumanEvaSequence

    sequence = HumanEvaSequence(root, SUBJECT, ACTION, TRIAL)
    last = None
    if frames is not None:
        chosen = select_frames(sequence.frame_ids, 3)
        last = chosen[min(frames, len(chosen) - 1)]
    return convert_sequence(sequence, bag, last=last, force=True, progress=False)


def _stop(proc: subprocess.Popen, name: str, log: Callable[[str], None]) -> int:
    if proc.poll() is None:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            log(f"{name} did not stop on SIGINT within 20 s; killing it")
            proc.kill()
            proc.wait(timeout=10)
    return int(proc.returncode)


def node_parameters(cameras: list[str], path: Path) -> Path:
    """The node's params file for the demo (everything else: the defaults = tracker.yaml).

    * reliable image and camera_info subscriptions: the default sensor-data QoS is best
      effort, and a 1 MB image sent best effort over DDS loses fragments and never arrives
      whole; the player publishes reliably, as rosbag2 would;
    * no re-initialisation after a track loss (``filter.lost_frames`` out of reach): the
      node would re-initialise from ``/ground_truth/joints``, which would hide a loss in
      the reported error instead of showing it.
    """
    import yaml

    overrides = {f"/{c}/{t}": {"subscription": {"reliability": "reliable"}}
                 for c in cameras for t in ("image_raw", "camera_info")}
    doc = {NODE_NAME: {"ros__parameters": {"qos_overrides": overrides,
                                            "filter": {"lost_frames": 1_000_000}}}}
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


class DiagnosticsListener:
    """The tracker node's ``/diagnostics`` key/values (``last``, ``history``), own context."""

    def __init__(self) -> None:
        import rclpy
        from diagnostic_msgs.msg import DiagnosticArray
        from rclpy.executors import SingleThreadedExecutor

        from hppf_ros.ros import qos

        self.last: dict[str, str] = {}
        #: (monotonic s, key/values) of every message received
        self.history: list[tuple[float, dict[str, str]]] = []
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
                self.history.append((time.monotonic(), self.last))

    def stop(self) -> None:
        """Shut the context down."""
        self._executor.shutdown(timeout_sec=1.0)
        self._node.destroy_node()
        self._context.try_shutdown()
        self._thread.join(timeout=5.0)

    def number(self, key: str) -> float | None:
        """The newest value of ``key`` as a number; None if not reported yet or ``nan``."""
        value = self.last.get(key)
        return None if value in (None, "nan", "") else float(value)

    def wait_for_processed(self, count: int, timeout_s: float) -> bool:
        """Wait until the node reports ``count`` frame sets processed (True) or time-out."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if self.last.get("frame_sets.processed") == str(count):
                return True
            time.sleep(0.05)
        return False


def start_recorder(cameras: list[str], snapshot_stamps: list[int],
                   log: Callable[[str], None]) -> Any:
    """A started ``ResultRecorder`` of the node's joints and ``cameras``' overlays.

    The recorder's rclpy context (this process) receives overlay images, so it chooses its
    transport as the node does; the settings are restored once it is created (Fast DDS
    read them then), so children started later make their own choice.
    """
    from hppf_ros.ros.recorder import ResultRecorder

    env = _ros_environment()
    keys = ("ROS_AUTOMATIC_DISCOVERY_RANGE", "RMW_IMPLEMENTATION", dds.PROFILE_VARIABLE,
            dds.SHIPPED_MARK)
    saved = {k: os.environ.get(k) for k in keys}
    os.environ.update({k: env[k] for k in keys[:2]})
    try:
        log(f"recorder: {dds.configure_dds()}")
        return ResultRecorder(NODE_NAME, cameras, snapshot_stamps).start()
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v


def replay(bag: Path, cameras: list[str], snapshot_stamp: int, stamps: list[int],
           timeout_s: float, log: Callable[[str], None]
           ) -> tuple[Any, float, dict[str, Any]]:
    """Node + lockstep player + recorder: the recorder, the replay seconds, node latency.

    The latency is the node's own ``/diagnostics`` at the end (``latency_ms.p50/p95/max``,
    ``latency_ms.from``, ``first_estimate_s``).
    """
    params = node_parameters(cameras, bag.parent / "tracker_node.yaml")
    env = _ros_environment()
    recorder = start_recorder(cameras, [snapshot_stamp], log)
    listener = DiagnosticsListener()
    node = subprocess.Popen([*console_script("tracker_node"), "--ros-args", "--params-file",
                             str(params)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    node_log: list[str] = []
    reader = _drain(node, node_log)
    start = time.monotonic()
    try:
        player = subprocess.run([*console_script("bag_player"), str(bag), "--lockstep"],
                                env=env, capture_output=True, text=True, timeout=timeout_s,
                                check=False)
        if player.returncode != 0:
            raise DemoError(f"bag_player {bag} exited {player.returncode}:\n"
                            f"{player.stderr[-2000:]}")
        if not recorder.wait_for(stamps, 30.0):
            missing = sorted(set(stamps) - set(recorder.joints))
            raise DemoError(f"tracker_node published {recorder.count()} of {len(stamps)} "
                            f"estimates (first missing stamp {missing[0]}); node log:\n"
                            + "".join(node_log[-30:]))
        seconds = time.monotonic() - start
        listener.wait_for_processed(len(stamps), 5.0)  # the last step's /diagnostics
        latency = {k: listener.number(f"latency_ms.{k}") for k in ("p50", "p95", "max")}
        diagnostics = {"latency_ms": latency, "latency_from": listener.last.get(
            "latency_ms.from"), "first_estimate_s": listener.number("first_estimate_s")}
    except subprocess.TimeoutExpired as exc:
        raise DemoError(f"replay did not finish within {timeout_s:.0f} s; node log:\n"
                        + "".join(node_log[-30:])) from exc
    finally:
        rc = _stop(node, "tracker_node", log)
        reader.join(timeout=5)
        recorder.stop()
        listener.stop()
    if rc not in (0, -signal.SIGINT, 130):
        log(f"tracker_node exited {rc}")
    return recorder, seconds, diagnostics


def _drain(proc: subprocess.Popen, sink: list[str]) -> Any:
    import threading

    def run() -> None:
        assert proc.stdout is not None
        for line in proc.stdout:
            sink.append(line)

    t = threading.Thread(target=run, daemon=True)
    t.start()
    return t


def summarise(gt: dict[int, np.ndarray], est: dict[int, np.ndarray], cameras: list[Any],
              arrivals: dict[int, float]) -> dict[str, Any]:
    """The one scorer's view of what the node published (the first stamp is the initialisation).

    The node's ``~/joints`` recorded by stamp, against the bag's ground truth by stamp:
    :func:`hppf_ros.evaluate.scores.score`, plus the frame rate the recorder saw.
    """
    stamps = sorted(s for s in est if s in gt)[1:]
    if not stamps:
        raise DemoError("no tracked estimate has ground truth to compare with")
    scores = score(np.stack([gt[s] for s in stamps]), np.stack([est[s] for s in stamps]),
                   cameras, stamps_ns=stamps)
    times = [arrivals[s] for s in stamps if s in arrivals]
    fps = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 and times[-1] > times[0] \
        else None
    return {**scores.as_dict(), "fps": None if fps is None else float(fps)}


def write_report(folder: Path, summary: dict[str, Any], gt: dict[int, np.ndarray],
                 est: dict[int, np.ndarray], overlays: dict[str, dict[int, np.ndarray]],
                 snapshot_stamp: int, facts: dict[str, Any]) -> list[Path]:
    """``demo.md``, ``demo.json`` and the PNGs into ``folder``; returns the files."""
    from hppf_ros.bench import report
    from hppf_ros.bench.machine import describe
    from hppf_ros.data.outputs import atomic_write_json, atomic_write_text, markdown

    folder.mkdir(parents=True, exist_ok=True)
    files = []
    series = dict(summary["per_frame_group_3d_mm"])
    series["all joints"] = summary["per_frame_3d_mm"]
    files.append(report.plot_error_over_time(series, folder / "error_over_time.png",
                                             "tracker_node on the default sequence"))
    snaps = []
    for cam, by_stamp in overlays.items():
        if snapshot_stamp in by_stamp:
            snaps.append(report.save_image(by_stamp[snapshot_stamp], folder / f"overlay_{cam}.png"))
    files += snaps
    skel_stamp = snapshot_stamp if snapshot_stamp in est and snapshot_stamp in gt \
        else summary["stamps_ns"][len(summary["stamps_ns"]) // 2]
    files.append(report.plot_skeletons_3d(gt[skel_stamp], est[skel_stamp],
                                          folder / "skeleton_3d.png",
                                          f"estimate vs ground truth, stamp {skel_stamp}"))
    groups = summary["per_group_3d_mm"]
    rows = [[name, f"{v:.1f}"] for name, v in groups.items()]
    rows += [["all joints (absolute)", f"{summary['error_3d_abs_mm']:.1f}"],
             ["all joints (relative, pelvis-aligned)", f"{summary['error_3d_rel_mm']:.1f}"]]
    fps = summary["fps"]
    md = [
        "# hppf demo", "",
        f"Sequence: {facts['sequence']}; bag: {facts['bag_frames']} frame sets "
        f"(converted in {facts['convert_s']:.1f} s); tracker: `tracker_node` "
        f"({facts['node_command']}) fed by `bag_player --lockstep`, over DDS.", "",
        f"Machine: {describe(facts['machine'])}", "",
        "## Error per joint group (3D, mm, HumanEva metric)", "",
        report.markdown_table(["joints", "mean 3D error mm"], rows), "",
        f"2D error: {summary['error_2d_px']:.1f} px (mean over "
        f"{len(summary['error_2d_px_per_camera'])} cameras: "
        + ", ".join(f"{k} {v:.1f}" for k, v in summary["error_2d_px_per_camera"].items())
        + ").", "",
        f"Tracked frames: {summary['frames']}; worst frame {summary['max_frame_3d_mm']:.0f} mm; "
        f"frames above 100 mm: {summary['frames_over_100mm']}.", "",
        f"Throughput: {'n/a' if fps is None else f'{fps:.2f}'} frames per second "
        f"(lockstep replay, {facts['replay_s']:.1f} s); whole demo {facts['total_s']:.0f} s.",
        *([latency_text(facts["node"]), ""] if "node" in facts else []),
        "", "## Error over time", "", "![error over time](error_over_time.png)", "",
        f"## Overlays (the node's `~/overlay/<cam>`, stamp {snapshot_stamp})", "",
        *[f"![{p.stem}]({p.name})" for p in snaps],
        "", "## 3D skeleton", "", "![skeleton](skeleton_3d.png)", "",
    ]
    atomic_write_text(folder / "demo.md", markdown("\n".join(md)))
    atomic_write_json(folder / "demo.json", {"summary": summary, "facts": facts})
    return [folder / "demo.md", folder / "demo.json", *files]


def run_demo(options: DemoOptions, log: Callable[[str], None] = print) -> dict[str, Any]:
    """The whole pipeline; returns the summary (also written into the report folder)."""
    from hppf_ros.data.outputs import AtomicDirectory

    final = Path(options.report_dir)
    with AtomicDirectory(final, force=options.force, what="--report") as folder:
        result = _run_demo(options, folder, log)
    result["files"] = [str(final / Path(f).relative_to(folder)) for f in result["files"]]
    log(f"report: {', '.join(result['files'])}")
    return result


def _run_demo(options: DemoOptions, folder: Path,
              log: Callable[[str], None]) -> dict[str, Any]:
    """:func:`run_demo` with the report (and a kept bag) going into ``folder``."""
    from hppf_ros.bench.machine import machine_info
    from hppf_ros.data.bag.reader import BagReader
    from hppf_ros.data.synth.cache import DEFAULT_CLIP, default_sequence

    t0 = time.monotonic()
    root = default_sequence(options.cache_dir)
    log(f"sequence: {root} ({time.monotonic() - t0:.1f} s, rendered or cached)")
    tmp = None if options.keep_bag else tempfile.TemporaryDirectory(prefix="hppf-demo-")
    bag = (folder if tmp is None else Path(tmp.name)) / "demo_bag"
    try:
        t1 = time.monotonic()
        conversion = convert(root, bag, options.frames)
        convert_s = time.monotonic() - t1
        log(f"bag: {bag} ({len(conversion.frames_written)} frame sets, {convert_s:.1f} s)")
        with BagReader(bag) as reader:
            gt = reader.ground_truth()
            cameras_by_name = dict(reader.cameras)
        stamps = sorted(gt)
        cameras = list(cameras_by_name)
        pick = options.snapshot if options.snapshot is not None else (len(stamps) - 1) // 2
        snapshot_stamp = stamps[1 + min(max(pick, 0), len(stamps) - 2)]
        log("replaying through tracker_node (bag_player --lockstep) ...")
        recorder, replay_s, node_diagnostics = replay(bag, cameras, snapshot_stamp, stamps,
                                                      options.timeout_s, log)
    finally:
        if tmp is not None:
            tmp.cleanup()
    summary = summarise(gt, recorder.joints, list(cameras_by_name.values()), recorder.arrivals)
    facts = {"sequence": f"synthetic {DEFAULT_CLIP}, {SUBJECT}/{ACTION}_{TRIAL}, {root.name}",
             "bag_frames": len(conversion.frames_written), "convert_s": convert_s,
             "replay_s": replay_s, "node_command": " ".join(console_script("tracker_node")),
             "machine": machine_info(), "total_s": time.monotonic() - t0,
             "node": node_diagnostics}
    missing = [c for c in cameras if snapshot_stamp not in recorder.overlays.get(c, {})]
    if missing:
        log(f"no overlay received from {missing} for stamp {snapshot_stamp}")
    files = write_report(folder, summary, gt, recorder.joints, recorder.overlays,
                         snapshot_stamp, facts)
    return {"summary": summary, "facts": facts, "files": [str(f) for f in files]}


def latency_text(node: dict[str, Any]) -> str:
    """The node's latency line: p50/p95/max [ms], what it runs from, the first estimate."""
    def ms(v: float | None) -> str:
        return "n/a" if v is None else f"{v:.0f}"

    lat, first = node["latency_ms"], node["first_estimate_s"]
    since = {"stamp": "from the images' header stamp",
             "arrival": "from the complete frame set at the node"}.get(node["latency_from"] or "",
                                                                       "")
    return (f"latency p50 {ms(lat['p50'])} ms, p95 {ms(lat['p95'])} ms, max {ms(lat['max'])} "
            f"ms ({since or 'n/a'}, node /diagnostics); first estimate "
            f"{'n/a' if first is None else f'{first:.2f} s'} after the first frame set")


def summary_text(result: dict[str, Any]) -> str:
    """What ``hppf demo`` prints: error per joint group and frames per second."""
    s = result["summary"]
    lines = [f"tracked {s['frames']} frame sets through tracker_node over DDS"]
    for name, v in s["per_group_3d_mm"].items():
        lines.append(f"  {name:6s} {v:7.1f} mm")
    lines.append(f"  all    {s['error_3d_abs_mm']:7.1f} mm absolute, "
                 f"{s['error_3d_rel_mm']:.1f} mm relative, {s['error_2d_px']:.1f} px 2D")
    fps = s["fps"]
    lines.append(f"  {'n/a' if fps is None else f'{fps:.2f}'} frames per second; worst frame "
                 f"{s['max_frame_3d_mm']:.0f} mm, {s['frames_over_100mm']} above 100 mm")
    if "node" in result["facts"]:
        lines.append(f"  {latency_text(result['facts']['node'])}")
    lines.append(f"  whole demo {result['facts']['total_s']:.0f} s")
    return "\n".join(lines)
