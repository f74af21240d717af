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

"""Convert one HumanEva sequence (real or synthetic) into a rosbag2 bag.

What the bag holds (names in ``topics``):

* per camera ``<cam>``: ``/<cam>/image_raw`` (sensor_msgs/Image, rgb8) and
  ``/<cam>/camera_info`` (plumb_bob, from the ``.cal`` file), ``frame_id`` =
  ``<cam>_optical_frame``; QoS reliable, volatile, keep-last 10 (rosbag2's default);
* ``/tf_static`` (tf2_msgs/TFMessage): world -> ``<cam>_optical_frame`` for every camera,
  metres, written once at the first frame's time, QoS transient-local, reliable, depth 1;
* ``/ground_truth/joints`` (geometry_msgs/PoseArray, world frame, identity orientations) when
  the sequence has mocap, only for frames with valid ground truth. Pose ``i`` is joint
  ``hppf_ros.joints.JOINT_NAMES[i]``: pelvis, thorax, left shoulder/elbow/wrist, right
  shoulder/elbow/wrist, left hip/knee/ankle, right hip/knee/ankle, head (also recorded in
  ``custom_data`` ``joint_order``);
* ``/<cam>/background`` (sensor_msgs/Image, rgb8, ``<cam>_optical_frame``): the first
  ``background_frames`` (default 10; None = all, 0 = none) of the camera's empty-room
  recordings, in recording order, all stamped and bag-timed ``topics.BACKGROUND_LEAD_NS``
  (1 ms) before the first frame, QoS reliable + transient-local with depth = their number
  (``topics.background_qos``), so ``hppf track`` and the tracker node get HumanEva's Gaussian
  background model from the bag alone. ``custom_data`` ``background_frames`` is JSON
  ``{cam: n}``; a sequence without recordings gets a warning and no background topics.

Time: every message of frame ``F`` carries header stamp = bag time =
``HUMANEVA_EPOCH_NS + round((F - 1) / 60 s)`` in integer ns (``topics.frame_stamp_ns``), so
ExactTime sync, ``/clock`` replay and the frame number all agree; the epoch is in
``custom_data`` ``stamp_epoch_ns``.

Frames whose image cannot be read (``FrameReadError``) are skipped with a warning and
counted (``custom_data`` ``frames_skipped`` / ``skipped_frames``); any other error, or
Ctrl-C, leaves no bag (``AtomicBagWriter``).
"""

from __future__ import annotations

import json
import logging
import os
import time
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from hppf_ros import __version__
from hppf_ros.data.bag import topics as tp
from hppf_ros.data.bag.codec import build
from hppf_ros.data.bag.errors import BagError, SelectionError
from hppf_ros.data.bag.progress import Progress
from hppf_ros.data.bag.writer import AtomicBagWriter
from hppf_ros.data.humaneva.errors import FrameReadError, HumanEvaError
from hppf_ros.data.messages import (
    camera_info_message_fields,
    image_fields,
    joints_to_pose_array_fields,
    stamp_fields,
    transform_fields,
)
from hppf_ros.joints import JOINT_NAMES

if TYPE_CHECKING:
    from hppf_ros.camera import Camera
    from hppf_ros.data.humaneva.sequence import HumanEvaSequence
    from hppf_ros.frame import FrameSet

log = logging.getLogger(__name__)

#: Background frames per camera written by default: enough for a stable per-pixel mean and
#: variance (the synthetic sequences record 10), few enough to keep bags small.
DEFAULT_BACKGROUND_FRAMES = 10


@dataclass
class ConversionReport:
    """What a conversion wrote: frame numbers, skips (frame, reason), per-topic counts."""

    path: Path
    storage: str
    frames_written: list[int] = field(default_factory=list)
    frames_skipped: list[tuple[int, str]] = field(default_factory=list)
    ground_truth_frames: int = 0
    background_frames: dict[str, int] = field(default_factory=dict)
    message_counts: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0


