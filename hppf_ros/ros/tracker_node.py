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

The node is a thin adapter (design.md): it declares parameters (``hppf_ros.ros.params``),
converts messages (``hppf_ros.ros.inputs``), feeds one ``hppf_ros.session.TrackSession``
(which decides when to initialise, re-initialise after a loss or a restart, which body id
is current, and counts) and publishes (``hppf_ros.ros.outputs``, ``/diagnostics`` from
``hppf_ros.ros.diagnostics``). Threads:

- the executor thread runs the subscription callbacks and the steady-clock timers: they only
  feed the synchroniser (``hppf_ros.ros.sync.CameraSynchronizer`` over C++-faithful
  approximate sync by default, or exact) and put a complete set, as its messages, into a
  one-slot mailbox. Raw images arrive serialized and only their headers are read
  (``inputs.image_from_cdr``: the pixels stay a view of the CDR buffer). A set still
  waiting when a newer one is complete is dropped and counted, so a slow tracker never
  builds a queue, the latency stays one step plus one frame set, and a dropped set costs
  no pixel conversion;
- one worker thread takes the newest set, converts it to a ``FrameSet``
  (``inputs.FrameAssembler``), attaches its ground truth, calls ``TrackSession.process``
  and publishes the step with the frame set's stamp (``~/joints`` last, which is what
  ``bag_player --lockstep`` waits for).

