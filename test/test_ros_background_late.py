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

"""Background frames that reach a tracking node refine its model without a re-initialisation.

Real DDS, the real node and player: the bag is replayed without its ``/<cam>/background``
topics, so the node starts with the adaptive model; once it tracks, this test publishes the
bag's empty-room frames itself (latched, as a late driver or a recorded-background node
would). The node must swap to the Gaussian model mid-track (``background.<cam>`` on
``/diagnostics``) while ``initialisations`` stays 1, keep answering frame sets after the
swap, and report the latency percentiles and the first estimate's delay.
"""

from __future__ import annotations

import math

import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray
from ros_testing import (
    Probe,
    Process,
    diagnostic_values,
    make_synthetic_bag,
    node_command,
    player_command,
)
from sensor_msgs.msg import Image

from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.messages import fill_message, image_fields
from hppf_ros.ros import qos

JOINTS = "/hppf_tracker/joints"
CAMERAS = ("C1", "C2")


def _params(path) -> None:
    doc = {"hppf_tracker": {"ros__parameters": {
        "particles": 40, "cameras": list(CAMERAS), "diagnostics_period_s": 0.2,
        "filter": {"lost_frames": 1_000_000},
        "qos_overrides": {f"/{c}/{t}": {"subscription": {"reliability": "reliable"}}
                          for c in CAMERAS for t in ("image_raw", "camera_info")}}}}
    path.write_text(yaml.safe_dump(doc))


def test_background_frames_after_the_start_are_used_without_reinitialising(tmp_path):
    bag = make_synthetic_bag(tmp_path, seconds=2.6)
    with BagReader(bag) as reader:
        backgrounds = reader.backgrounds()
    assert set(backgrounds) == set(CAMERAS) and all(len(f) > 0 for f in backgrounds.values())
    params = tmp_path / "params.yaml"
    _params(params)
    probe = Probe("background_late_probe")
    probe.subscribe(PoseArray, JOINTS)
    probe.subscribe(DiagnosticArray, "/diagnostics")
    publishers = {c: probe.publisher(Image, f"/{c}/background", qos.BACKGROUND_QOS)
                  for c in CAMERAS}
    node = Process(node_command("--ros-args", "--params-file", str(params)),
                   tmp_path / "node.log")
    player = None
    try:
        assert probe.wait_for(lambda m: len(m["/diagnostics"]) > 0, timeout=60), node.output()
        # a third of the rate: a 7.8 s replay, time for the frames to settle and be swapped in
        player = Process(player_command(str(bag), "--rate", "0.33", "--delay", "1.0",
                                        "--exclude-topics",
                                        *(f"/{c}/background" for c in CAMERAS)),
                         tmp_path / "player.log")
        assert probe.wait_for(lambda m: len(m[JOINTS]) >= 3, timeout=60), node.output()
        first = diagnostic_values(probe.got("/diagnostics")[-1])
        assert first["background.C1"] == first["background.C2"] == "adaptive"
        for cam, frames in backgrounds.items():
            for frame in frames:
                publishers[cam].publish(fill_message(Image(), image_fields(
                    frame, 1, f"{cam}_optical_frame")))

        def swapped(m) -> bool:
            values = [diagnostic_values(d) for d in m["/diagnostics"]]
            return any(v["background.C1"].startswith("gaussian")
                       and v["background.C2"].startswith("gaussian") for v in values)

        assert probe.wait_for(swapped, timeout=60), node.output()
        answered_at_swap = len(probe.got(JOINTS))
        assert player.wait(timeout=120) == 0, player.output()
        n = len(probe.got(JOINTS))
        assert probe.wait_for(lambda m: diagnostic_values(m["/diagnostics"][-1]).get(
            "frame_sets.processed") == str(n), timeout=20), node.output()
    finally:
        if player is not None:
            player.stop()
        assert node.stop() == 0, node.output()
        probe.close()

    assert n > answered_at_swap  # tracking went on with the new models
    last = diagnostic_values(probe.got("/diagnostics")[-1])
    assert last["initialisations"] == "1" and last["restarts"] == "0", last
    for cam in CAMERAS:
        assert last[f"background.{cam}"] == f"gaussian ({len(backgrounds[cam])} frames)"
    p50, p95, top = (float(last[f"latency_ms.{k}"]) for k in ("p50", "p95", "max"))
    assert 0 < p50 <= p95 <= top and math.isfinite(top), last
    assert last["latency_ms.from"] == "arrival"  # bag stamps, no /clock: not the node's clock
    assert 0 < float(last["first_estimate_s"]) < 60, last
