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
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from hppf_ros.camera.extrinsics import optical_frame_id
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

    def settled(self, now: float) -> bool:
        """Whether the set has frames and none arrived for ``settle_s``."""
        return (bool(self.frames) and self._last_arrival is not None
                and now - self._last_arrival >= self.settle_s)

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


class FrameAssembler:
    """Holds the extrinsics of every camera and turns synced messages into frame sets.

    ``cameras`` fixes the view order (the tracker needs the same cameras in the same order
    at every step). Extrinsics are world->camera ``(R, t)``; ``source`` records where each
    came from (parameters win over topics: explicit values are the user's decision).
    """

    def __init__(self, cameras: Sequence[str], world_frame: str) -> None:
        self.cameras = list(cameras)
        self.world_frame = world_frame
        self.extrinsics: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        self.source: dict[str, str] = {}

    def set_extrinsics(self, camera: str, R: np.ndarray, t: np.ndarray, source: str) -> bool:
        """Store a camera's pose; False (ignored) if a parameter value is already held."""
        if self.source.get(camera) == "parameters" and source != "parameters":
            return False
        self.extrinsics[camera] = (np.asarray(R, float), np.asarray(t, float))
        self.source[camera] = source
        return True

    def extrinsics_from_transform(self, msg: Any, topic: str, source: str) -> str | None:
        """Take a TransformStamped world -> ``<cam>_optical_frame``; returns the camera.

        Transforms to frames that are not one of our cameras' optical frames return None
        (``/tf_static`` carries other frames too); a wrong parent frame or a bad rotation is
        a ``MessageError``.
        """
        child = str(msg.child_frame_id)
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

    def assemble(self, stamp_ns: int, images: Sequence[Any], infos: Sequence[Any],
                 ground_truth: np.ndarray | None = None) -> FrameSet:
        """The frame set of one synced set (``images[i]``, ``infos[i]`` of ``cameras[i]``)."""
        views = []
        for name, image_msg, info_msg in zip(self.cameras, images, infos, strict=True):
            pose = self.extrinsics.get(name)
            if pose is None:
                raise MessageError(extrinsics_topic(name), "transform",
                                   f"no extrinsics world -> {optical_frame_id(name)} yet "
                                   f"(parameters extrinsics.{name}.*, the latched topic or "
                                   f"/tf_static)")
            camera = camera_from_info_message(info_msg, camera_info_topic(name), name, *pose)
            image = image_to_array(image_msg, image_topic(name))
            if image.shape[:2] != (camera.height, camera.width):
                field = "width" if image.shape[1] != camera.width else "height"
                raise MessageError(image_topic(name), field,
                                   f"image is {image.shape[1]}x{image.shape[0]} px but "
                                   f"{camera_info_topic(name)} describes "
                                   f"{camera.width}x{camera.height}")
            views.append(CameraView(name=name, camera=camera, image=image))
        return FrameSet(stamp_ns=int(stamp_ns), views=views, ground_truth=ground_truth)
