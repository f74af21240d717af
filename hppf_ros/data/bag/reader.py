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

"""Read multi-camera bags back as ``FrameSet`` objects, whatever the storage (MCAP, sqlite3).

Everything downstream of a bag (offline tracking, benchmarks, the tests of the node) reads
through ``BagReader`` so that the camera model seen offline is exactly the one the node
builds from the same messages: intrinsics from each ``/<cam>/camera_info``, extrinsics
from ``/tf_static`` (world -> ``<cam>_optical_frame``, several TFMessages merged by child
frame, later wins, as tf2 does), ground truth from ``/ground_truth/joints`` when present,
background frames from ``/<cam>/background`` (``backgrounds``).

Frame sets are grouped by header stamp (ExactTime semantics): a set is emitted once the
bag time has moved past the messages that completed it, so the order of messages sharing
one bag timestamp does not matter. A stamp that never gets every camera's image is
dropped (and counted) when a later stamp is emitted, like message_filters' ExactTime.
"""

from __future__ import annotations

import json
import logging
import os
import sqlite3
from collections.abc import Iterator, Sequence
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from mcap.reader import make_reader
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError

from hppf_ros.data.bag import topics as tp
from hppf_ros.data.bag.codec import deserialize
from hppf_ros.data.bag.errors import BagError
from hppf_ros.data.messages import (
    MessageError,
    camera_from_info_message,
    header_stamp_ns,
    image_to_array,
    pose_array_to_joints,
    transform_to_extrinsics,
)
from hppf_ros.frame import CameraView, FrameSet
from hppf_ros.joints import JOINT_NAMES

if TYPE_CHECKING:
    from rosbags.interfaces import Connection

    from hppf_ros.camera import Camera

log = logging.getLogger(__name__)


@dataclass
class _Pending:
    """Messages gathered for one header stamp."""

    images: dict[str, Any] = field(default_factory=dict)
    infos: dict[str, Any] = field(default_factory=dict)
    ground_truth: Any = None
    last_time: int = 0