def select_frames(frame_ids: Sequence[int], step: int = 3, first: int | None = None,
                  last: int | None = None) -> list[int]:
    """Every ``step``-th of the sequence's frame ids within ``first..last`` (inclusive).

    The default step 3 turns the 60 Hz HumanEva stream into 20 frame sets per second.
    """
    if step < 1:
        raise SelectionError(f"step must be >= 1, got {step}")
    chosen = [f for f in frame_ids
              if (first is None or f >= first) and (last is None or f <= last)]
    if not chosen:
        raise SelectionError(f"no frames in {first}..{last} (sequence has frames "
                         f"{min(frame_ids, default=None)}..{max(frame_ids, default=None)})")
    return chosen[::step]


def parse_frame_range(text: str) -> tuple[int | None, int | None]:
    """``"A:B"``, ``"A:"``, ``":B"`` -> inclusive (first, last) synchronised frame ids."""
    parts = text.split(":")
    if len(parts) != 2:
        raise SelectionError(f"--frames: expected A:B, got {text!r}")
    try:
        first, last = (int(p) if p.strip() else None for p in parts)
    except ValueError:
        raise SelectionError(f"--frames: expected integer frame ids A:B, got {text!r}") from None
    if first is not None and last is not None and last < first:
        raise SelectionError(f"--frames: last frame {last} before first {first}")
    return first, last


def _cameras_in_order(sequence: HumanEvaSequence) -> list[Camera]:
    cams = sequence.cameras
    if isinstance(cams, Mapping):
        return [cams[name] for name in sequence.camera_names]
    return list(cams)


def readable_frame_sets(sequence: HumanEvaSequence, frames: Iterable[int],
                        skipped: list[tuple[int, str]],
                        progress: Progress | None = None) -> Iterator[FrameSet]:
    """Frame sets of ``frames``; unreadable ones are logged, appended to ``skipped``, left out.

    ``progress`` advances by one per frame, once the consumer has taken (written) it.
    """
    for frame in frames:
        try:
            frame_set = sequence.frame_set(frame)
        except FrameReadError as err:
            log.warning("frame %d skipped: %s", frame, err)
            skipped.append((frame, str(err)))
            if progress is not None:
                progress.update(note=f"{len(skipped)} skipped")
            continue
        yield frame_set
        if progress is not None:
            progress.update()


def write_frame_sets(writer: AtomicBagWriter, cameras: Sequence[Camera],
                     frame_sets: Iterable[FrameSet], *, ground_truth: bool, tf_stamp_ns: int,
                     report: ConversionReport | None = None) -> ConversionReport:
    """Write ``/tf_static`` then every frame set's images, camera_info and ground truth.

    The bag time of every message of a set equals the set's header stamp. Returns (and
    fills) a report of the frames written and message counts.
    """
    report = report or ConversionReport(path=writer.path, storage=writer.storage)
    names = [c.name for c in cameras]
    tf_conn = writer.add_connection(tp.TF_STATIC, tp.TF_MESSAGE_TYPE, tp.TF_STATIC_QOS)
    image_conns = {n: writer.add_connection(tp.image_topic(n), tp.IMAGE_TYPE, tp.STREAM_QOS)
                   for n in names}
    info_conns = {n: writer.add_connection(tp.camera_info_topic(n), tp.CAMERA_INFO_TYPE,
                                           tp.STREAM_QOS) for n in names}
    gt_conn = (writer.add_connection(tp.GROUND_TRUTH_JOINTS, tp.POSE_ARRAY_TYPE, tp.STREAM_QOS)
               if ground_truth else None)
    counts = report.message_counts
    counts.update({tp.TF_STATIC: 0, **{tp.image_topic(n): 0 for n in names},
                   **{tp.camera_info_topic(n): 0 for n in names}})
    if gt_conn is not None:
        counts[tp.GROUND_TRUTH_JOINTS] = 0

    transforms = [transform_fields(c, tf_stamp_ns, tp.WORLD_FRAME, tp.optical_frame(c.name))
                  for c in cameras]
    writer.write_fields(tf_conn, tf_stamp_ns, {"transforms": transforms})
    counts[tp.TF_STATIC] += 1
    # camera_info only changes with the stamp: build each once, restamp per frame.
    infos = {c.name: build(tp.CAMERA_INFO_TYPE,
                           camera_info_message_fields(c, 0, tp.optical_frame(c.name)))
             for c in cameras}

    for fs in frame_sets:
        stamp = tp.frame_stamp_ns(fs.frame)
        for n in names:
            view = fs.view(n)
            frame_id = tp.optical_frame(n)
            writer.write_fields(image_conns[n], stamp, image_fields(view.image, stamp, frame_id))
            info = infos[n]
            info.header.stamp = build("builtin_interfaces/msg/Time", stamp_fields(stamp))
            writer.write(info_conns[n], stamp, info)
            counts[tp.image_topic(n)] += 1
            counts[tp.camera_info_topic(n)] += 1
        if gt_conn is not None and fs.ground_truth is not None:
            writer.write_fields(gt_conn, stamp,
                                joints_to_pose_array_fields(fs.ground_truth, stamp,
                                                            tp.WORLD_FRAME))
            counts[tp.GROUND_TRUTH_JOINTS] += 1
            report.ground_truth_frames += 1
        report.frames_written.append(fs.frame)
    return report


