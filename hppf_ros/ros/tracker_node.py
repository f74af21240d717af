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

"""``tracker_node`` (node ``hppf_tracker``): multi-camera HPPF body tracking over ROS 2.

Run: ``ros2 run hppf_ros tracker_node --ros-args --params-file
$(ros2 pkg prefix hppf_ros)/share/hppf_ros/config/tracker.yaml`` (the declared defaults equal
that file, so with no file the node behaves the same). With an empty ``cameras`` parameter
it tracks what ``hppf humaneva2bag`` wrote, replayed by ``bag_player``, with no arguments.

The node is thin (design.md): it declares parameters (``hppf_ros.ros.params``), converts
messages (``hppf_ros.ros.inputs``), calls the core ``Tracker`` and publishes
(``hppf_ros.ros.outputs``). Threads:

- the executor thread runs the subscription callbacks: they only feed the synchroniser
  (``hppf_ros.ros.sync``: exact by default, or C++-faithful approximate) and, for a complete
  set, convert it to a ``FrameSet`` and put it into a one-slot mailbox. A set still waiting
  when a newer one is complete is dropped and counted, so a slow tracker never builds a
  queue and the latency stays one step plus one frame set;
- one worker thread takes the newest frame set, initialises or steps the tracker and
  publishes every output with the frame set's stamp (``~/joints`` last, which is what
  ``bag_player --lockstep`` waits for).

Inputs per camera ``<cam>``: ``<cam>/image_raw``, ``<cam>/camera_info`` (sensor-data QoS,
overridable with ``qos_overrides.<topic>.subscription.*``), extrinsics from the parameters
``extrinsics.<cam>.translation/rotation``, else the latched ``<cam>/extrinsics``
(geometry_msgs/TransformStamped), else ``/tf_static`` when tf2_msgs imports. Background
model: the latched ``<cam>/background`` frames (reliable, transient-local; ``hppf
humaneva2bag`` puts them in the bag, ``bag_player`` re-offers them) give that camera
HumanEva's Gaussian model, the same as ``hppf track`` learns from the same bag; before
(re)initialising the worker waits up to ``init.wait_s`` for them while the topic has a
publisher, and takes a camera's set once no frame arrived for
``inputs.BACKGROUND_SETTLE_S``. A camera without them keeps the adaptive model (blind for
its first ``observe.adaptive_warmup_frames`` frame sets); frames arriving mid-track are
used from the next (re)initialisation. ``/diagnostics`` ``background.<cam>`` says which
model each camera uses. Initial pose:
``/ground_truth/joints`` of the first frame set when published, else the latched
``~/initial_pose`` (PoseArray, 15 joints), else the ``initial_pose`` parameter. After a track
loss the tracker is re-initialised the same way and the body gets a new id (REP-155).

Bad input (wrong encoding, step or size, uncalibrated or non-finite CameraInfo, missing
extrinsics, duplicate or out-of-order stamps, a stopped camera) never stops the node: a
warning naming the topic and field (throttled per kind by ``warn_throttle_s``), the frame
set is skipped and counted in ``/diagnostics``, and tracking goes on when the input
recovers.
"""

from __future__ import annotations

import re
import sys
import threading
import time
import uuid
from collections import Counter, OrderedDict
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseArray, TransformStamped
from rclpy.node import Node
from rclpy.qos_overriding_options import QoSOverridingOptions
from sensor_msgs.msg import CameraInfo, Image, JointState
from visualization_msgs.msg import MarkerArray

from hppf_ros import rep155
from hppf_ros.camera.extrinsics import camera_pose_from_transform, optical_frame_id
from hppf_ros.config import ConfigError
from hppf_ros.data.messages import MessageError, header_stamp_ns, pose_array_to_joints
from hppf_ros.joints import N_JOINTS
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.ros import outputs, qos
from hppf_ros.ros.inputs import (
    BackgroundCollector,
    FrameAssembler,
    background_topic,
    camera_info_topic,
    error_kind,
    extrinsics_topic,
    image_topic,
)
from hppf_ros.ros.mailbox import LatestSlot
from hppf_ros.ros.params import declare_core, declare_extrinsics, declare_node
from hppf_ros.ros.sync import ApproximateTimeSynchronizer, ExactTimeSynchronizer, SyncedSet
from hppf_ros.tracker import Tracker

