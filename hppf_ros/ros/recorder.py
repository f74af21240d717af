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

"""A result recorder: subscribes to the tracker node's outputs and keeps them in memory.

``hppf demo`` (``hppf_ros.demo``) replays a bag through the real ``tracker_node`` over DDS
and needs what the node said: the 15 joints of every estimate (``~/joints``, with the
arrival time, for frames per second) and a few overlay images (``~/overlay/<cam>``, only
for the stamps asked for: the node draws overlays only while someone subscribes, so the
recorder subscribes to them but keeps just the snapshots). It runs its own rclpy context
and executor thread, so it can live inside a non-ROS program and be stopped cleanly.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterable
from typing import Any

import numpy as np

from hppf_ros.data.messages import header_stamp_ns, image_to_array, pose_array_to_joints
from hppf_ros.ros import qos


class ResultRecorder:
    """Collects ``/<node>/joints`` and selected ``/<node>/overlay/<cam>`` images.

    ``joints``: ``{stamp_ns: (15, 3) m}``; ``arrivals``: ``{stamp_ns: monotonic s}``;
    ``overlays``: ``{cam: {stamp_ns: (H, W, 3) uint8 RGB}}`` for ``snapshot_stamps``.
    """

    def __init__(self, node_name: str = "hppf_tracker", cameras: Iterable[str] = (),
                 snapshot_stamps: Iterable[int] = ()) -> None:
        self.node_name = node_name.strip("/")
        self.cameras = list(cameras)
        self.snapshot_stamps = set(int(s) for s in snapshot_stamps)
        self.joints: dict[int, np.ndarray] = {}
        self.arrivals: dict[int, float] = {}
        self.overlays: dict[str, dict[int, np.ndarray]] = {c: {} for c in self.cameras}
        self._lock = threading.Lock()
        self._context: Any = None
        self._node: Any = None
        self._executor: Any = None
        self._thread: threading.Thread | None = None

    @property
    def joints_topic(self) -> str:
        """``/<node>/joints``."""
        return f"/{self.node_name}/joints"

    def overlay_topic(self, camera: str) -> str:
        """``/<node>/overlay/<cam>``."""
        return f"/{self.node_name}/overlay/{camera}"

    def start(self) -> ResultRecorder:
        """Create the subscriptions and spin them in a background thread."""
        import rclpy
        from geometry_msgs.msg import PoseArray
        from rclpy.executors import SingleThreadedExecutor
        from sensor_msgs.msg import Image

        self._context = rclpy.Context()
        rclpy.init(context=self._context)
        self._node = rclpy.create_node("hppf_demo_recorder", context=self._context)
        self._node.create_subscription(PoseArray, self.joints_topic, self._on_joints,
                                       qos.OUTPUT_QOS)
        for cam in self.cameras:
            self._node.create_subscription(
                Image, self.overlay_topic(cam),
                lambda msg, cam=cam: self._on_overlay(cam, msg), qos.OUTPUT_QOS)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)
        self._thread = threading.Thread(target=self._spin, name="hppf_demo_recorder",
                                        daemon=True)
        self._thread.start()
        return self

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            self._executor.spin()
        except ExternalShutdownException:
            pass

    def _on_joints(self, msg: Any) -> None:
        stamp = header_stamp_ns(msg)
        if not msg.poses:   # the node answers a frame set while searching: nobody there
            with self._lock:
                self.arrivals.setdefault(stamp, time.monotonic())
            return
        joints = pose_array_to_joints(msg, self.joints_topic)
        with self._lock:
            self.joints[stamp] = joints
            self.arrivals.setdefault(stamp, time.monotonic())

    def _on_overlay(self, camera: str, msg: Any) -> None:
        stamp = header_stamp_ns(msg)
        if stamp in self.snapshot_stamps:
            image = image_to_array(msg, self.overlay_topic(camera))
            with self._lock:
                self.overlays[camera][stamp] = image

    def count(self) -> int:
        """Estimates received so far."""
        with self._lock:
            return len(self.joints)

    def wait_for(self, stamps: Iterable[int], timeout_s: float) -> bool:
        """Block until every stamp has its joints (True) or ``timeout_s`` passed (False)."""
        wanted = set(stamps)
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            with self._lock:
                if wanted <= set(self.joints):
                    return True
            time.sleep(0.05)
        return False

    def stop(self) -> None:
        """Shut the context down and join the spin thread."""
        if self._context is None:
            return
        if self._executor is not None:
            self._executor.shutdown(timeout_sec=1.0)
        if self._node is not None:
            self._node.destroy_node()
        self._context.try_shutdown()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        self._context = None

    def __enter__(self) -> ResultRecorder:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