class _Head(Sequence[np.ndarray]):
    """The first ``n`` items of a lazy frame sequence, still lazy (recordings can be long)."""

    def __init__(self, frames: Sequence[np.ndarray], n: int | None) -> None:
        self.frames = frames
        self.n = len(frames) if n is None else min(n, len(frames))

    def __len__(self) -> int:
        return self.n

    def __getitem__(self, i):  # type: ignore[override]
        if isinstance(i, slice):
            return [self[j] for j in range(*i.indices(self.n))]
        if not -self.n <= i < self.n:
            raise IndexError(i)
        return self.frames[i % self.n]


def select_backgrounds(sequence: HumanEvaSequence, cameras: Sequence[Camera],
                       limit: int | None = DEFAULT_BACKGROUND_FRAMES
                       ) -> dict[str, Sequence[np.ndarray]]:
    """The first ``limit`` (None: all) background frames of each camera, read lazily.

    A camera without recordings is left out with a warning (the trackers then use the
    adaptive model for it).
    """
    if limit is not None and limit < 0:
        raise SelectionError(f"background frames: expected >= 0 (or all), got {limit}")
    if limit == 0:
        return {}
    out: dict[str, Sequence[np.ndarray]] = {}
    for cam in cameras:
        try:
            frames = _Head(sequence.background(cam.name), limit)
        except HumanEvaError as err:
            log.warning("camera %s: no background frames written (%s)", cam.name, err)
            continue
        if len(frames):
            out[cam.name] = frames
    return out


def write_backgrounds(writer: AtomicBagWriter, cameras: Sequence[Camera],
                      backgrounds: Mapping[str, Sequence[np.ndarray]], stamp_ns: int,
                      report: ConversionReport) -> None:
    """Write each camera's frames on ``/<cam>/background`` at ``stamp_ns`` (header = bag time).

    The recorded QoS depth is the number of frames, so a latched replay keeps every one. A
    frame whose size is not the camera's is a ``BagError`` (no bag is left).
    """
    by_name = {c.name: c for c in cameras}
    for name, frames in backgrounds.items():
        cam = by_name[name]
        topic = tp.background_topic(name)
        conn = writer.add_connection(topic, tp.IMAGE_TYPE, tp.background_qos(len(frames)))
        frame_id = tp.optical_frame(name)
        for k, frame in enumerate(frames):
            if frame.shape != (cam.height, cam.width, 3) or frame.dtype != np.uint8:
                raise BagError(f"camera {name}: background frame {k} is {frame.shape} "
                                 f"{frame.dtype}, expected ({cam.height}, {cam.width}, 3) "
                                 f"uint8 like its images")
            writer.write_fields(conn, stamp_ns, image_fields(frame, stamp_ns, frame_id))
        report.message_counts[topic] = len(frames)
        report.background_frames[name] = len(frames)


