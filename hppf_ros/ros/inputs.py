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

"""Synchronised messages -> ``FrameSet``: the node's input boundary, validated once, ROS-free.

The node's synchroniser hands over one Image and one CameraInfo per camera; this module
checks them against each other and against the extrinsics it holds and builds the
``FrameSet`` the tracker consumes, exactly as ``hppf_ros.data.bag.reader`` does from a bag
(same conversions: ``image_to_array``, ``camera_from_info_message``,
``transform_to_extrinsics``), so the node and ``hppf track`` see identical cameras and
pixels. Every problem is a ``MessageError`` naming the topic and the field; the node
counts it by ``kind`` and skips that frame set. ``BackgroundCollector`` gathers a camera's
``<cam>/background`` frames (HumanEva's empty-room recordings, which ``hppf humaneva2bag``
puts in the bag) for the Gaussian background model. Nothing here imports rclpy, so all of
it is unit-testable with rosbags messages.

Real rigs (issue 13): ``camera_input`` turns a ``cameras`` entry (a namespace ``C1`` or a
full image topic ``/camera1/color/image_raw``) into the camera's topics; ``TransformTree``
holds ``/tf`` and ``/tf_static`` and composes the chain from the world frame to each image's
``header.frame_id`` (tf2_ros has no Python wheel, and the chain is a few matrix products);
``compressed_to_array`` decodes ``sensor_msgs/CompressedImage`` with OpenCV.
"""

from __future__ import annotations

import dataclasses
import re
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from hppf_ros.camera.extrinsics import optical_frame_id
from hppf_ros.config import ConfigError
from hppf_ros.data.bag import topics
from hppf_ros.data.messages import (
    MessageError,
    camera_from_info_message,
    header_stamp_ns,
    image_to_array,
    transform_to_extrinsics,
)
from hppf_ros.frame import CameraView, FrameSet


def image_topic(camera: str) -> str:
    """Relative input topic of a camera's images (resolved in the node's namespace).

    The bag's absolute name without its leading slash, so a bag replayed into a node in
    the root namespace lines up and a namespaced node can be remapped as a whole.
    """
    return topics.image_topic(camera).lstrip("/")


def camera_info_topic(camera: str) -> str:
    """Relative input topic of a camera's calibration."""
    return topics.camera_info_topic(camera).lstrip("/")


def extrinsics_topic(camera: str) -> str:
    """Relative latched topic of a camera's world -> optical-frame transform."""
    return f"{camera}/extrinsics"


def background_topic(camera: str) -> str:
    """Relative latched topic of a camera's background (empty-room) frames."""
    return topics.background_topic(camera).lstrip("/")


#: A camera's background frames count as complete once none arrived for this long.
BACKGROUND_SETTLE_S = 1.0
#: A burst already delivered to the node's reader is taken back-to-back by the executor
#: (milliseconds apart), so this much quiet means the frames held are all that arrived.
BACKGROUND_QUIET_S = 0.1


