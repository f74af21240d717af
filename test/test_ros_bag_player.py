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

"""bag_player as a real process: lockstep, extrinsics relay, /clock, selection, bad bags,
a damaged bag replayed into the real tracker node."""

import re
import shutil
import time

import numpy as np
import pytest
import yaml
from geometry_msgs.msg import PoseArray, TransformStamped
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from ros_testing import (
    Probe,
    Process,
    make_synthetic_bag,
    node_command,
    player_command,
    shared_synthetic_bag,
    stamp_ns,
)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import CameraInfo, Image

from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.messages import image_to_array, transform_to_extrinsics
from hppf_ros.ros import qos


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    return shared_synthetic_bag(tmp_path_factory)


@pytest.fixture(scope="module")
def stamps(bag):
    with BagReader(bag) as reader:
        return sorted({stamp_ns(m) for _t, _b, m in reader.messages(["/C1/image_raw"])})


def test_lockstep_waits_for_each_answer_and_relays_extrinsics(bag, stamps, tmp_path):
    probe = Probe("lockstep_probe")
    answer = probe.publisher(PoseArray, "/hppf_tracker/joints", qos.OUTPUT_QOS)
    events = []

    def on_image(msg):
        stamp = stamp_ns(msg)
        events.append(("image", stamp))

        def reply():
            time.sleep(0.3)  # a slow tracker
            out = PoseArray()
            out.header.stamp.sec, out.header.stamp.nanosec = divmod(stamp, 10**9)
            events.append(("answer", stamp))
            answer.publish(out)

        import threading

        threading.Thread(target=reply, daemon=True).start()

    probe.node.create_subscription(Image, "/C1/image_raw", on_image, 10)
    for topic in ("/C2/image_raw", "/C1/camera_info", "/C2/camera_info",
                  "/ground_truth/joints"):
        msg_type = {"image_raw": Image, "camera_info": CameraInfo}.get(topic.split("/")[-1],
                                                                       PoseArray)
        probe.subscribe(msg_type, topic)
    for cam in ("C1", "C2"):
        probe.subscribe(TransformStamped, f"/{cam}/extrinsics", qos.LATCHED_QOS)
        probe.subscribe(Image, f"/{cam}/background", qos.BACKGROUND_QOS)
    player = Process(player_command(str(bag), "--lockstep", "--linger", "0"),
                     tmp_path / "player.log")
    late = None
    try:
        # A subscriber that joins after the backgrounds went out still gets all of them.
        assert probe.wait_for(lambda m: len(events) >= 2, 60), player.output()
        late = Probe("late_background_probe")
        late.subscribe(Image, "/C2/background", qos.BACKGROUND_QOS)
        assert player.wait(timeout=60) == 0, player.output()
    finally:
        player.stop()
    assert probe.wait_for(lambda m: len(events) >= 2 * len(stamps), 5)
    late_frames = late.got("/C2/background")
    late.close()
    probe.close()
    # Strict alternation: no frame set goes out before the previous one was answered (the
    # background frames, 1 ms before the first set, are not a frame set to wait for).
    assert events == [e for s in stamps for e in (("image", s), ("answer", s))]
    assert "0 lockstep timeout(s)" in player.output()
    with BagReader(bag) as reader:
        recorded = reader.backgrounds()
    for cam in ("C1", "C2"):
        frames = probe.got(f"/{cam}/background")
        assert len(frames) == len(recorded[cam]) == 10
        assert {stamp_ns(f) for f in frames} == {stamps[0] - 1_000_000}
        for msg, want in zip(frames, recorded[cam], strict=True):
            np.testing.assert_array_equal(image_to_array(msg, cam), want)
    assert [bytes(m.data) for m in late_frames] == [f.tobytes() for f in recorded["C2"]]
    with BagReader(bag) as reader:
        expected = reader.extrinsics()
    for cam in ("C1", "C2"):
        (tf,) = probe.got(f"/{cam}/extrinsics")
        assert tf.header.frame_id == "world" and tf.child_frame_id == f"{cam}_optical_frame"
        R, t = transform_to_extrinsics(tf, "test")
        np.testing.assert_array_equal(R, expected[cam][0])
        np.testing.assert_array_equal(t, expected[cam][1])


def test_clock_topics_and_start_offset(bag, stamps, tmp_path):
    probe = Probe("clock_probe")
    probe.subscribe(Clock, "/clock", qos.CLOCK_QOS)
    probe.subscribe(Image, "/C1/image_raw")
    probe.subscribe(Image, "/C2/image_raw")
    time.sleep(1.0)
    # --delay gives DDS discovery time before the first (volatile) image goes out: with 1 s
    # a loaded machine once matched the probe too late and every image was lost
    player = Process(player_command(str(bag), "--clock", "50", "--rate", "0.5", "--delay", "3",
                                    "--start-offset", "0.1", "--topics", "/C1/image_raw",
                                    "--linger", "0.5"), tmp_path / "player.log")
    try:
        assert player.wait(timeout=60) == 0, player.output()
    finally:
        player.stop()
    time.sleep(0.3)
    c1 = [stamp_ns(m) for m in probe.got("/C1/image_raw")]
    clocks = [m.clock.sec * 10**9 + m.clock.nanosec for m in probe.got("/clock")]
    probe.close()
    with BagReader(bag) as reader:
        start = reader.start_time_ns   # the background frames, 1 ms before the first set
    assert start == stamps[0] - 1_000_000
    assert c1 == [s for s in stamps if s >= start + 100_000_000]
    assert probe.got("/C2/image_raw") == []  # not selected
    assert len(clocks) > 10 and clocks == sorted(clocks)
    assert start + 100_000_000 <= clocks[0] and clocks[-1] <= stamps[-1] + 1_000_000_000