class BagReader:
    """One open rosbag2 bag (directory, or a bare ``.mcap`` / ``.db3`` file).

    Use as a context manager or call ``close``. ``custom_data`` is the metadata's
    ``custom_data`` (strings); ``custom_json(key)`` decodes the JSON-valued entries written
    by ``humaneva2bag``. ``dropped_frame_sets`` counts incomplete stamps of the last
    ``frame_sets`` iteration.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        try:
            self._reader = Reader(self.path)
            self._reader.open()
        except (ReaderError, FileNotFoundError, OSError) as err:
            raise BagError(f"{self.path}: cannot open bag: {err}") from err
        self._by_topic: dict[str, list[Connection]] = {}
        for conn in self._reader.connections:
            self._by_topic.setdefault(conn.topic, []).append(conn)
        self.metadata: dict[str, Any] = self._read_metadata()
        custom = self.metadata.get("custom_data") or {}
        self.custom_data: dict[str, str] = {str(k): str(v) for k, v in custom.items()}
        self.dropped_frame_sets = 0
        self._extrinsics: dict[str, tuple[np.ndarray, np.ndarray]] | None = None

    def _read_metadata(self) -> dict[str, Any]:
        """``rosbag2_bagfile_information``: metadata.yaml, or the copy inside a bare file.

        rosbag2 (and rosbags) also store the metadata in the storage file itself (MCAP
        metadata record ``rosbag2``, sqlite3 table ``metadata``), so a lone ``.mcap`` or
        ``.db3`` keeps its ``custom_data`` (frame numbers, joint order).
        """
        meta_path = self.path / "metadata.yaml" if self.path.is_dir() else self.path
        try:
            if self.path.is_dir():
                doc = yaml.safe_load(meta_path.read_text(encoding="utf-8"))
                return dict(doc["rosbag2_bagfile_information"])
            text = _embedded_metadata(self.path)
            return dict(yaml.safe_load(text)) if text else {}
        except (yaml.YAMLError, KeyError, TypeError, ValueError, OSError,
                sqlite3.Error) as err:
            raise BagError(f"{meta_path}: cannot read rosbag2 metadata ({err})") from err

    def close(self) -> None:
        """Close the bag."""
        self._reader.close()

    def __enter__(self) -> BagReader:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ---- what the bag holds ------------------------------------------------------------

    @property
    def topics(self) -> dict[str, tuple[str, int]]:
        """``{topic: (msgtype, message count)}``."""
        return {
            topic: (conns[0].msgtype, sum(c.msgcount for c in conns))
            for topic, conns in self._by_topic.items()
        }

    @property
    def start_time_ns(self) -> int:
        """Bag time of the first message."""
        return int(self._reader.start_time)

    @property
    def end_time_ns(self) -> int:
        """Bag time just after the last message (rosbags' convention)."""
        return int(self._reader.end_time)

    def custom_json(self, key: str, default: Any = None) -> Any:
        """A JSON-valued ``custom_data`` entry, decoded; ``default`` if absent."""
        if key not in self.custom_data:
            return default
        try:
            return json.loads(self.custom_data[key])
        except json.JSONDecodeError as err:
            raise BagError(f"{self.path}: custom_data {key!r} is not JSON ({err})") from err

    @property
    def camera_names(self) -> list[str]:
        """Cameras with an ``/<cam>/image_raw`` topic.

        In the order of ``custom_data`` ``cameras`` when the bag records one, else sorted.
        """
        present = [c for t in self._by_topic if (c := tp.camera_of_image_topic(t)) is not None]
        order = self.custom_json("cameras", [])
        ranked = [c for c in order if c in present]
        return ranked + sorted(c for c in present if c not in ranked)

    @property
    def has_ground_truth(self) -> bool:
        """Whether the bag has ``/ground_truth/joints`` messages."""
        return self.topics.get(tp.GROUND_TRUTH_JOINTS, ("", 0))[1] > 0

    @property
    def world_frame(self) -> str:
        """Parent frame of the camera transforms (``custom_data`` ``world_frame``, or world)."""
        return self.custom_data.get("world_frame", tp.WORLD_FRAME)

    def messages(self, topics: Sequence[str]) -> Iterator[tuple[str, int, Any]]:
        """``(topic, bag time ns, rosbags message)`` of the named topics, in bag-time order."""
        conns = [c for t in topics for c in self._by_topic.get(t, [])]
        if not conns:
            return
        for conn, t_ns, raw in self._reader.messages(connections=conns):
            try:
                msg = deserialize(raw, conn.msgtype)
            except Exception as err:  # noqa: BLE001 - rosbags raises several types
                raise BagError(f"{self.path}: {conn.topic} at {t_ns} ns: cannot decode "
                               f"{conn.msgtype} ({err})") from err
            yield conn.topic, int(t_ns), msg

    # ---- calibration -------------------------------------------------------------------

    def extrinsics(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """``{camera: (R (3,3), t (3,) m)}`` world->camera, from every camera in /tf_static."""
        if self._extrinsics is None:
            merged: dict[str, Any] = {}
            for _topic, _t, msg in self.messages([tp.TF_STATIC]):
                for tf in msg.transforms:
                    merged[tf.child_frame_id] = tf  # later wins, as tf2's static buffer
            out = {}
            for child, tf in merged.items():
                cam = tp.camera_of_frame(child)
                if cam is None:
                    continue
                if tf.header.frame_id != self.world_frame:
                    raise BagError(f"{self.path}: {tp.TF_STATIC}: transform to {child} has "
                                   f"parent {tf.header.frame_id!r}, expected "
                                   f"{self.world_frame!r}")
                try:
                    out[cam] = transform_to_extrinsics(tf, tp.TF_STATIC)
                except MessageError as err:
                    raise BagError(f"{self.path}: {err} (child {child})") from err
            self._extrinsics = out
        return self._extrinsics

    def _camera_pose(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        pose = self.extrinsics().get(name)
        if pose is None:
            raise BagError(f"{self.path}: {tp.TF_STATIC} has no transform "
                           f"{self.world_frame} -> {tp.optical_frame(name)} for camera {name}")
        return pose

    @property
    def cameras(self) -> dict[str, Camera]:
        """``{name: Camera}`` from each camera's first camera_info and /tf_static."""
        wanted = self.camera_names
        infos: dict[str, Any] = {}
        topics = {tp.camera_info_topic(c): c for c in wanted}
        for topic, _t, msg in self.messages(list(topics)):
            infos.setdefault(topics[topic], msg)
            if len(infos) == len(wanted):
                break
        out = {}
        for name in wanted:
            if name not in infos:
                raise BagError(f"{self.path}: no {tp.camera_info_topic(name)} messages")
            R, t = self._camera_pose(name)
            out[name] = camera_from_info_message(infos[name], tp.camera_info_topic(name),
                                                 name, R, t)
        return out

    # ---- frame sets --------------------------------------------------------------------

    def _select(self, cameras: Sequence[str] | None) -> list[str]:
        names = self.camera_names
        if cameras is None:
            if not names:
                raise BagError(f"{self.path}: no /<cam>/image_raw topics")
            return names
        missing = [c for c in cameras if c not in names]
        if missing:
            raise BagError(f"{self.path}: no camera(s) {missing} (bag has {names})")
        return list(cameras)

    def _joint_order(self) -> list[int]:
        """Index into the bag's pose order of each of ``JOINT_NAMES``."""
        order = self.custom_json("joint_order", list(JOINT_NAMES))
        try:
            return [order.index(n) for n in JOINT_NAMES]
        except ValueError:
            raise BagError(f"{self.path}: custom_data joint_order {order} is not a permutation "
                           f"of {list(JOINT_NAMES)}") from None

    def _frame_number(self, stamp_ns: int) -> int:
        if "stamp_epoch_ns" not in self.custom_data:
            return -1
        return tp.stamp_frame(stamp_ns, int(self.custom_data["stamp_epoch_ns"]),
                             int(self.custom_data.get("frame_rate_hz", tp.HUMANEVA_FRAME_RATE_HZ)))

    def frame_sets(self, cameras: Sequence[str] | None = None) -> Iterator[FrameSet]:
        """Every complete frame set of the named cameras (default all), in stamp order.

        Views follow the order of ``cameras``; images are ``(H, W, 3)`` uint8 RGB copies.
        """
        names = self._select(cameras)
        poses = {n: self._camera_pose(n) for n in names}
        joint_order = self._joint_order()
        image_topics = {tp.image_topic(n): n for n in names}
        info_topics = {tp.camera_info_topic(n): n for n in names}
        topics = [*image_topics, *info_topics, tp.GROUND_TRUTH_JOINTS]
        pending: dict[int, _Pending] = {}
        latest_info: dict[str, Any] = {}
        camera_cache: dict[str, tuple[tuple, Camera]] = {}
        self.dropped_frame_sets = 0

        def complete(p: _Pending) -> bool:
            return all(n in p.images and (n in p.infos or n in latest_info) for n in names)

        def emit(stamp: int, p: _Pending) -> FrameSet:
            views = []
            for n in names:
                info = p.infos.get(n) or latest_info[n]
                cam = self._cached_camera(camera_cache, n, info, poses[n])
                image = image_to_array(p.images[n], tp.image_topic(n))
                if image.shape[:2] != (cam.height, cam.width):
                    raise BagError(f"{self.path}: {tp.image_topic(n)} at stamp {stamp}: image "
                                   f"{image.shape[1]}x{image.shape[0]} differs from "
                                   f"camera_info {cam.width}x{cam.height}")
                views.append(CameraView(name=n, camera=cam, image=image))
            gt = None
            if p.ground_truth is not None:
                gt = pose_array_to_joints(p.ground_truth, tp.GROUND_TRUTH_JOINTS)[joint_order]
            return FrameSet(stamp_ns=stamp, views=views, frame=self._frame_number(stamp),
                            ground_truth=gt)

        def flush(before: int | None) -> Iterator[FrameSet]:
            ready = sorted(s for s, p in pending.items()
                           if complete(p) and (before is None or p.last_time < before))
            for stamp in ready:
                p = pending.pop(stamp)
                for n, info in p.infos.items():
                    latest_info[n] = info
                stale = [s for s in pending if s < stamp]
                for s in stale:
                    del pending[s]
                self.dropped_frame_sets += len(stale)
                yield emit(stamp, p)

        for topic, t_ns, msg in self.messages(topics):
            yield from flush(t_ns)
            stamp = header_stamp_ns(msg)
            p = pending.setdefault(stamp, _Pending())
            p.last_time = max(p.last_time, t_ns)
            if topic in image_topics:
                p.images[image_topics[topic]] = msg
            elif topic in info_topics:
                p.infos[info_topics[topic]] = msg
            else:
                p.ground_truth = msg
        yield from flush(None)
        self.dropped_frame_sets += len(pending)
        if self.dropped_frame_sets:
            log.warning("%s: %d incomplete frame set(s) dropped (cameras %s)", self.path,
                        self.dropped_frame_sets, names)

    def _cached_camera(self, cache: dict[str, tuple[tuple, Camera]], name: str, info: Any,
                       pose: tuple[np.ndarray, np.ndarray]) -> Camera:
        """The camera of ``info``, rebuilt only when the calibration fields change."""
        key = (int(info.height), int(info.width), str(info.distortion_model),
               tuple(np.asarray(info.d, float)), tuple(np.asarray(info.k, float)),
               tuple(np.asarray(info.p, float)), int(info.binning_x), int(info.binning_y),
               (int(info.roi.x_offset), int(info.roi.y_offset), int(info.roi.height),
                int(info.roi.width), bool(info.roi.do_rectify)))
        hit = cache.get(name)
        if hit is None or hit[0] != key:
            cam = camera_from_info_message(info, tp.camera_info_topic(name), name, *pose)
            cache[name] = (key, cam)
            return cam
        return hit[1]

    def backgrounds(self) -> dict[str, list[np.ndarray]]:
        """``{camera: [(H, W, 3) uint8 RGB, ...]}`` from every ``/<cam>/background`` topic.

        Frames in bag order, decoded exactly as the images (``image_to_array``), so a
        Gaussian background model learnt from them equals the one learnt from the HumanEva
        recordings they came from. Frames of one camera that differ in size are a
        ``BagError``; cameras without the topic are absent (``{}`` for older bags).
        """
        topics = {t: c for t in self._by_topic
                  if (c := tp.camera_of_background_topic(t)) is not None}
        out: dict[str, list[np.ndarray]] = {}
        for topic, t_ns, msg in self.messages(list(topics)):
            try:
                frame = image_to_array(msg, topic)
            except MessageError as err:
                raise BagError(f"{self.path}: {err} (at {t_ns} ns)") from err
            frames = out.setdefault(topics[topic], [])
            if frames and frame.shape != frames[0].shape:
                raise BagError(f"{self.path}: {topic} at {t_ns} ns: frame {len(frames)} is "
                               f"{frame.shape[1]}x{frame.shape[0]}, the first was "
                               f"{frames[0].shape[1]}x{frames[0].shape[0]}")
            frames.append(frame)
        order = {c: i for i, c in enumerate(self.camera_names)}
        return dict(sorted(out.items(), key=lambda kv: (order.get(kv[0], len(order)), kv[0])))

    def ground_truth(self) -> dict[int, np.ndarray]:
        """``{header stamp ns: (15, 3) joints m}`` of ``/ground_truth/joints`` (no images)."""
        order = self._joint_order()
        return {header_stamp_ns(msg): pose_array_to_joints(msg, topic)[order]
                for topic, _t, msg in self.messages([tp.GROUND_TRUTH_JOINTS])}


def _embedded_metadata(path: Path) -> str | None:
    """The metadata YAML stored inside a bare ``.mcap`` / ``.db3`` file, if any."""
    if path.suffix == ".mcap":
        with path.open("rb") as f:
            for record in make_reader(f).iter_metadata():
                if record.name == "rosbag2":
                    return record.metadata.get("serialized_metadata")
        return None
    with closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True)) as db:
        row = db.execute(
            "SELECT metadata FROM metadata ORDER BY metadata_version DESC LIMIT 1").fetchone()
    return None if row is None else str(row[0])


def read_frame_sets(path: str | os.PathLike[str],
                    cameras: Sequence[str] | None = None) -> Iterator[FrameSet]:
    """Frame sets of the bag at ``path`` (opened and closed around the iteration)."""
    with BagReader(path) as bag:
        yield from bag.frame_sets(cameras)