class BackgroundCollector:
    """One camera's ``<cam>/background`` frames: the set the Gaussian model is learnt from.

    A publisher sends all of a camera's frames in one burst with one stamp (a bag's are
    latched: a late joiner gets the whole burst at once), and nothing in the messages says
    how many there are. So a set counts as complete once it has *settled*: no frame for
    ``settle_s``; a frame arriving later (a reliable repair) still joins it. A frame with
    another stamp starts a new set. A repeat of the set's first frame is a re-publication
    (a looping replay offers the latched frames again at every pass): frames equal to the
    held ones, in order, change nothing, so the set stays settled and a re-initialisation
    neither waits for it nor learns the same model again; the first frame that differs makes
    a new set of the frames repeated so far plus it, so a set never holds a recording twice.
    ``version`` counts the sets started (0: none yet); :meth:`take` hands a set over once.
    """

    def __init__(self, topic: str, settle_s: float = BACKGROUND_SETTLE_S) -> None:
        self.topic = topic
        self.settle_s = settle_s
        self.frames: list[np.ndarray] = []
        self.stamp_ns: int | None = None
        self.version = 0
        self._last_arrival: float | None = None
        self._repeated: int | None = None  # frames of a re-publication matched so far
        self._taken: tuple[int, int] | None = None  # (version, frames) last handed over

    def add(self, msg: Any, now: float) -> None:
        """Take one Image (``now``: monotonic seconds); ``MessageError`` if it is unusable.

        A frame that is no valid image, or whose size differs from the set's first, is
        rejected and leaves the set as it was.
        """
        image = image_to_array(msg, self.topic)
        stamp = header_stamp_ns(msg)
        if stamp != self.stamp_ns:
            self._start(stamp, [])
        else:
            first = self.frames[0].shape
            if image.shape != first:
                field = "width" if image.shape[1] != first[1] else "height"
                raise MessageError(self.topic, field,
                                   f"frame {len(self.frames)} is {image.shape[1]}x"
                                   f"{image.shape[0]} px, the set's first frame "
                                   f"{first[1]}x{first[0]}")
            if np.array_equal(image, self.frames[0]):
                self._repeated = 1
                return
            if self._repeated is not None:
                k = self._repeated
                if k < len(self.frames) and np.array_equal(image, self.frames[k]):
                    self._repeated = k + 1
                    return
                self._start(stamp, self.frames[:k])
        self.frames.append(image)
        self._last_arrival = now

    def _start(self, stamp: int, frames: list[np.ndarray]) -> None:
        self.frames, self.stamp_ns = list(frames), stamp
        self.version += 1
        self._repeated = None

    def settled(self, now: float, quiet_s: float | None = None) -> bool:
        """Whether the set has frames and none arrived for ``quiet_s`` (default ``settle_s``)."""
        quiet = self.settle_s if quiet_s is None else quiet_s
        return (bool(self.frames) and self._last_arrival is not None
                and now - self._last_arrival >= quiet)

    @property
    def pending(self) -> int:
        """Frames of a set not handed over by :meth:`take` yet (0: nothing new)."""
        new = bool(self.frames) and self._taken != (self.version, len(self.frames))
        return len(self.frames) if new else 0

    def take(self) -> list[np.ndarray] | None:
        """The set's frames if they changed since the last ``take``, else None."""
        if not self.pending:
            return None
        self._taken = (self.version, len(self.frames))
        return list(self.frames)


def error_kind(err: MessageError) -> str:
    """A short counter name for a rejected frame set: ``<topic leaf>.<field>``.

    E.g. ``image_raw.encoding``, ``camera_info.camera_info``, ``extrinsics.transform``;
    the diagnostics count skipped frame sets per kind.
    """
    leaf = err.topic.rstrip("/").rsplit("/", 1)[-1]
    return f"{leaf}.{err.field.split('.')[0].split('[')[0]}"


# ------------------------------------------------------------------ camera topics

#: Transports a camera's images can arrive by (``transport.<cam>``).
TRANSPORTS = ("raw", "compressed")
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_]*$")


@dataclasses.dataclass(frozen=True)
class CameraInput:
    """One camera's topics and the name it goes by in frame sets, parameters and diagnostics.

    ``name`` keys ``extrinsics.<name>.*``, ``transport.<name>``, ``~/overlay/<name>`` and the
    frame set's view; ``frame_id`` is the optical frame assumed when an image's
    ``header.frame_id`` is empty.
    """

    name: str
    image_topic: str
    info_topic: str
    extrinsics_topic: str
    background_topic: str

    @property
    def frame_id(self) -> str:
        """The default optical frame, ``<name>_optical_frame``."""
        return optical_frame_id(self.name)

    def transport_topic(self, transport: str) -> str:
        """The topic images arrive on by ``transport`` (image_transport's naming)."""
        return self.image_topic if transport == "raw" else f"{self.image_topic}/{transport}"