Inputs per camera (``cameras`` entries are namespaces ``<cam>`` or image topics such as
``/camera1/color/image_raw``, see ``inputs.camera_input``): the image (``transport.<cam>``:
raw ``sensor_msgs/Image``, or ``compressed``: ``sensor_msgs/CompressedImage`` on
``<image topic>/compressed``, decoded by OpenCV), ``<ns>/camera_info`` beside it (sensor-data
QoS kept two deep, ``qos.NODE_INPUT_QOS``, overridable with
``qos_overrides.<topic>.subscription.*``), extrinsics from the parameters
``extrinsics.<cam>.translation/rotation``, else the latched ``<ns>/extrinsics``
(geometry_msgs/TransformStamped), else, when tf2_msgs imports, the chain of ``/tf`` and
``/tf_static`` transforms from ``world_frame`` to the image's ``header.frame_id``
(``inputs.TransformTree``). Sets are of the cameras that deliver: a camera that lags
``sync.timeout_frames`` frame intervals is left out (while two or more deliver), named in
``/diagnostics`` ``cameras.missing`` and taken back with its next message; a set's stamp is
the first camera's (the first delivering one's while it is out). Every timer runs on the
steady clock, so with ``use_sim_time`` a paused ``/clock`` (a lock-step replay waiting for
this node) stops neither camera discovery, the synchroniser's time-outs nor diagnostics. Background
model: the latched ``<cam>/background`` frames (reliable, transient-local; ``hppf
humaneva2bag`` puts them in the bag, ``bag_player`` re-offers them) give that camera
HumanEva's Gaussian model, the same as ``hppf track`` learns from the same bag. Only the
first frame set waits for them, and briefly (``BACKGROUND_START_WAIT_S``: until the burst
already delivered has been taken, which is all of it in a lock-step replay); a live feed
starts at once with what arrived. Frames arriving later (a camera's set completes once no
frame came for ``inputs.BACKGROUND_SETTLE_S``; a looping replay's re-publication of the same
frames is no new set) are handed to the tracker before the next frame set, which uses them
without a re-initialisation. A camera without them keeps the adaptive model (blind for its
first ``observe.adaptive_warmup_frames`` frame sets). ``/diagnostics``
``background.<cam>`` says which model each camera uses. Initial pose:
``/ground_truth/joints`` of the frame set (matched by stamp, waited for up to
``init.wait_s`` while that topic has a publisher) when ``init.use_ground_truth``, else
the latched ``~/initial_pose`` (PoseArray, 15 joints), else the ``initial_pose`` parameter,
else (``init.source`` auto or detect) the person detected in the images: while nobody is
found the session is ``searching``, no body is published and ``~/joints`` answers the
frame set with an empty PoseArray; the session keeps up with the feed (``keep_up``: an
attempt inside the last one's duration is skipped, ``detection.busy``). After a track loss
the session re-initialises the same way and the body gets a new id (REP-155).

REP-155 outputs (``hppf_ros.ros.body_outputs``): per body id the latched
``/humans/bodies/<id>/urdf`` (once, from the body's shape), its joint states and, when
hri_msgs imports, its ``skeleton2d`` in the ``skeleton2d_camera`` image; ``/tf`` ``world ->
body_<id>`` when tf2_msgs imports and ``/humans/bodies/tracked`` when hri_msgs does. A new
id gets new topics and the old id's publishers are destroyed.

Restarts: a message stamped at or before the current sequence's first frame set, or more
than ``JUMP_BACK_NS`` before its last, starts a new sequence (a looping replay, a restarted
bag): the synchroniser is reset and the session re-initialises once (``restarts``). An older
stamp within the sequence is a stray message, dropped and counted as out of order.

Bad input (wrong encoding, step or size, uncalibrated or non-finite CameraInfo, missing
extrinsics, duplicate or out-of-order stamps, a stopped camera) never stops the node: a
warning naming the topic and field (throttled per kind by ``warn_throttle_s``); a camera
whose own messages are bad (or not yet placed) is left out of the frame set while
``MIN_VIEWS`` others remain (``cameras.left_out``), else the frame set is skipped; both are
counted in ``/diagnostics``, and tracking goes on when the input recovers.
"""

from __future__ import annotations

import dataclasses
import re
import sys
import threading
import time
from collections import Counter, OrderedDict
from typing import Any

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseArray, TransformStamped
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos_overriding_options import QoSOverridingOptions
from rclpy.serialization import deserialize_message
from sensor_msgs.msg import CameraInfo, CompressedImage, Image
from visualization_msgs.msg import MarkerArray

from hppf_ros.camera import Camera
from hppf_ros.camera.extrinsics import camera_pose_from_transform, optical_frame_id
from hppf_ros.config import ConfigError, TrackerConfig
from hppf_ros.data.messages import (
    MessageError,
    header_stamp_ns,
    image_to_array,
    pose_array_to_joints,
)
from hppf_ros.errors import HppfError
from hppf_ros.frame import CameraView, FrameSet
from hppf_ros.joints import N_JOINTS
from hppf_ros.likelihood.jit import PARALLEL_MIN_PARTICLES
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.model.params import N_PARAMS, PARAM_INDEX
from hppf_ros.model.shape import BodyShape
from hppf_ros.ros import dds, diagnostics, outputs, qos
from hppf_ros.ros.body_outputs import BodyOutputs
from hppf_ros.ros.inputs import (
    BACKGROUND_QUIET_S,
    TRANSPORTS,
    BackgroundCollector,
    CameraInfoCache,
    CameraInput,
    FrameAssembler,
    TransformTree,
    camera_inputs,
    compressed_to_array,
    error_kind,
    image_from_cdr,
)
from hppf_ros.ros.mailbox import LatestSlot
from hppf_ros.ros.params import (
    check_overrides,
    declare_core,
    declare_extrinsics,
    declare_node,
    declare_transport,
)
from hppf_ros.ros.shutdown import name_native_thread
from hppf_ros.ros.sync import (
    ABSENT,
    ApproximateTimeSynchronizer,
    CameraSynchronizer,
    ExactTimeSynchronizer,
    SyncedSet,
)
from hppf_ros.session import Step, TrackSession
from hppf_ros.tracker import MIN_VIEWS, Tracker

NODE_NAME = "hppf_tracker"
GROUND_TRUTH_TOPIC = "/ground_truth/joints"
#: With ``cameras`` empty, the camera set is fixed this long after the first image topic.
DISCOVERY_SETTLE_S = 1.0
#: A camera silent this long while the others deliver counts as stopped.
CAMERA_STOPPED_S = 2.0
#: A stamp this much before the sequence's newest set restarts it even inside its span.
JUMP_BACK_NS = 1_000_000_000
#: The first frame set waits at most this long for announced background frames [s].
BACKGROUND_START_WAIT_S = 0.5
#: Period of the steady timer that lets the synchroniser give up on a late camera [s].
SYNC_POLL_S = 0.02
_GT_KEEP = 200
_IMAGE_TOPIC = re.compile(r"^/([^/]+)/image_raw$")


def warm_up(config: TrackerConfig) -> float:
    """Run a throw-away tracker on a tiny made-up scene; the seconds it took.

    The first tracker step of a process pays for loading numba's compiled loops from their
    cache and for numba's own start-up (~0.9 s here), which a live node would otherwise add
    to its first estimate. The scene (two 96x72 cameras, a block of colour, one camera with
    a Gaussian background, ``PARALLEL_MIN_PARTICLES`` particles, so that the threaded
    builds load as well as the serial ones the refinement's 17 poses use) reaches every
    compiled loop with the argument types of real frames. Its tracker has its own random
    generator, so the node's estimates do not change.
    """
    start = time.perf_counter()
    width, height = 96, 72
    cameras = [Camera.look_at(f"warm_up{k}", np.array([4.0 * np.cos(a), 4.0 * np.sin(a), 1.5]),
                              np.array([0.0, 0.0, 1.0]), width, height, 110.0, 110.0,
                              width / 2, height / 2)
               for k, a in enumerate((0.3, 1.9))]
    room = np.random.default_rng(0).integers(40, 200, (height, width, 3), dtype=np.uint8)
    image = room.copy()
    image[20:60, 40:56] = (200, 60, 60)
    tracker = Tracker(dataclasses.replace(config, particles=PARALLEL_MIN_PARTICLES))
    tracker.set_background(cameras[0].name, room[None].repeat(3, axis=0))
    params = np.zeros(N_PARAMS)
    params[PARAM_INDEX["root_z"]] = 0.95
    for stamp in range(3):
        frame_set = FrameSet(stamp_ns=stamp, views=[CameraView(c.name, c, image)
                                                    for c in cameras])
        if stamp == 0:
            tracker.initialise(frame_set, params, shape=BodyShape.default())
        else:
            tracker.step(frame_set)
    return time.perf_counter() - start


class TrackerNode(Node):
    """The tracking node; ``stop()`` ends the worker thread."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        self.config = declare_core(self)
        self.params = declare_node(self)
        check_overrides(self)
        self.session = TrackSession(self.config, init_source=self.params.init_source,
                                    reacquire=True, keep_up=True,
                                    body_id=self.params.body_id or None)
        if self.params.initial_pose:
            self.session.set_initial_pose(
                np.array(self.params.initial_pose).reshape(N_JOINTS, 3),
                "parameter initial_pose")
        self.log = self.get_logger()
        self._lock = threading.Lock()
        self._slot: LatestSlot[tuple[SyncedSet, float]] = LatestSlot()
        self._warned: dict[str, float] = {}
        self._left_out: Counter[str] = Counter()
        self._times = diagnostics.StepTimes()
        self._ground_truth: OrderedDict[int, np.ndarray] = OrderedDict()
        self._detection_total_s = 0.0  # summed over the session's attempts, for the mean
        self.cameras: list[str] = []
        self.inputs: list[CameraInput] = []
        self.transports: dict[str, str] = {}
        # Timers that must run while /clock is paused (a lock-step replay waiting for us).
        self.steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._tree = TransformTree()  # /tf and /tf_static, filled before the cameras are known
        self.assembler: FrameAssembler | None = None
        self.sync: Any = None
        self._sequence: tuple[int, int] | None = None  # (first, last) set stamp [ns]
        self._last_message: dict[str, float] = {}
        self._overlay_pubs: dict[str, Any] = {}
        self._info_caches: dict[int, CameraInfoCache] = {}  # by input index
        self._backgrounds: dict[str, BackgroundCollector] = {}
        self._backgrounds_waited = False
        self._first_set_s: float | None = None  # monotonic s: the first complete frame set
        self._first_estimate_s: float | None = None  # from then to the first estimate out

        self.markers_pub = self.create_publisher(MarkerArray, "~/markers", qos.OUTPUT_QOS)
        self.joints_pub = self.create_publisher(PoseArray, "~/joints", qos.OUTPUT_QOS)
        self.body_pose_pub = self.create_publisher(TransformStamped, "~/body_pose",
                                                   qos.OUTPUT_QOS)
        self.primitives_pub = self.create_publisher(DiagnosticArray, "~/action_primitives",
                                                    qos.OUTPUT_QOS)
        self.diag_pub = self.create_publisher(DiagnosticArray, "/diagnostics", qos.OUTPUT_QOS)
        self.bodies = BodyOutputs(self, self.params.world_frame)
        if self.bodies.disabled:
            self.log.info("REP-155 outputs off (their message package does not import): "
                          + ", ".join(self.bodies.disabled))
        self.create_subscription(PoseArray, GROUND_TRUTH_TOPIC, self._on_ground_truth,
                                 qos.OUTPUT_QOS)
        self.create_subscription(PoseArray, "~/initial_pose", self._on_initial_pose,
                                 qos.LATCHED_QOS)
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            TFMessage = None  # noqa: N806 - the optional message class
        if TFMessage is not None:
            self.create_subscription(TFMessage, "/tf_static",
                                     lambda m: self._on_tf(m, "/tf_static", True),
                                     qos.TF_STATIC_LISTENER_QOS)
            self.create_subscription(TFMessage, "/tf", lambda m: self._on_tf(m, "/tf", False),
                                     qos.TF_LISTENER_QOS)
        self._discovery_timer = None
        self._discovery_first_seen: float | None = None
        if self.params.cameras:
            self._start_inputs(self.params.cameras)
        else:
            self._discovery_timer = self.create_timer(0.1, self._discover_cameras,
                                                      clock=self.steady)
        self.create_timer(self.params.diagnostics_period_s, self._publish_diagnostics,
                          clock=self.steady)
        self.create_timer(SYNC_POLL_S, self._poll_sync, clock=self.steady)
        self._worker = threading.Thread(target=self._run, name="hppf_tracker_worker",
                                        daemon=True)
        self._worker.start()

    @property
    def body_id(self) -> str:
        """The current body's REP-155 id (the session's)."""
        return self.session.body_id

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

    def _new_sync(self) -> CameraSynchronizer:
        p = self.params
        if p.sync_mode == "exact":
            def policy(n: int, callback: Any) -> Any:
                return ExactTimeSynchronizer(n, p.sync_queue_size, callback)
        else:
            def policy(n: int, callback: Any) -> Any:
                return ApproximateTimeSynchronizer(
                    n, p.sync_queue_size, callback,
                    max_interval_ns=int(round(p.sync_slop_s * 1e9)))
        return CameraSynchronizer(len(self.cameras), policy, self._on_set,
                                  timeout_frames=p.sync_timeout_frames)

    def _start_inputs(self, cameras: list[str]) -> None:
        self.inputs = camera_inputs(cameras)
        self.cameras = [c.name for c in self.inputs]
        reference = self.params.skeleton2d_camera
        if reference and reference not in self.cameras:
            raise ConfigError(f"skeleton2d_camera: {reference!r} is not one of the cameras "
                              f"{self.cameras}")
        self.assembler = FrameAssembler(self.inputs, self.params.world_frame, self._tree)
        self.sync = self._new_sync()
        overrides = QoSOverridingOptions.with_default_policies()
        for i, cam in enumerate(self.inputs):
            name = cam.name
            pose = declare_extrinsics(self, name)
            if pose is not None:
                try:
                    R, t = camera_pose_from_transform(np.array(pose[0]), np.array(pose[1]))
                except ValueError as err:
                    raise ConfigError(f"extrinsics.{name}: {err}") from err
                self.assembler.set_extrinsics(name, R, t, "parameters")
            transport = self.transports[name] = declare_transport(self, name, TRANSPORTS)
            if transport == "raw":  # serialized: read without rclpy's copy of the pixels
                self.create_subscription(
                    Image, cam.transport_topic(transport),
                    lambda m, i=2 * i: self._on_serialized_image(i, m),
                    qos.NODE_INPUT_QOS, qos_overriding_options=overrides, raw=True)
            else:
                self.create_subscription(
                    CompressedImage, cam.transport_topic(transport),
                    lambda m, i=2 * i: self._on_input(i, m),
                    qos.NODE_INPUT_QOS, qos_overriding_options=overrides)
            # serialized too: deserialised only when the calibration changes
            self._info_caches[2 * i + 1] = CameraInfoCache(
                lambda b: deserialize_message(b, CameraInfo))
            self.create_subscription(
                CameraInfo, cam.info_topic,
                lambda m, i=2 * i + 1: self._on_serialized_info(i, m),
                qos.NODE_INPUT_QOS, qos_overriding_options=overrides, raw=True)
            self.create_subscription(
                TransformStamped, cam.extrinsics_topic,
                lambda m, cam=cam: self._on_extrinsics(m, cam),
                qos.LATCHED_QOS)
            self._overlay_pubs[name] = self.create_publisher(Image, f"~/overlay/{name}",
                                                             qos.OUTPUT_QOS)
            sub = self.create_subscription(
                Image, cam.background_topic, lambda m, name=name: self._on_background(name, m),
                qos.BACKGROUND_QOS)
            self._backgrounds[name] = BackgroundCollector(sub.topic_name)
        self.log.info("inputs: " + "; ".join(
            f"{c.name}: {c.transport_topic(self.transports[c.name])} + {c.info_topic}"
            for c in self.inputs) + f" ({self.params.sync_mode} sync)")

    def _input_topic(self, index: int) -> str:
        cam = self.inputs[index // 2]
        return cam.transport_topic(self.transports[cam.name]) if index % 2 == 0 \
            else cam.info_topic

    def _decode(self, camera: str, msg: Any) -> np.ndarray:
        """The RGB pixels of ``camera``'s image message, by its transport."""
        cam = self.inputs[self.cameras.index(camera)]
        topic = cam.transport_topic(self.transports[camera])
        if self.transports[camera] == "compressed":
            return compressed_to_array(msg, topic)
        return image_to_array(msg, topic)

    def warn(self, kind: str, text: str) -> None:
        """A warning, at most once per ``warn_throttle_s`` per kind."""
        now = time.monotonic()
        last = self._warned.get(kind)
        if last is None or now - last >= self.params.warn_throttle_s:
            self._warned[kind] = now
            self.log.warning(text)

    def _skip(self, kind: str, text: str) -> None:
        """Count a frame set skipped before the session saw it (in the session's counters)."""
        with self._lock:
            count = self.session.count_skip(kind)
        self.warn(kind, f"{text} (frame set skipped; {count} so far)")

    # ---------------------------------------------------------------- callbacks

    def _starts_sequence(self, stamp: int) -> bool:
        """Whether a message stamped ``stamp`` [ns] belongs to a new sequence (see module)."""
        if self._sequence is None:
            return False
        first, last = self._sequence
        return stamp < last and (stamp <= first or stamp + JUMP_BACK_NS < last)

    def _on_input(self, index: int, msg: Any, stamp: int | None = None) -> None:
        """Feed one input message to the synchroniser (``stamp``: its header's, if read)."""
        topic = self._input_topic(index)
        self._last_message[topic] = time.monotonic()
        stamp = header_stamp_ns(msg) if stamp is None else stamp
        if self._starts_sequence(stamp):
            self.log.info(f"{topic}: field 'header.stamp' went back to {stamp} ns, before "
                          f"the frame sets so far: a new sequence (sync reset, one "
                          f"re-initialisation)")
            self.sync.reset()
            self._sequence = None
        before = self.sync.statistics
        self.sync.add(index, stamp, msg, time.monotonic())
        after = self.sync.statistics
        if after.duplicates[index] > before.duplicates[index]:
            self._skip("header.stamp.duplicate",
                       f"{topic}: field 'header.stamp' {stamp} ns repeats an earlier stamp")
        elif after.out_of_order[index] > before.out_of_order[index]:
            self._skip("header.stamp.out_of_order",
                       f"{topic}: field 'header.stamp' {stamp} ns is older than the last "
                       f"frame set")

    def _on_serialized_image(self, index: int, buffer: bytes) -> None:
        """A raw-transport image as CDR bytes: its header read, its pixels left in place."""
        try:
            msg = image_from_cdr(buffer, self._input_topic(index))
        except MessageError as err:
            self._last_message[self._input_topic(index)] = time.monotonic()
            self._skip(error_kind(err), str(err))
            return
        self._on_input(index, msg)

    def _on_serialized_info(self, index: int, buffer: bytes) -> None:
        """A CameraInfo as CDR bytes: deserialised only when its calibration changed."""
        try:
            stamp, msg = self._info_caches[index].read(buffer, self._input_topic(index))
        except MessageError as err:
            self._last_message[self._input_topic(index)] = time.monotonic()
            self._skip(error_kind(err), str(err))
            return
        self._on_input(index, msg, stamp)

    def _poll_sync(self) -> None:
        if self.sync is not None:
            self.sync.poll(time.monotonic())

    def _on_set(self, synced: SyncedSet) -> None:
        """A complete set (of the cameras that delivered): hand it over as it is.

        The pixels are converted by the worker when it takes the set (:meth:`_frame_set`),
        so a set that a newer one replaces in the mailbox before the tracker is free costs
        the executor nothing beyond reading the headers (at 20 sets per second into a 10 Hz
        tracker, half of them).
        """
        first = synced.stamp_ns if self._sequence is None else self._sequence[0]
        self._sequence = (first, synced.stamp_ns)
        now = time.monotonic()
        if self._first_set_s is None:
            self._first_set_s = now
        self._slot.put((synced, now))

    def _frame_set(self, synced: SyncedSet
                   ) -> tuple[FrameSet, dict[str, tuple[int, str]]] | None:
        """The frame set of ``synced`` and each image's (stamp, frame id); None if skipped."""
        present = [i for i in range(len(self.cameras))
                   if ABSENT not in synced.messages[2 * i:2 * i + 2]]
        images = [synced.messages[2 * i] for i in present]
        infos = [synced.messages[2 * i + 1] for i in present]
        left_out: list[MessageError] = []
        try:
            with self._lock:  # the extrinsics and the TF tree are filled by callbacks
                frame_set = self.assembler.assemble(
                    synced.stamp_ns, images, infos, cameras=[self.cameras[i] for i in present],
                    decode=self._decode, left_out=left_out, min_views=MIN_VIEWS)
        except MessageError as err:
            self._skip(error_kind(err), str(err))
            return None
        for err in left_out:
            kind = error_kind(err)
            with self._lock:
                self._left_out[kind] += 1
                count = self._left_out[kind]
            # throttled apart from a skip of the same kind: a set skipped for a camera's
            # missing extrinsics must not hide that the next sets track without it
            self.warn(f"left_out.{kind}", f"{err} (camera left out of frame set "
                      f"{synced.stamp_ns}, the others tracked; {count} so far)")
        kept = {v.name for v in frame_set.views}
        headers = {self.cameras[i]: (header_stamp_ns(im), im.header.frame_id)
                   for i, im in zip(present, images, strict=True) if self.cameras[i] in kept}
        return frame_set, headers

    def _on_extrinsics(self, msg: Any, cam: CameraInput) -> None:
        topic = self.resolve_topic_name(cam.extrinsics_topic)
        try:
            with self._lock:
                self.assembler.extrinsics_from_transform(msg, topic, topic, camera=cam.name)
        except MessageError as err:
            self.warn(f"extrinsics.{topic}", str(err))

    def _on_tf(self, msg: Any, topic: str, static: bool) -> None:
        """Every transform joins the tree (cameras may be configured after it arrived)."""
        for tf in msg.transforms:
            try:
                with self._lock:
                    self._tree.add(tf, static, topic)
            except MessageError as err:
                self.warn(f"extrinsics.{topic}", str(err))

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
        stamp = header_stamp_ns(msg)
        with self._lock:
            self._ground_truth[stamp] = joints
            self._ground_truth.move_to_end(stamp)  # a replay's second pass is the newest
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
            self.session.set_initial_pose(joints, "~/initial_pose")

    # ---------------------------------------------------------------- the worker

    def _run(self) -> None:
        name_native_thread("hppf_worker")
        try:
            self.log.info(f"warm-up: {warm_up(self.config):.2f} s (compiled loops loaded)")
        except Exception as err:  # noqa: BLE001 - only the first estimate is slower without
            self.log.warning(f"warm-up failed ({type(err).__name__}: {err}); the first "
                             f"frame set pays for loading the compiled loops")
        while not self._slot.closed:
            item = self._slot.take(timeout_s=0.2)
            if item is None:
                continue
            synced, arrived = item
            taken = time.monotonic()
            built = self._frame_set(synced)
            del item, synced  # the set's CDR buffers: the frame set holds its own pixels
            if built is None:
                continue
            frame_set, headers = built
            try:
                self._process(frame_set, (arrived, taken), headers)
            except Exception as err:  # noqa: BLE001 - one bad set must not end the node
                with self._lock:
                    self.session.state = "reacquiring"  # the filter's state is unknown now
                self._skip("tracker_error", f"tracker failed on frame set "
                           f"{frame_set.stamp_ns}: {type(err).__name__}: {err}")

    def _wait(self, ready: Any, timeout_s: float | None = None) -> bool:
        """Poll ``ready()`` every 10 ms for up to ``timeout_s`` (``init.wait_s``); its answer."""
        deadline = time.monotonic() + (self.params.init_wait_s if timeout_s is None
                                       else timeout_s)
        while not ready() and not self._slot.closed:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.01)
        return True

    def _with_ground_truth(self, frame_set: FrameSet) -> FrameSet:
        """``frame_set`` with its ``/ground_truth/joints`` pose, if one came for its stamp.

        Only a frame set that (re)initialises waits for it (up to ``init.wait_s``, while
        the topic has a publisher); the others take what is there.
        """
        stamp = frame_set.stamp_ns

        def arrived() -> bool:
            with self._lock:
                return stamp in self._ground_truth

        if self.session.needs_pose and self.count_publishers(GROUND_TRUTH_TOPIC) > 0:
            self._wait(arrived)
        with self._lock:
            joints = self._ground_truth.get(stamp)
        return frame_set if joints is None else dataclasses.replace(frame_set,
                                                                    ground_truth=joints)

    def _use_backgrounds(self) -> None:
        """Hand new background sets to the session; only the first start waits, briefly.

        The first frame set the node tracks waits (up to ``BACKGROUND_START_WAIT_S``, at
        most ``init.wait_s``) until every camera whose ``<cam>/background`` has a publisher
        holds frames and none came for ``inputs.BACKGROUND_QUIET_S``: a lock-step replay
        delivered the whole burst before its first frame set, so the node starts with the
        model ``hppf track`` learns from the same bag; a live feed whose frames are late
        starts at once with what is there (the adaptive model for the others). After that
        nothing waits: a set that changed and settled (``inputs.BACKGROUND_SETTLE_S``) is
        handed over before the next frame set and the tracker swaps that camera's model
        at once (``Tracker.set_background``), without a re-initialisation.
        """
        quiet_s = None
        if not self._backgrounds_waited:
            self._backgrounds_waited = True
            quiet_s = BACKGROUND_QUIET_S
            waiting: list[str] = []

            def quiet() -> bool:
                announced = {cam: self.count_publishers(c.topic) > 0
                             for cam, c in self._backgrounds.items()}
                now = time.monotonic()
                with self._lock:
                    waiting[:] = [cam for cam, c in self._backgrounds.items()
                                  if not c.settled(now, quiet_s)
                                  and (announced[cam] or c.frames)]
                return not waiting

            if not self._wait(quiet, min(BACKGROUND_START_WAIT_S, self.params.init_wait_s)):
                self.log.info(f"background frames of {waiting} not complete "
                              f"{BACKGROUND_START_WAIT_S:g} s after the first frame set: "
                              f"tracking with what arrived, later frames refine the model")
        now = time.monotonic()
        for cam, collector in self._backgrounds.items():
            with self._lock:
                frames = collector.take() if collector.settled(now, quiet_s) else None
            if frames is None:
                continue
            try:
                self.session.set_background(cam, frames)
            except HppfError as err:  # e.g. frames of another size than the camera's images
                self.warn(f"background.{cam}", f"{collector.topic}: {err} (background "
                          f"frames ignored, the camera keeps its model)")
                continue
            self.log.info(f"camera {cam}: Gaussian background model from {len(frames)} "
                          f"frame(s) of {collector.topic}")

    def _process(self, frame_set: FrameSet, arrived: tuple[float, float],
                 headers: dict[str, tuple[int, str]]) -> None:
        """Track one frame set and publish it; ``arrived``: (complete, taken) monotonic s."""
        if self.params.init_use_ground_truth:
            frame_set = self._with_ground_truth(frame_set)
        self._use_backgrounds()
        attempts = self.session.counters.detections
        step = self.session.process(frame_set)
        with self._lock:
            if self.session.counters.detections > attempts:
                self._detection_total_s += self.session.counters.detection_seconds
        if step.estimate is None and step.reason.startswith("detection."):
            self._publish_nobody(frame_set.stamp_ns)
            self._answered(frame_set.stamp_ns, arrived)
            return
        if step.estimate is None:
            self.warn(step.reason, f"frame set {frame_set.stamp_ns}: no initial pose "
                      f"({GROUND_TRUTH_TOPIC}, ~/initial_pose or the initial_pose parameter)"
                      f" (frame set skipped; {self.session.counters.skipped[step.reason]} "
                      f"so far)")
            return
        if step.event == "initialised":
            self.log.info(f"body {step.body_id}: initialised from {step.source} at stamp "
                          f"{frame_set.stamp_ns}")
        self._publish(step, headers)
        self._answered(frame_set.stamp_ns, arrived, estimate=True)
        if self.session.state == "lost":
            self.warn("lost", f"body {step.body_id}: track lost at stamp {frame_set.stamp_ns} "
                      f"(confidence {step.estimate.confidence:.3g}); re-initialising with a "
                      f"new id")

    def _answered(self, stamp_ns: int, arrived: tuple[float, float],
                  estimate: bool = False) -> None:
        """Record a published step: its latency and time, and the first estimate's delay.

        ``arrived``: when the set was complete and when the worker took it (monotonic s).
        """
        done, clock_ns = time.monotonic(), self.get_clock().now().nanoseconds
        with self._lock:
            self._times.add(arrived[0], done, stamp_ns, clock_ns, taken_s=arrived[1])
            if estimate and self._first_estimate_s is None and self._first_set_s is not None:
                self._first_estimate_s = done - self._first_set_s

    def _reference_view(self, frame_set: FrameSet,
                        headers: dict[str, tuple[int, str]]) -> tuple[Any, int, str] | None:
        """The skeleton2d camera, its image stamp and frame id, if it is in ``frame_set``."""
        name = self.params.skeleton2d_camera or (self.cameras[0] if self.cameras else "")
        if name not in frame_set.camera_names or name not in headers:
            return None
        return (frame_set.view(name).camera, *headers[name])

    def _publish_nobody(self, stamp: int) -> None:
        """Searching: no body, no id; an empty ``~/joints`` answers the frame set.

        The empty PoseArray (no poses) says "nobody at this stamp" to a consumer that pairs
        every frame set with an answer (``bag_player --lockstep`` waits for it).
        """
        self.bodies.nobody(stamp)
        self.joints_pub.publish(outputs.no_joints(stamp, self.params.world_frame))

    def _publish(self, step: Step, headers: dict[str, tuple[int, str]]) -> None:
        """Every output of one step, stamped with its frame set; ``~/joints`` last."""
        frame_set, estimate, body = step.frame_set, step.estimate, step.body_id
        stamp, world = frame_set.stamp_ns, self.params.world_frame
        shape = self.session.tracker.shape
        pose = forward_kinematics(estimate.params, shape)
        body_pose = self.bodies.publish(body, estimate.params, estimate.joints15, shape, stamp,
                                        tracked=not estimate.lost,
                                        reference=self._reference_view(frame_set, headers))
        self.markers_pub.publish(outputs.markers(
            estimate.joints15, pose, shape, estimate.part_confidence, stamp, world, body,
            reset=step.new_body))
        self.body_pose_pub.publish(body_pose)  # the transform /tf carries
        self.primitives_pub.publish(outputs.action_primitives(estimate.action_primitives,
                                                              stamp, body))
        for view in frame_set.views:
            pub = self._overlay_pubs.get(view.name)
            if pub is not None and pub.get_subscription_count() > 0:
                pub.publish(outputs.overlay(view.image, view.camera, estimate.joints15, pose,
                                            shape, stamp, optical_frame_id(view.name)))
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

    def _stopped_text(self, topic: str, stopped: list[str]) -> str:
        """Why ``topic`` is silent: an image whose camera_info still arrives points at DDS."""
        for i, cam in enumerate(self.inputs):
            info = cam.info_topic
            if topic == self._input_topic(2 * i) and info in self._last_message \
                    and info not in stopped:
                return dds.large_messages_text(topic, CAMERA_STOPPED_S)
        return (f"{topic}: no message for more than {CAMERA_STOPPED_S:g} s "
                "while other inputs deliver")

    def _background_text(self, camera: str) -> str:
        """The session's model of ``camera`` [``, N frames pending`` until re-init]."""
        pending = self._backgrounds[camera].pending if camera in self._backgrounds else 0
        text = self.session.background_model(camera)
        return text + (f", {pending} frames pending" if pending else "")

    def snapshot(self) -> diagnostics.NodeSnapshot:
        """What ``/diagnostics`` reports now (also what the tests read)."""
        session = self.session
        with self._lock:
            estimate = session.last_estimate
            names = [self._input_topic(i) for i in range(2 * len(self.cameras))]
            return diagnostics.NodeSnapshot(
                body_id=session.body_id, state=session.state, cameras=list(self.cameras),
                counters=dataclasses.replace(session.counters),
                skipped=dict(session.counters.skipped), dropped=self._slot.dropped,
                incomplete=self.sync.statistics.incomplete_sets if self.sync else 0,
                times=self._times.values(),
                confidence=None if estimate is None else estimate.confidence,
                lost=estimate is not None and estimate.lost,
                stopped=self._stopped_cameras(),
                missing=[self.cameras[c] for c in self.sync.absent_cameras()] if self.sync
                else [],
                backgrounds={cam: self._background_text(cam) for cam in self.cameras},
                first_estimate_s=self._first_estimate_s, left_out=dict(self._left_out),
                detection_mean_s=(self._detection_total_s / session.counters.detections
                                  if session.counters.detections else None),
                sync=self.sync.key_values(names) if self.sync else [])

    def diagnostic_values(self) -> list[tuple[str, str]]:
        """The ``/diagnostics`` key/values."""
        return diagnostics.values(self.snapshot())

    def _publish_diagnostics(self) -> None:
        snap = self.snapshot()
        for topic in snap.stopped:
            self.warn(f"stopped.{topic}", self._stopped_text(topic, snap.stopped))
        level, text = diagnostics.status(snap)
        stamp = self.get_clock().now().nanoseconds
        self.diag_pub.publish(outputs.diagnostics(
            stamp, f"{NODE_NAME}: tracking", snap.body_id, level, text,
            diagnostics.values(snap)))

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

    from hppf_ros.ros.shutdown import Spinner, refuse, ros_session

    try:
        with ros_session(sys.argv if argv is None else argv, dds_role="tracker") as stop:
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