NODE_NAME = "hppf_tracker"
GROUND_TRUTH_TOPIC = "/ground_truth/joints"
#: With ``cameras`` empty, the camera set is fixed this long after the first image topic.
DISCOVERY_SETTLE_S = 1.0
#: A camera silent this long while the others deliver counts as stopped.
CAMERA_STOPPED_S = 2.0
#: Stamps further back than this from the newest set reset the sync (a looping replay).
JUMP_BACK_NS = 1_000_000_000
_GT_KEEP = 200
_IMAGE_TOPIC = re.compile(r"^/([^/]+)/image_raw$")


_BODY_ID = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


def new_body_id() -> str:
    """A REP-155 body id: the first 5 hex digits of a uuid4 (not from the filter's RNG).

    A ROS name token must not start with a digit, so uuids whose hex starts with one are
    skipped (6 in 16 start with a-f).
    """
    while True:
        token = uuid.uuid4().hex[:5]
        if token[0].isalpha():
            return token


def check_body_id(body_id: str) -> str:
    """``body_id`` if it can be a ROS name token (``/humans/bodies/<id>/...``)."""
    if not _BODY_ID.match(body_id):
        raise ConfigError(f"body_id: {body_id!r} is not a ROS name token (a letter, then "
                          f"letters, digits or '_')")
    return body_id