def camera_input(entry: str) -> CameraInput:
    """The topics of a ``cameras`` entry; ``ConfigError`` for one that names no camera.

    An entry whose last segment starts with ``image`` (``/camera1/color/image_raw``,
    ``cam/image_rect_color``) is the image topic itself, its camera_info, extrinsics and
    background beside it in its namespace, and the camera is named after the namespace
    (``camera1_color``). Any other entry is a namespace as ``hppf humaneva2bag`` writes them
    (``C1``: ``C1/image_raw``, ``C1/camera_info``), named as given.
    """
    text = str(entry).strip()
    parts = [p for p in text.split("/") if p]
    if parts and parts[-1].startswith("image"):
        namespace = text[: text.rstrip("/").rindex("/")] if len(parts) > 1 else ""
        name = "_".join(parts[:-1])
        if not namespace or not _NAME.match(name):
            raise ConfigError(f"cameras: {entry!r} is an image topic without a namespace "
                              f"naming its camera (expected e.g. /camera1/color/image_raw)")
        image = text.rstrip("/")
        return CameraInput(name, image, f"{namespace}/camera_info",
                           f"{namespace}/extrinsics", f"{namespace}/background")
    if not _NAME.match(text):
        raise ConfigError(f"cameras: {entry!r} is neither a camera namespace (letters, digits, "
                          f"'_') nor an image topic (.../image_raw)")
    return CameraInput(text, image_topic(text), camera_info_topic(text),
                       extrinsics_topic(text), background_topic(text))


def camera_inputs(entries: Sequence[str]) -> list[CameraInput]:
    """``camera_input`` of every entry; ``ConfigError`` when two name the same camera."""
    inputs = [camera_input(e) for e in entries]
    names = [c.name for c in inputs]
    for entry, name in zip(entries, names, strict=True):
        if names.count(name) > 1:
            raise ConfigError(f"cameras: {entry!r} and another entry both name camera "
                              f"{name!r}")
    return inputs


def compressed_to_array(msg: Any, topic: str) -> np.ndarray:
    """``(H, W, 3)`` uint8 RGB of a sensor_msgs/CompressedImage (jpeg, png: OpenCV decodes).

    OpenCV decodes colour images to BGR whatever ``format`` says the source encoding was
    (image_transport writes e.g. ``rgb8; jpeg compressed bgr8``), so the channels are
    swapped here; a grey image comes out as three equal channels.
    """
    import cv2

    data = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    if data.size == 0:
        raise MessageError(topic, "data", "is empty")
    image = cv2.imdecode(data, cv2.IMREAD_COLOR)
    if image is None:
        raise MessageError(topic, "data", f"{data.size} bytes OpenCV cannot decode as an "
                           f"image (format {str(msg.format)!r})")
    return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)


# ------------------------------------------------------------- serialized images

@dataclasses.dataclass(frozen=True)
class CdrStamp:
    """``builtin_interfaces/Time`` of a :class:`CdrImage`."""

    sec: int
    nanosec: int


@dataclasses.dataclass(frozen=True)
class CdrHeader:
    """``std_msgs/Header`` of a :class:`CdrImage`."""

    stamp: CdrStamp
    frame_id: str


@dataclasses.dataclass(frozen=True)
class CdrImage:
    """A sensor_msgs/Image read from its serialized (CDR) bytes, pixels not copied.

    The fields a subscriber reads, with ``data`` a read-only numpy view into the buffer
    rclpy handed over (``raw=True``): rclpy's own deserialisation builds a Python message
    with a megabyte ``array.array`` copy per image, on the executor thread that the tracker
    competes with for the GIL; this reads the few header fields and leaves the pixels where
    they are until :func:`~hppf_ros.data.messages.image_to_array` converts the images of a
    frame set that is actually tracked.
    """

    header: CdrHeader
    height: int
    width: int
    encoding: str
    is_bigendian: int
    step: int
    data: np.ndarray