def test_missing_and_corrupt_bags_fail_clearly(tmp_path):
    missing = Process(player_command(str(tmp_path / "nope")), tmp_path / "missing.log")
    assert missing.wait(timeout=30) == 2
    assert "bag_player: error:" in missing.output() and "nope" in missing.output()
    corrupt = tmp_path / "corrupt.mcap"
    corrupt.write_bytes(b"\x89MCAP0\r\n" + b"garbage" * 100)
    bad = Process(player_command(str(corrupt)), tmp_path / "corrupt.log")
    assert bad.wait(timeout=30) == 2
    assert "bag_player: error:" in bad.output() and "corrupt.mcap" in bad.output()


def test_unreadable_ros_params_file_fails_with_one_line(bag, tmp_path):
    player = Process(player_command(str(bag), "--ros-args", "--params-file",
                                    str(tmp_path / "absent.yaml")), tmp_path / "player.log")
    assert player.wait(timeout=30) == 2
    lines = player.output().strip().splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith("bag_player: error: --ros-args: ") and "absent.yaml" in lines[0]


def _damage_middle_chunk(bag, dest):
    """A copy of ``bag`` with garbage over its middle chunk; that chunk's start and end bag
    times and ``(topic, bag time)`` messages, by the mcap library's parse of the original."""
    mcap = bag / f"{bag.name}.mcap"
    with mcap.open("rb") as f:
        channels = make_reader(f).get_summary().channels
    chunks = []
    for rec in StreamReader(str(mcap), emit_chunks=True).records:
        if isinstance(rec, Chunk):
            chunks.append((rec.message_start_time, rec.message_end_time,
                           [(channels[m.channel_id].topic, m.log_time)
                            for m in breakup_chunk(rec) if isinstance(m, Message)]))
    with mcap.open("rb") as f:
        offsets = sorted(c.chunk_start_offset for c in make_reader(f).get_summary()
                         .chunk_indexes)
    at = offsets[len(offsets) // 2]
    damaged = dest / bag.name
    shutil.copytree(bag, damaged)
    with (damaged / mcap.name).open("r+b") as f:
        f.seek(at + 5000)
        f.write(np.random.default_rng(3).integers(0, 256, 5000, dtype=np.uint8).tobytes())
    return damaged, chunks[len(chunks) // 2]


def test_damaged_bag_replays_what_is_intact_into_the_tracker_node(tmp_path):
    """Lockstep replay of a bag with one garbage-filled chunk, into the real node.

    The player warns once, does not wait for the frame sets the damage cut short, and the
    node answers every intact frame set (those ``BagReader.frame_sets`` still forms).
    """
    (tmp_path / "src").mkdir()
    bag = make_synthetic_bag(tmp_path / "src", seconds=1.2)  # 24 sets in 3 chunks + 1
    damaged, (lo, hi, held) = _damage_middle_chunk(bag, tmp_path)
    held_topics = sorted({topic for topic, _ in held})
    assert "/tf_static" not in held_topics and "/C1/image_raw" in held_topics
    with BagReader(bag) as reader:
        every = [fs.stamp_ns for fs in reader.frame_sets()]
    with BagReader(damaged) as reader:
        intact = [fs.stamp_ns for fs in reader.frame_sets()]
        partial = {t for _topic, t, _ in reader.raw_messages(["/C1/image_raw", "/C2/image_raw"])
                   if lo <= t <= hi}
    assert len(every) == 24 and 0 < len(intact) < len(every) - 5
    params = tmp_path / "params.yaml"
    params.write_text(yaml.safe_dump({"hppf_tracker": {"ros__parameters": {
        "particles": 40,
        "qos_overrides": {f"/{c}/{t}": {"subscription": {"reliability": "reliable"}}
                          for c in ("C1", "C2") for t in ("image_raw", "camera_info")}}}}))
    probe = Probe("damaged_probe")
    probe.subscribe(PoseArray, "/hppf_tracker/joints")
    node = Process(node_command("--ros-args", "--params-file", str(params)),
                   tmp_path / "node.log")
    player = Process(player_command(str(damaged), "--lockstep", "--lockstep-timeout", "20",
                                    "--linger", "0"), tmp_path / "player.log")
    try:
        assert player.wait(timeout=120) == 0, player.output() + node.output()
        assert probe.wait_for(lambda m: len(m["/hppf_tracker/joints"]) >= len(intact),
                              timeout=20), node.output()
    finally:
        player.stop()
        assert node.stop() == 0, node.output()
        probe.close()
    assert [stamp_ns(j) for j in probe.got("/hppf_tracker/joints")] == intact
    out = player.output()
    warned = [line for line in out.splitlines() if "damaged region skipped" in line]
    assert len(warned) == 1, out
    assert str(damaged / "bag.mcap") in warned[0] and ", ".join(held_topics) in warned[0]
    summary = re.search(r"(\d+) frame set\(s\) replayed, (\d+) lockstep timeout\(s\); "
                        r"1 damaged region\(s\) skipped \(topics ([^)]*)\): (\d+) "
                        r"message\(s\) skipped, (\d+) frame set\(s\) incomplete", out)
    assert summary, out
    assert summary.group(3).startswith(", ".join(held_topics) + ", ")
    assert [int(summary.group(i)) for i in (1, 2, 4, 5)] == [
        len(intact), 0, len(held), len(partial)]