class TrackerNode(Node):
    """The tracking node; ``stop()`` ends the worker thread."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.config = declare_core(self)
        self.params = declare_node(self)
        self.tracker = Tracker(self.config)
        self.log = self.get_logger()
        self._lock = threading.Lock()
        self._slot: LatestSlot[tuple[Any, float]] = LatestSlot()
        self._warned: dict[str, float] = {}
        self.skipped: Counter[str] = Counter()
        self.processed = 0
        self.initialisations = 0
        self.track_losses = 0
        self._latencies_ms: list[float] = []
        self._process_times: list[float] = []
        self._last_estimate: Any = None
        self._ground_truth: OrderedDict[int, np.ndarray] = OrderedDict()
        self._initial_pose_msg: np.ndarray | None = None
        self._needs_init = True
        self._reset_markers = True
        self.body_id = check_body_id(self.params.body_id) if self.params.body_id else \
            new_body_id()
        self._joint_pub = None
        self._joint_pub_id = ""
        self.cameras: list[str] = []
        self.assembler: FrameAssembler | None = None
        self.sync: Any = None
        self._last_set_stamp: int | None = None
        self._last_message: dict[str, float] = {}
        self._overlay_pubs: dict[str, Any] = {}
        self._backgrounds: dict[str, BackgroundCollector] = {}
        self._background_used: dict[str, tuple[int, int]] = {}  # cam -> (version, frames)

        self.markers_pub = self.create_publisher(MarkerArray, "~/markers", qos.OUTPUT_QOS)
        self.joints_pub = self.create_publisher(PoseArray, "~/joints", qos.OUTPUT_QOS)
        self.body_pose_pub = self.create_publisher(TransformStamped, "~/body_pose",
                                                   qos.OUTPUT_QOS)
        self.primitives_pub = self.create_publisher(DiagnosticArray, "~/action_primitives",
                                                    qos.OUTPUT_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", qos.OUTPUT_QOS)
        self.create_subscription(PoseArray, GROUND_TRUTH_TOPIC, self._on_ground_truth,
                                 qos.OUTPUT_QOS)
        self.create_subscription(PoseArray, "~/initial_pose", self._on_initial_pose,
                                 qos.LATCHED_QOS)
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            TFMessage = None  # noqa: N806 - the optional message class
        if TFMessage is not None:
            self.create_subscription(TFMessage, "/tf_static", self._on_tf_static,
                                     qos.TF_STATIC_LISTENER_QOS)
        self._discovery_timer = None
        self._discovery_first_seen: float | None = None
        if self.params.cameras:
            self._start_inputs(self.params.cameras)
        else:
            self._discovery_timer = self.create_timer(0.1, self._discover_cameras)
        self.create_timer(self.params.diagnostics_period_s, self._publish_diagnostics)
        self._worker = threading.Thread(target=self._run, name="hppf_tracker_worker",
                                        daemon=True)
        self._worker.start()

    # ---------------------------------------------------------------- set-up

    def _discover_cameras(self) -> None:
        """With ``cameras`` empty: take every ``/<cam>/image_raw`` seen in the first second."""
        found = sorted(m.group(1) for name, types in self.get_topic_names_and_types()
                       if (m := _IMAGE_TOPIC.match(name)) and "sensor_msgs/msg/Image" in types)
        if not found:
            return
        now = time.monotonic()
        if self._discovery_first_seen is None:
            self._discovery_first_seen = now
        if now - self._discovery_first_seen >= DISCOVERY_SETTLE_S:
            self._discovery_timer.cancel()
            self.destroy_timer(self._discovery_timer)
            self.log.info(f"cameras discovered: {found}")
            self._start_inputs(found)

    def _start_inputs(self, cameras: list[str]) -> None:
        self.cameras = list(cameras)
        self.assembler = FrameAssembler(self.cameras, self.params.world_frame)
        n = 2 * len(self.cameras)
        if self.params.sync_mode == "exact":
            self.sync = ExactTimeSynchronizer(n, self.params.sync_queue_size, self._on_set)
        else:
            self.sync = ApproximateTimeSynchronizer(
                n, self.params.sync_queue_size, self._on_set,
                max_interval_ns=int(round(self.params.sync_slop_s * 1e9)))
        overrides = QoSOverridingOptions.with_default_policies()
        for i, cam in enumerate(self.cameras):
            pose = declare_extrinsics(self, cam)
            if pose is not None:
                try:
                    R, t = camera_pose_from_transform(np.array(pose[0]), np.array(pose[1]))
                except ValueError as err:
                    raise ConfigError(f"extrinsics.{cam}: {err}") from err
                self.assembler.set_extrinsics(cam, R, t, "parameters")
            self.create_subscription(
                Image, image_topic(cam), lambda m, i=2 * i: self._on_input(i, m),
                qos.SENSOR_QOS, qos_overriding_options=overrides)
            self.create_subscription(
                CameraInfo, camera_info_topic(cam), lambda m, i=2 * i + 1: self._on_input(i, m),
                qos.SENSOR_QOS, qos_overriding_options=overrides)
            self.create_subscription(
                TransformStamped, extrinsics_topic(cam),
                lambda m, cam=cam: self._on_extrinsics(m, extrinsics_topic(cam)),
                qos.LATCHED_QOS)
            self._overlay_pubs[cam] = self.create_publisher(Image, f"~/overlay/{cam}",
                                                            qos.OUTPUT_QOS)
            sub = self.create_subscription(
                Image, background_topic(cam), lambda m, cam=cam: self._on_background(cam, m),
                qos.BACKGROUND_QOS)
            self._backgrounds[cam] = BackgroundCollector(sub.topic_name)

    def _input_topic(self, index: int) -> str:
        cam = self.cameras[index // 2]
        return image_topic(cam) if index % 2 == 0 else camera_info_topic(cam)

    def warn(self, kind: str, text: str) -> None:
        """A warning, at most once per ``warn_throttle_s`` per kind."""
        now = time.monotonic()
        last = self._warned.get(kind)
        if last is None or now - last >= self.params.warn_throttle_s:
            self._warned[kind] = now
            self.log.warning(text)

    def _skip(self, kind: str, text: str) -> None:
        with self._lock:
            self.skipped[kind] += 1
        self.warn(kind, f"{text} (frame set skipped; {self.skipped[kind]} so far)")

    # ---------------------------------------------------------------- callbacks

    def _on_input(self, index: int, msg: Any) -> None:
        topic = self._input_topic(index)
        self._last_message[topic] = time.monotonic()
        stamp = header_stamp_ns(msg)
        if self._last_set_stamp is not None and stamp + JUMP_BACK_NS < self._last_set_stamp:
            self.warn("clock_jump", f"{topic}: field 'header.stamp' jumped back by "
                      f"{(self._last_set_stamp - stamp) / 1e9:.3f} s; restarting sync and track")
            self.sync.reset()
            self._last_set_stamp = None
            with self._lock:
                self.skipped["clock_jump"] += 1
                self._needs_init = True
        before = self.sync.statistics
        self.sync.add(index, stamp, msg)
        after = self.sync.statistics
        if after.duplicates[index] > before.duplicates[index]:
            self._skip("header.stamp.duplicate",
                       f"{topic}: field 'header.stamp' {stamp} ns repeats an earlier stamp")
        elif after.out_of_order[index] > before.out_of_order[index]:
            self._skip("header.stamp.out_of_order",
                       f"{topic}: field 'header.stamp' {stamp} ns is older than the last "
                       f"frame set")

    def _on_set(self, synced: SyncedSet) -> None:
        """A complete set: convert and hand over (no tracking here)."""
        self._last_set_stamp = synced.stamp_ns
        images, infos = synced.messages[0::2], synced.messages[1::2]
        try:
            frame_set = self.assembler.assemble(synced.stamp_ns, images, infos)
        except MessageError as err:
            self._skip(error_kind(err), str(err))
            return
        self._slot.put((frame_set, time.monotonic()))

    def _on_extrinsics(self, msg: Any, topic: str) -> None:
        try:
            camera = self.assembler.extrinsics_from_transform(msg, topic, topic)
        except MessageError as err:
            self.warn(f"extrinsics.{topic}", str(err))
            return
        if camera is None:
            self.warn(f"extrinsics.{topic}", f"{topic}: field 'child_frame_id' is "
                      f"{msg.child_frame_id!r}, expected one of "
                      f"{[optical_frame_id(c) for c in self.cameras]}")

    def _on_tf_static(self, msg: Any) -> None:
        if self.assembler is None:
            return
        for tf in msg.transforms:
            try:
                self.assembler.extrinsics_from_transform(tf, "/tf_static", "/tf_static")
            except MessageError as err:
                self.warn("extrinsics./tf_static", str(err))

    def _on_background(self, camera: str, msg: Any) -> None:
        collector = self._backgrounds[camera]
        try:
            with self._lock:
                collector.add(msg, time.monotonic())
        except MessageError as err:
            self.warn(f"background.{camera}", f"{err} (background frame ignored)")

    def _on_ground_truth(self, msg: PoseArray) -> None:
        try:
            joints = pose_array_to_joints(msg, GROUND_TRUTH_TOPIC)
        except MessageError as err:
            self.warn("ground_truth", str(err))
            return
        with self._lock:
            self._ground_truth[header_stamp_ns(msg)] = joints
            while len(self._ground_truth) > _GT_KEEP:
                self._ground_truth.popitem(last=False)

    def _on_initial_pose(self, msg: PoseArray) -> None:
        topic = self.resolve_topic_name("~/initial_pose")
        try:
            joints = pose_array_to_joints(msg, topic)
        except MessageError as err:
            self.warn("initial_pose", str(err))
            return
        with self._lock:
            self._initial_pose_msg = joints

    # ---------------------------------------------------------------- the worker

    def _initial_pose(self, stamp_ns: int) -> tuple[np.ndarray, str] | None:
        """The pose to (re)initialise at, waiting up to ``init.wait_s`` for ground truth."""
        deadline = time.monotonic() + self.params.init_wait_s
        while not self._slot.closed:
            gt_publisher = (self.params.init_use_ground_truth
                            and self.count_publishers(GROUND_TRUTH_TOPIC) > 0)
            with self._lock:
                if self.params.init_use_ground_truth and stamp_ns in self._ground_truth:
                    return self._ground_truth[stamp_ns], GROUND_TRUTH_TOPIC
                fallback = None
                if self._initial_pose_msg is not None:
                    fallback = self._initial_pose_msg, "~/initial_pose"
                elif self.params.initial_pose:
                    fallback = (np.array(self.params.initial_pose).reshape(N_JOINTS, 3),
                                "parameter initial_pose")
            if fallback is not None and not gt_publisher:
                return fallback
            if time.monotonic() >= deadline:
                return fallback
            time.sleep(0.01)
        return None

    def _run(self) -> None:
        while not self._slot.closed:
            item = self._slot.take(timeout_s=0.2)
            if item is None:
                continue
            frame_set, arrived = item
            try:
                self._process(frame_set, arrived)
            except Exception as err:  # noqa: BLE001 - one bad set must not end the node
                self._needs_init = True
                self._skip("tracker_error", f"tracker failed on frame set "
                           f"{frame_set.stamp_ns}: {type(err).__name__}: {err}")

    def _use_backgrounds(self) -> None:
        """Before (re)initialising: wait for announced background frames, hand new sets over.

        The tracker learns its Gaussian model from them at initialisation. Waits up to
        ``init.wait_s`` while a camera's ``<cam>/background`` has a publisher but its set
        has not settled. A set the tracker already has is not given again, so a
        re-initialisation keeps the models as they are (frames that joined a set late, or a
        new set, are given at the next one).
        """
        deadline = time.monotonic() + self.params.init_wait_s
        waiting: list[str] = []
        while not self._slot.closed:
            announced = {cam: self.count_publishers(c.topic) > 0
                         for cam, c in self._backgrounds.items()}
            now = time.monotonic()
            with self._lock:
                waiting = [cam for cam, c in self._backgrounds.items()
                           if not c.settled(now) and (announced[cam] or c.frames)]
            if not waiting or now >= deadline:
                break
            time.sleep(0.01)
        if waiting:
            self.warn("background.wait", f"background frames of {waiting} not complete within "
                      f"init.wait_s = {self.params.init_wait_s} s; using what arrived")
        with self._lock:
            fresh = {cam: (c.version, list(c.frames)) for cam, c in self._backgrounds.items()
                     if c.frames and self._background_used.get(cam) != (c.version, len(c.frames))}
        for cam, (version, frames) in fresh.items():
            self.tracker.set_background(cam, frames)
            with self._lock:
                self._background_used[cam] = (version, len(frames))
            self.log.info(f"camera {cam}: Gaussian background model from {len(frames)} "
                          f"frame(s) of {self._backgrounds[cam].topic}")

    def _process(self, frame_set: Any, arrived: float) -> None:
        if self._needs_init:
            self._use_backgrounds()
            found = self._initial_pose(frame_set.stamp_ns)
            if found is None:
                self._skip("initial_pose.missing",
                           f"frame set {frame_set.stamp_ns}: no initial pose "
                           f"({GROUND_TRUTH_TOPIC}, ~/initial_pose or the initial_pose "
                           f"parameter) within init.wait_s = {self.params.init_wait_s} s")
                return
            pose, source = found
            if self.tracker.shape is None:
                estimate = self.tracker.initialise(frame_set, pose)
            else:
                estimate = self.tracker.reinitialise(frame_set, pose)
            self._needs_init = False
            self.initialisations += 1
            self.log.info(f"body {self.body_id}: initialised from {source} at stamp "
                          f"{frame_set.stamp_ns}")
        else:
            estimate = self.tracker.step(frame_set)
        self._publish(frame_set, estimate)
        now = time.monotonic()
        with self._lock:
            self.processed += 1
            self._last_estimate = estimate
            self._latencies_ms.append((now - arrived) * 1e3)
            self._process_times.append(now)
            del self._latencies_ms[:-100]
            del self._process_times[:-100]
        if estimate.lost:
            self.track_losses += 1
            self.warn("lost", f"body {self.body_id}: track lost at stamp {frame_set.stamp_ns} "
                      f"(confidence {estimate.confidence:.3g}); re-initialising with a new id")
            self.body_id = new_body_id()
            self._reset_markers = True
            self._needs_init = True

    def _joint_states_publisher(self) -> Any:
        if self._joint_pub is None or self._joint_pub_id != self.body_id:
            if self._joint_pub is not None:
                self.destroy_publisher(self._joint_pub)
            self._joint_pub = self.create_publisher(
                JointState, rep155.joint_states_topic(self.body_id), qos.OUTPUT_QOS)
            self._joint_pub_id = self.body_id
        return self._joint_pub

    def _publish(self, frame_set: Any, estimate: Any) -> None:
        stamp, world, body = frame_set.stamp_ns, self.params.world_frame, self.body_id
        pose = forward_kinematics(estimate.params, self.tracker.shape)
        self._joint_states_publisher().publish(
            outputs.joint_state(estimate.params, stamp, world, body))
        self.markers_pub.publish(outputs.markers(
            estimate.joints15, pose, self.tracker.shape, estimate.part_confidence, stamp,
            world, body, reset=self._reset_markers))
        self._reset_markers = False
        self.body_pose_pub.publish(outputs.body_pose(estimate.params, stamp, world, body))
        self.primitives_pub.publish(outputs.action_primitives(estimate.action_primitives,
                                                              stamp, body))
        for view in frame_set.views:
            pub = self._overlay_pubs.get(view.name)
            if pub is not None and pub.get_subscription_count() > 0:
                pub.publish(outputs.overlay(view.image, view.camera, estimate.joints15, pose,
                                            self.tracker.shape, stamp,
                                            optical_frame_id(view.name)))
        self.joints_pub.publish(outputs.joints_pose_array(estimate.joints15, stamp, world))

    # ---------------------------------------------------------------- diagnostics

    def _stopped_cameras(self) -> list[str]:
        if not self._last_message:
            return []
        now = time.monotonic()
        newest = max(self._last_message.values())
        if now - newest > CAMERA_STOPPED_S:
            return []  # everything is quiet: the input ended, no camera singled out
        stopped = []
        for i in range(2 * len(self.cameras)):
            topic = self._input_topic(i)
            if now - self._last_message.get(topic, 0.0) > CAMERA_STOPPED_S:
                stopped.append(topic)
        return stopped

    def diagnostic_values(self) -> list[tuple[str, str]]:
        """The ``/diagnostics`` key/values (also what the tests read)."""
        with self._lock:
            latencies = list(self._latencies_ms)
            times = list(self._process_times)
            skipped = dict(self.skipped)
            estimate = self._last_estimate
            processed = self.processed
        rate = (len(times) - 1) / (times[-1] - times[0]) if len(times) > 1 and \
            times[-1] > times[0] else 0.0
        values = [
            ("body_id", self.body_id),
            ("cameras", ",".join(self.cameras)),
            ("frame_sets.processed", str(processed)),
            ("frame_sets.dropped", str(self._slot.dropped)),
            ("frame_sets.skipped", str(sum(skipped.values()))),
            ("frame_sets.incomplete",
             str(self.sync.statistics.incomplete_sets if self.sync else 0)),
            ("initialisations", str(self.initialisations)),
            ("track_losses", str(self.track_losses)),
            ("rate_hz", f"{rate:.3f}"),
            ("latency_ms.last", f"{latencies[-1]:.1f}" if latencies else "nan"),
            ("latency_ms.max", f"{max(latencies):.1f}" if latencies else "nan"),
            ("confidence", f"{estimate.confidence:.6g}" if estimate is not None else "nan"),
            ("stopped_inputs", ",".join(self._stopped_cameras())),
        ]
        values += [(f"background.{cam}", self._background_model(cam)) for cam in self.cameras]
        values += [(f"skipped.{k}", str(v)) for k, v in sorted(skipped.items())]
        if self.sync is not None:
            names = [self._input_topic(i) for i in range(2 * len(self.cameras))]
            values += [(f"sync.{k}", v) for k, v in self.sync.statistics.key_values(names)]
        return values

    def _background_model(self, camera: str) -> str:
        """``gaussian (N frames)`` or ``adaptive`` [``, N frames pending`` until re-init]."""
        with self._lock:
            used = self._background_used.get(camera)
            collector = self._backgrounds.get(camera)
            pending = (len(collector.frames) if collector is not None and collector.frames
                       and used != (collector.version, len(collector.frames)) else 0)
        text = "adaptive" if used is None else f"gaussian ({used[1]} frames)"
        return text + (f", {pending} frames pending" if pending else "")

    def _publish_diagnostics(self) -> None:
        values = self.diagnostic_values()
        stopped = self._stopped_cameras()
        for topic in stopped:
            self.warn(f"stopped.{topic}", f"{topic}: no message for more than "
                      f"{CAMERA_STOPPED_S:g} s while other inputs deliver")
        lost = self._last_estimate is not None and self._last_estimate.lost
        if not self.cameras:
            level, text = DiagnosticStatus.WARN, "waiting for camera topics"
        elif stopped or lost or self._needs_init:
            level = DiagnosticStatus.WARN
            text = ("inputs stopped: " + ", ".join(stopped)) if stopped else (
                "track lost" if lost else "waiting for an initial pose")
        else:
            level, text = DiagnosticStatus.OK, "tracking"
        stamp = self.get_clock().now().nanoseconds
        self.diag_pub.publish(outputs.diagnostics(
            stamp, f"{NODE_NAME}: tracking", self.body_id, level, text, values))

    def stop(self) -> None:
        """End the worker thread after its current step (call before ``destroy_node``).

        The step still publishes its outputs, so the context and the publishers must be
        alive until this returns.
        """
        self._slot.close()
        self._worker.join(timeout=30.0)


def main(argv: list[str] | None = None) -> int:
    """Console entry point ``tracker_node``: 0 after SIGINT/SIGTERM, 2 on a user error.

    The shutdown order (``hppf_ros.ros.shutdown``): the signal stops the executor, the worker
    finishes its step, the node is destroyed, then the context shuts down.
    """
    from rclpy.exceptions import ParameterException

    from hppf_ros.errors import HppfError
    from hppf_ros.ros.shutdown import Spinner, refuse, ros_session

    try:
        with ros_session(sys.argv if argv is None else argv) as stop:
            try:
                node = TrackerNode()
            except (ValueError, ParameterException) as err:  # a parameter's value or type
                return refuse("tracker_node", err)
            try:
                with Spinner([node], stop):
                    stop.wait()
            finally:
                node.stop()
                node.destroy_node()
    except HppfError as err:  # also from a callback, e.g. bad extrinsics.<cam> parameters
        return refuse("tracker_node", err)
    return 0


if __name__ == "__main__":
    sys.exit(main())