class _CdrReader:
    """Sequential CDR (XCDR1, either byte order) reads; alignment counts from the body."""

    def __init__(self, buffer: bytes, topic: str) -> None:
        self.buffer, self.topic = buffer, topic
        if len(buffer) < 4:
            raise MessageError(topic, "data", f"serialized message of {len(buffer)} bytes "
                               f"has no CDR encapsulation header")
        self.order = "<" if buffer[1] & 1 else ">"
        self.pos = 4

    def _take(self, size: int, align: int, field: str) -> int:
        self.pos += -(self.pos - 4) % align
        start, self.pos = self.pos, self.pos + size
        if self.pos > len(self.buffer):
            raise MessageError(self.topic, field, f"serialized message truncated at byte "
                               f"{len(self.buffer)} (field needs {self.pos})")
        return start

    def u32(self, field: str, signed: bool = False) -> int:
        start = self._take(4, 4, field)
        return int(np.frombuffer(self.buffer, f"{self.order}{'i' if signed else 'u'}4", 1,
                                 start)[0])

    def u8(self, field: str) -> int:
        return self.buffer[self._take(1, 1, field)]

    def string(self, field: str) -> str:
        n = self.u32(field)
        start = self._take(n, 1, field)
        return bytes(self.buffer[start:start + n]).rstrip(b"\0").decode("utf-8", "replace")

    def octets(self, field: str) -> np.ndarray:
        n = self.u32(field)
        return np.frombuffer(self.buffer, np.uint8, n, self._take(n, 1, field))


def image_from_cdr(buffer: bytes, topic: str) -> CdrImage:
    """The :class:`CdrImage` of one serialized sensor_msgs/Image; ``MessageError`` if cut short.

    The fields are checked where they are used (``image_to_array``), as for a deserialised
    message.
    """
    r = _CdrReader(buffer, topic)
    stamp = CdrStamp(r.u32("header.stamp.sec", signed=True), r.u32("header.stamp.nanosec"))
    header = CdrHeader(stamp, r.string("header.frame_id"))
    height, width = r.u32("height"), r.u32("width")
    encoding = r.string("encoding")
    is_bigendian = r.u8("is_bigendian")
    step = r.u32("step")
    return CdrImage(header, height, width, encoding, is_bigendian, step, r.octets("data"))


class CameraInfoCache:
    """One topic's CameraInfo read from its CDR bytes, deserialised only when it changes.

    A camera's calibration is the same in every message but for the header, and rclpy's
    deserialisation of a CameraInfo costs ~0.5 ms of Python (its arrays become numpy
    arrays) on the executor thread that the tracker needs the GIL from: 80 times a second
    for four cameras at 20 Hz. So the header is read here, the rest of the bytes compared
    with the last message's, and while they are equal the message deserialised then stands
    for this one. Its ``header`` is that message's: the caller takes the stamp :meth:`read`
    returns (nothing downstream reads a CameraInfo's header).
    """

    def __init__(self, deserialize: Callable[[bytes], Any]) -> None:
        self._deserialize = deserialize
        self._key: tuple[str, bytes] | None = None
        self._msg: Any = None
        #: messages deserialised (the others reused the last one)
        self.deserialised = 0

    def read(self, buffer: bytes, topic: str) -> tuple[int, Any]:
        """``(header stamp [ns], message)``; ``MessageError`` if the bytes are cut short."""
        r = _CdrReader(buffer, topic)
        sec, nanosec = r.u32("header.stamp.sec", signed=True), r.u32("header.stamp.nanosec")
        key = (r.string("header.frame_id"), bytes(buffer[r.pos:]))
        if key != self._key:
            try:
                msg = self._deserialize(buffer)
            except Exception as err:  # noqa: BLE001 - rclpy raises several types
                raise MessageError(topic, "data", f"serialized message is no CameraInfo "
                                   f"({type(err).__name__}: {err})") from err
            self._msg, self._key = msg, key
            self.deserialised += 1
        return sec * 1_000_000_000 + nanosec, self._msg


# ---------------------------------------------------------------------- the TF tree

#: Dynamic transforms kept per child frame (the one nearest a frame set's stamp is used).
TF_HISTORY = 100
_MAX_DEPTH = 64