def conversion_custom_data(sequence: HumanEvaSequence, frames: Sequence[int], step: int,
                           report: ConversionReport) -> dict[str, str]:
    """The ``custom_data`` strings of a converted bag (lists and dicts as JSON)."""
    describe = sequence.describe()
    data: dict[str, Any] = {
        "converter": "hppf humaneva2bag",
        "package_version": __version__,
        "dataset": describe["dataset"],
        "source_root": str(Path(describe["root"]).resolve()),
        "subject": describe["subject"],
        "action": describe["action"],
        "trial": describe["trial"],
        "cameras": json.dumps(list(sequence.camera_names)),
        "frame_first": frames[0],
        "frame_last": frames[-1],
        "frame_step": step,
        "frames_requested": len(frames),
        "frames_written": len(report.frames_written),
        "frames_skipped": len(report.frames_skipped),
        "skipped_frames": json.dumps([f for f, _ in report.frames_skipped]),
        "ground_truth_frames": report.ground_truth_frames,
        "background_frames": json.dumps(report.background_frames),
        "stamp_epoch_ns": tp.HUMANEVA_EPOCH_NS,
        "frame_rate_hz": tp.HUMANEVA_FRAME_RATE_HZ,
        "stamp_convention": "header.stamp = bag time = stamp_epoch_ns + round((F - 1) * 1e9 "
                            "/ frame_rate_hz) ns for synchronised frame F",
        "world_frame": tp.WORLD_FRAME,
        "source_description": json.dumps(describe, default=str, sort_keys=True),
    }
    if sequence.has_mocap:
        data["joint_order"] = json.dumps(list(JOINT_NAMES))
    return {k: str(v) for k, v in data.items()}


def convert_sequence(sequence: HumanEvaSequence, out: str | os.PathLike[str], *,
                     storage: str = "mcap", step: int = 3, first: int | None = None,
                     last: int | None = None, force: bool = False,
                     progress: bool = True,
                     background_frames: int | None = DEFAULT_BACKGROUND_FRAMES
                     ) -> ConversionReport:
    """Write ``sequence`` (frames ``first..last``, every ``step``-th) as a bag at ``out``.

    ``background_frames``: empty-room frames per camera to include (None: all, 0: none).
    The bag appears only when complete; an existing ``out`` is refused unless ``force``.
    """
    frames = select_frames(sequence.frame_ids, step, first, last)
    cameras = _cameras_in_order(sequence)
    backgrounds = select_backgrounds(sequence, cameras, background_frames)
    started = time.monotonic()
    bar = Progress(len(frames), f"humaneva2bag {Path(out).name}") if progress else None
    with AtomicBagWriter(out, storage=storage, force=force) as writer:
        report = ConversionReport(path=writer.path, storage=storage)
        write_backgrounds(writer, cameras, backgrounds,
                          tp.frame_stamp_ns(frames[0]) - tp.BACKGROUND_LEAD_NS, report)
        try:
            write_frame_sets(writer, cameras,
                             readable_frame_sets(sequence, frames, report.frames_skipped, bar),
                             ground_truth=bool(sequence.has_mocap),
                             tf_stamp_ns=tp.frame_stamp_ns(frames[0]), report=report)
        finally:
            if bar is not None:
                bar.close()
        if not report.frames_written:
            raise BagError(f"{out}: none of the {len(frames)} selected frames could be read "
                           f"(first: {report.frames_skipped[0][1]})")
        for key, value in conversion_custom_data(sequence, frames, step, report).items():
            writer.set_custom_data(key, value)
    report.seconds = time.monotonic() - started
    return report