def _matrix(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, t
    return T


class TransformTree:
    """``/tf`` and ``/tf_static`` by child frame: the chain from a root to any frame.

    Each child has one parent (as in tf2). A static transform replaces the child's earlier
    one; a dynamic one joins the child's last ``TF_HISTORY`` and the one nearest the asked
    stamp is used, without interpolation (a camera on a moving mount moves little within
    one frame interval). Matrices are parent <- child (the child's pose in the parent).
    """

    def __init__(self) -> None:
        self._parents: dict[str, str] = {}
        self._static: dict[str, np.ndarray] = {}
        self._dynamic: dict[str, deque[tuple[int, np.ndarray]]] = {}

    def add(self, msg: Any, static: bool, topic: str) -> None:
        """Take one TransformStamped; ``MessageError`` for a bad rotation or translation."""
        parent, child = str(msg.header.frame_id).lstrip("/"), str(msg.child_frame_id).lstrip("/")
        if not parent or not child or parent == child:
            raise MessageError(topic, "child_frame_id",
                               f"transform {parent!r} -> {child!r} needs two different frames")
        R, t = transform_to_extrinsics(msg, topic)  # child -> parent is (R^T, -R^T t)
        T = _matrix(R.T, -R.T @ t)
        self._parents[child] = parent
        if static:
            self._static[child] = T
            self._dynamic.pop(child, None)
        else:
            self._static.pop(child, None)
            history = self._dynamic.setdefault(child, deque(maxlen=TF_HISTORY))
            history.append((header_stamp_ns(msg), T))

    def _edge(self, child: str, stamp_ns: int | None) -> np.ndarray:
        if child in self._static:
            return self._static[child]
        history = self._dynamic[child]
        if stamp_ns is None:
            return history[-1][1]
        return min(history, key=lambda item: abs(item[0] - stamp_ns))[1]

    def lookup(self, root: str, frame: str, stamp_ns: int | None = None
               ) -> tuple[np.ndarray | None, str]:
        """``root <- frame`` (4x4), or None and why not (no parent, another root, a loop)."""
        T = np.eye(4)
        current, chain = frame.lstrip("/"), [frame.lstrip("/")]
        while current != root:
            if current not in self._parents:
                seen = " -> ".join(reversed(chain))
                return None, (f"frame {current!r} has no parent in /tf or /tf_static "
                              f"(chain so far {seen})")
            T = self._edge(current, stamp_ns) @ T
            current = self._parents[current]
            chain.append(current)
            if len(chain) > _MAX_DEPTH:
                return None, f"the chain from {frame!r} loops ({' -> '.join(chain[:6])} ...)"
        return T, " -> ".join(reversed(chain))

    def camera_pose(self, root: str, frame: str, stamp_ns: int | None = None
                    ) -> tuple[tuple[np.ndarray, np.ndarray] | None, str]:
        """World -> camera ``(R, t)`` of optical frame ``frame`` (None and why, if unknown)."""
        T, why = self.lookup(root, frame, stamp_ns)
        if T is None:
            return None, why
        R_pose, centre = T[:3, :3], T[:3, 3]
        # Re-orthonormalise: a product of many float rotations drifts by ~1e-16 per step.
        R_pose = Rotation.from_matrix(R_pose).as_matrix()
        return (R_pose.T, -R_pose.T @ centre), why


class FrameAssembler:
    """Holds the extrinsics of every camera and turns synced messages into frame sets.

    ``cameras`` fixes the view order (a frame set lists the cameras present in this order).
    Extrinsics are world->camera ``(R, t)``, taken in this order: the parameters, else the
    latched ``<ns>/extrinsics``, else the TF tree through each image's ``header.frame_id``
    (explicit values are the user's decision; a TF tree is what a rig publishes anyway).
    ``source`` records where each held value came from.
    """

    def __init__(self, cameras: Sequence[CameraInput | str], world_frame: str,
                 tree: TransformTree | None = None) -> None:
        self.inputs = [c if isinstance(c, CameraInput) else camera_input(c) for c in cameras]
        self.cameras = [c.name for c in self.inputs]
        self.world_frame = world_frame
        self.extrinsics: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.source: dict[str, str] = {}
        self.tree = TransformTree() if tree is None else tree
        self.tf_frames: dict[str, str] = {}  # camera -> the chain its last pose came through

    def _input(self, camera: str) -> CameraInput:
        return self.inputs[self.cameras.index(camera)]

    def set_extrinsics(self, camera: str, R: np.ndarray, t: np.ndarray, source: str) -> bool:
        """Store a camera's pose; False (ignored) if a parameter value is already held."""
        if self.source.get(camera) == "parameters" and source != "parameters":
            return False
        self.extrinsics[camera] = (np.asarray(R, float), np.asarray(t, float))
        self.source[camera] = source
        return True

    def extrinsics_from_transform(self, msg: Any, topic: str, source: str,
                                  camera: str | None = None) -> str | None:
        """Take a TransformStamped world -> ``<cam>_optical_frame``; returns the camera.

        With ``camera`` (the camera whose ``<ns>/extrinsics`` carried it) the child frame
        may be any name, as a driver calls its optical frame; without, transforms to frames
        that are not one of our cameras' optical frames return None. A wrong parent frame
        or a bad rotation is a ``MessageError``.
        """
        child = str(msg.child_frame_id)
        if camera is None:
            camera = next((c for c in self.cameras if optical_frame_id(c) == child), None)
        if camera is None:
            return None
        parent = str(msg.header.frame_id)
        if parent != self.world_frame:
            raise MessageError(topic, "header.frame_id",
                               f"transform to {child} has parent {parent!r}, expected the "
                               f"world frame {self.world_frame!r}")
        R, t = transform_to_extrinsics(msg, topic)
        self.set_extrinsics(camera, R, t, source)
        return camera

    def _pose(self, camera: str, image_msg: Any, stamp_ns: int
              ) -> tuple[np.ndarray, np.ndarray]:
        held = self.extrinsics.get(camera)
        if held is not None and self.source.get(camera) != "tf":
            return held
        cam = self._input(camera)
        frame = str(image_msg.header.frame_id) or cam.frame_id
        pose, why = self.tree.camera_pose(self.world_frame, frame, stamp_ns)
        if pose is None:
            raise MessageError(cam.extrinsics_topic, "transform",
                               f"no extrinsics world -> {frame} of {cam.image_topic}'s "
                               f"header.frame_id: {why} (parameters extrinsics.{camera}.*, "
                               f"the latched topic or /tf, /tf_static)")
        self.extrinsics[camera], self.source[camera] = pose, "tf"
        self.tf_frames[camera] = why
        return pose

    def assemble(self, stamp_ns: int, images: Sequence[Any], infos: Sequence[Any],
                 ground_truth: np.ndarray | None = None, cameras: Sequence[str] | None = None,
                 decode: Any = None, left_out: list[MessageError] | None = None,
                 min_views: int = 1) -> FrameSet:
        """The frame set of one synced set: ``images[i]``, ``infos[i]`` of ``cameras[i]``.

        ``cameras`` (default: all, in order) are the cameras present in the set;
        ``decode(camera, msg)`` converts an image message (default: a raw Image), so the
        node passes its per-camera transport's decoder. A camera whose messages are
        unusable raises its ``MessageError``; with a ``left_out`` list it is left out of
        the set instead and its error appended, as long as ``min_views`` cameras remain
        (else the first error is raised): one camera's bad frame or late extrinsics do
        not cost the others' frame set.
        """
        out, errors = [], []
        names = self.cameras if cameras is None else list(cameras)
        for name, image_msg, info_msg in zip(names, images, infos, strict=True):
            try:
                out.append(self._view(name, image_msg, info_msg, int(stamp_ns), decode))
            except MessageError as err:
                if left_out is None:
                    raise
                errors.append(err)
        if errors and len(out) < min_views:
            raise errors[0]
        if left_out is not None:
            left_out.extend(errors)
        return FrameSet(stamp_ns=int(stamp_ns), views=out, ground_truth=ground_truth)

    def _view(self, name: str, image_msg: Any, info_msg: Any, stamp_ns: int,
              decode: Any) -> CameraView:
        """One camera's view of the set; ``MessageError`` naming the topic and field."""
        cam = self._input(name)
        pose = self._pose(name, image_msg, stamp_ns)
        camera = camera_from_info_message(info_msg, cam.info_topic, name, *pose)
        pixels = (image_to_array(image_msg, cam.image_topic) if decode is None
                  else decode(name, image_msg))
        if pixels.shape[:2] != (camera.height, camera.width):
            field = "width" if pixels.shape[1] != camera.width else "height"
            raise MessageError(cam.image_topic, field,
                               f"image is {pixels.shape[1]}x{pixels.shape[0]} px but "
                               f"{cam.info_topic} describes "
                               f"{camera.width}x{camera.height}")
        return CameraView(name=name, camera=camera, image=pixels)
