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

MCAP bags are read chunk by chunk through ``integrity.McapIndex``, each chunk's CRC checked
as it is read (no second read of the file). A chunk that fails its CRC or cannot be
decompressed or parsed is a damaged region: one warning names the bag, the chunk's topics
and its time range, its messages are skipped, and every frame set that would have used one
of them is skipped and counted (``damage``) rather than formed from the rest. Bags without
CRCs (older versions of this package, other tools) are read unverified, said once in the
log; a damaged summary section is replaced by a linear scan of the data section.
"""

from __future__ import annotations

import heapq
import json
import logging
import os
import sqlite3
from collections.abc import Iterable, Iterator, Sequence
from contextlib import closing
from dataclasses import dataclass, field
from pathlib import Path, PurePath
from typing import TYPE_CHECKING, Any

import numpy as np
import yaml
from rosbags.rosbag2 import Reader
from rosbags.rosbag2.errors import ReaderError
from rosbags.rosbag2.metadata import parse_qos

from hppf_ros.data.bag import topics as tp
from hppf_ros.data.bag.codec import deserialize
from hppf_ros.data.bag.errors import BagError
from hppf_ros.data.bag.integrity import (
    BagDamage,
    DamagedChunkError,
    DamagedRegion,
    McapChunk,
    McapIndex,
)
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
    from rosbags.interfaces import Connection, Qos

    from hppf_ros.camera import Camera

log = logging.getLogger(__name__)


@dataclass
class _Pending:
    """Messages gathered for one header stamp."""

    images: dict[str, Any] = field(default_factory=dict)
    infos: dict[str, Any] = field(default_factory=dict)
    ground_truth: Any = None
    last_time: int = 0
    times: set[int] = field(default_factory=set)


@dataclass(frozen=True)
class _McapConnection:
    """One channel of one of the bag's MCAP files, with what the reader needs of it."""

    topic: str
    msgtype: str
    msgcount: int
    file: int
    id: int


#: ``frame_sets`` synchronisation policies: approximate (the default) and exact stamps.
SYNC_POLICIES = ("approximate", "exact")
#: Messages per camera the synchroniser may hold (sets span far fewer frames).
SYNC_QUEUE_SIZE = 10
#: Frame intervals the other cameras must be ahead before a camera is left out.
OFFLINE_TIMEOUT_FRAMES = 2.5
#: The end-of-bag marker fed to every camera to publish the last sets.
_END = object()

#: rosbags' start time of a bag without messages (and end time 0).
_NO_MESSAGES_NS = 2**63 - 1


def _mcap_files(path: Path) -> list[Path] | None:
    """The MCAP storage files of a bag, or ``None`` when rosbags must read it.

    rosbags keeps reading sqlite3 bags and MCAP bags compressed per file or per message
    (never written by this package); a directory whose metadata.yaml cannot be read is left
    to rosbags too, so its error message stays the one users know.
    """
    if path.is_file():
        return [path] if path.suffix == ".mcap" else None
    try:
        doc = yaml.safe_load((path / "metadata.yaml").read_text(encoding="utf-8"))
        info = doc["rosbag2_bagfile_information"]
        if info["storage_identifier"] != "mcap" or \
                str(info.get("compression_mode") or "none").lower() != "none":
            return None
        return [path / PurePath(name).name for name in info["relative_file_paths"]]
    except (OSError, yaml.YAMLError, KeyError, TypeError):
        return None


class BagReader:
    """One open rosbag2 bag (directory, or a bare ``.mcap`` / ``.db3`` file).

    Use as a context manager or call ``close``. ``custom_data`` is the metadata's
    ``custom_data`` (strings); ``custom_json(key)`` decodes the JSON-valued entries written
    by ``humaneva2bag``. ``dropped_frame_sets`` counts incomplete stamps of the last
    ``frame_sets`` iteration. ``damage`` holds the damaged regions found so far (each
    reported once) and the frame sets the last ``frame_sets`` iteration skipped for them.
    """

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.damage = BagDamage()
        self._reader: Reader | None = None
        self._mcap: list[McapIndex] = []
        self._damaged: dict[tuple[int, int], DamagedRegion] = {}
        self._lost: dict[DamagedRegion, dict[str, list[int]]] = {}
        files = _mcap_files(self.path)
        try:
            if files is None:
                self._reader = Reader(self.path)
                self._reader.open()
            else:
                for file in files:
                    self._mcap.append(McapIndex(file))
        except (ReaderError, FileNotFoundError, OSError) as err:
            self.close()
            raise BagError(f"{self.path}: cannot open bag: {err}") from err
        except BaseException:
            self.close()
            raise
        self._by_topic: dict[str, list[Connection | _McapConnection]] = {}
        for conn in self._connections():
            self._by_topic.setdefault(conn.topic, []).append(conn)
        self.metadata: dict[str, Any] = self._read_metadata()
        custom = self.metadata.get("custom_data") or {}
        self.custom_data: dict[str, str] = {str(k): str(v) for k, v in custom.items()}
        self.dropped_frame_sets = 0
        self._extrinsics: dict[str, tuple[np.ndarray, np.ndarray]] | None = None
        self._log_integrity()

    def _connections(self) -> list[Connection | _McapConnection]:
        if self._reader is not None:
            return list(self._reader.connections)
        return [_McapConnection(ch.topic, ch.msgtype, index.message_counts.get(ch.id, 0), i,
                                ch.id)
                for i, index in enumerate(self._mcap) for ch in index.channels.values()]

    def _log_integrity(self) -> None:
        """Say once how far this bag can be verified (no CRCs, summary replaced by a scan)."""
        for index in self._mcap:
            if index.summary_damaged:
                log.warning("%s: MCAP summary unusable (%s); indexed by a linear scan of the "
                            "data section", index.path, index.summary_damaged)
            if index.chunks and not index.has_crcs:
                log.info("%s: written without chunk CRCs; read unverified", index.path)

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
            if self._mcap:
                text = self._mcap[0].metadata.get("rosbag2", {}).get("serialized_metadata")
            else:
                text = _embedded_metadata(self.path)
            return dict(yaml.safe_load(text)) if text else {}
        except (yaml.YAMLError, KeyError, TypeError, ValueError, OSError,
                sqlite3.Error) as err:
            raise BagError(f"{meta_path}: cannot read rosbag2 metadata ({err})") from err

    def close(self) -> None:
        """Close the bag."""
        if self._reader is not None:
            self._reader.close()
        for index in self._mcap:
            index.close()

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
        if self._reader is not None:
            return int(self._reader.start_time)
        return min((c.start_ns for i in self._mcap for c in i.chunks), default=_NO_MESSAGES_NS)

    @property
    def end_time_ns(self) -> int:
        """Bag time just after the last message (rosbags' convention)."""
        if self._reader is not None:
            return int(self._reader.end_time)
        return max((c.end_ns + 1 for i in self._mcap for c in i.chunks), default=0)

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

    def messages(self, topics: Sequence[str], start_ns: int | None = None
                 ) -> Iterator[tuple[str, int, Any]]:
        """``(topic, bag time ns, rosbags message)`` of the named topics, in bag-time order.

        From bag time ``start_ns`` on (default: the start); damaged regions are skipped as in
        ``raw_messages``.
        """
        for conn, t_ns, raw in self._raw(topics, start_ns):
            try:
                msg = deserialize(raw, conn.msgtype)
            except Exception as err:  # noqa: BLE001 - rosbags raises several types
                raise BagError(f"{self.path}: {conn.topic} at {t_ns} ns: cannot decode "
                               f"{conn.msgtype} ({err})") from err
            yield conn.topic, t_ns, msg

    def raw_messages(self, topics: Sequence[str], start_ns: int | None = None
                     ) -> Iterator[tuple[str, int, bytes | memoryview]]:
        """``(topic, bag time ns, serialised CDR)`` of the named topics, in bag-time order.

        The bytes as recorded (nothing decoded), for a player that republishes them; a
        ``memoryview`` is only valid until the next message is drawn. Messages in damaged
        regions are skipped, each region reported once (``damage``, one warning), so a
        reader of a bag with CRCs never sees bytes that failed their check.
        """
        for conn, t_ns, raw in self._raw(topics, start_ns):
            yield conn.topic, t_ns, raw

    def _raw(self, topics: Sequence[str], start_ns: int | None
             ) -> Iterator[tuple[Connection | _McapConnection, int, bytes | memoryview]]:
        conns = [c for t in topics for c in self._by_topic.get(t, [])]
        if not conns:
            return
        if self._reader is None:
            for conn, t_ns, raw in self._mcap_messages(conns, start_ns):
                yield conn, int(t_ns), raw
            return
        try:
            for conn, t_ns, raw in self._reader.messages(connections=conns, start=start_ns):
                yield conn, int(t_ns), raw
        except Exception as err:  # noqa: BLE001 - a truncated file raises storage errors
            raise BagError(f"{self.path}: cannot read messages: {err}") from err

    def offered_qos(self, topic: str) -> list[Qos]:
        """The QoS profiles the recording publishers of ``topic`` offered (rosbags ``Qos``).

        What rosbag2's player re-offers from (``hppf_ros.ros.qos.bag_qos``): from the
        connections for bags rosbags reads, else from the metadata's
        ``topics_with_message_count`` (a list, or rosbag2 < 9's YAML string); ``[]`` when
        nothing was recorded.
        """
        if self._reader is not None:
            return [q for c in self._by_topic.get(topic, [])
                    for q in (getattr(c.ext, "offered_qos_profiles", None) or [])]
        out: list[Qos] = []
        for entry in self.metadata.get("topics_with_message_count") or []:
            meta = entry.get("topic_metadata", {}) if isinstance(entry, dict) else {}
            if meta.get("name") == topic:
                try:
                    out += parse_qos(meta.get("offered_qos_profiles") or [])
                except (ReaderError, KeyError, TypeError, AttributeError) as err:
                    raise BagError(f"{self.path}: metadata offered_qos_profiles of {topic} "
                                   f"cannot be read ({err})") from err
        return out

    def damaged_at(self, times_ns: Iterable[int], topics: Iterable[str]) -> bool:
        """Whether a damaged region found so far may have held ``topics`` at ``times_ns``.

        True when the time range of a region holding one of ``topics`` contains one of
        ``times_ns`` (bag times or header stamps). A region is known once the read reached
        its start time, so a caller that has drawn a message later than ``times_ns`` from
        ``messages``/``raw_messages`` gets the answer for every region that could matter.
        """
        wanted = set(topics)
        times = list(times_ns)
        return any(r.start_ns <= t <= r.end_ns
                   for r in self.damage.regions
                   if not r.topics or wanted.intersection(r.topics)  # () = unknown
                   for t in times)

    def lost_messages(self, topics: Iterable[str], start_ns: int | None = None,
                      end_ns: int | None = None) -> int | None:
        """Messages of ``topics`` lost in the damaged regions found so far.

        Those with bag times in ``[start_ns, end_ns]``, counted from the chunks'
        MessageIndex records (outside the chunks, so they usually survive). ``None`` when a
        region holding one of the topics has no readable index for it (the count is then
        unknown, not zero).
        """
        wanted = set(topics)
        lo = -1 if start_ns is None else start_ns
        hi = 2**64 if end_ns is None else end_ns
        count = 0
        for region in self.damage.regions:
            if not region.topics:
                return None  # a chunk whose channels could not be read
            lost = self._lost.get(region, {})
            for topic in wanted.intersection(region.topics):
                if topic not in lost:
                    return None
                count += sum(1 for t in lost[topic] if lo <= t <= hi)
        return count

    def _mcap_messages(self, conns: Sequence[_McapConnection], start_ns: int | None = None
                       ) -> Iterator[tuple[_McapConnection, int, memoryview]]:
        """The connections' messages from every chunk holding one, merged in bag-time order.

        From ``start_ns`` on: chunks that end before it are not read (nor reported damaged).

        Ties keep rosbags' order (chunk position in the file, then position in the chunk).
        Each chunk is read when the merge reaches its start time, so only the chunks that
        overlap the current time are in memory.
        """
        sources = []
        for i, index in enumerate(self._mcap):
            wanted = {c.id: c for c in conns if c.file == i}
            for chunk in index.chunks:
                if start_ns is not None and chunk.end_ns < start_ns:
                    continue
                if not chunk.channel_ids or wanted.keys() & set(chunk.channel_ids):
                    sources.append(self._chunk_messages(i, chunk, wanted))
        for _t, _i, _offset, _pos, conn, t_ns, raw in heapq.merge(*sources):
            if conn is not None and (start_ns is None or t_ns >= start_ns):
                yield conn, t_ns, raw

    def _chunk_messages(self, file: int, chunk: McapChunk,
                        wanted: dict[int, _McapConnection]) -> Iterator[tuple]:
        yield chunk.start_ns, file, chunk.offset, -1, None, 0, None  # read lazily, on merge
        try:
            messages = self._mcap[file].read_chunk(chunk)
        except DamagedChunkError as err:
            self._report_damage(file, chunk, str(err))
            return
        picked = [(t, file, chunk.offset, pos, wanted[cid], t, raw)
                  for pos, (t, cid, raw) in enumerate(messages) if cid in wanted]
        yield from sorted(picked, key=lambda m: m[0])

    def _report_damage(self, file: int, chunk: McapChunk, reason: str) -> None:
        """Record a damaged chunk once (one warning line per region and reader)."""
        if (file, chunk.offset) in self._damaged:
            return
        index = self._mcap[file]
        topics = tuple(sorted({index.channels[c].topic for c in chunk.channel_ids
                               if c in index.channels}))
        region = DamagedRegion(topics, chunk.start_ns, chunk.end_ns, reason)
        self._damaged[(file, chunk.offset)] = region
        self._lost[region] = {index.channels[c].topic: times
                              for c, times in index.lost_times(chunk).items()
                              if c in index.channels}
        self.damage.regions.append(region)
        log.warning("%s: damaged region skipped (%s): %s", index.path, reason,
                    self.describe(region))

    def describe(self, region: DamagedRegion) -> str:
        """``topics A, B, 1.234-1.567 s from the bag start``: a region as users are told it."""
        start = self.start_time_ns
        return (f"topics {', '.join(region.topics) or 'unknown'}, "
                f"{(region.start_ns - start) * 1e-9:.3f}-{(region.end_ns - start) * 1e-9:.3f} s "
                f"from the bag start")

    def _damaged_frame_set(self, stamp: int, times: set[int], topics: set[str]) -> bool:
        """Whether a frame set may have lost a message to a damaged region of ``topics``.

        True when its stamp or one of its messages' bag times lies in the time range of a
        damaged chunk that held one of ``topics``.
        """
        return self.damaged_at((stamp, *times), topics)

    def _lost_frame_sets(self, seen: set[int], image_topics: Sequence[str]) -> int:
        """Frame sets whose every message was in damaged chunks, from the message indexes.

        Counted as the distinct bag times of lost image messages (the header stamps, in the
        bags this package writes) that no surviving message of the iteration carried.
        """
        lost = {t for times in self._lost.values() for topic in image_topics
                for t in times.get(topic, ())}
        return len(lost - seen)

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

    def frame_sets(self, cameras: Sequence[str] | None = None, sync: str = "approximate"
                   ) -> Iterator[FrameSet]:
        """Frame sets of the named cameras (default all), in stamp order.

        Views follow the order of ``cameras``; images are ``(H, W, 3)`` uint8 RGB copies.
        ``sync``: ``approximate`` (default: free-running cameras whose stamps differ by a few
        ms) or ``exact`` (equal header stamps), the node's policies
        (``hppf_ros.ros.sync``, ROS-free) behind its ``CameraSynchronizer``: a set's stamp is
        the reference (first delivering) camera's, and a camera that stopped or lags is left
        out of the sets once the others are a frame interval ahead of it (while two cameras
        deliver), then taken back with its next image. ``missing_views`` counts, per
        camera, the frame sets formed without it.
        """
        from hppf_ros.ros.sync import (
            ABSENT,
            ApproximateTimeSynchronizer,
            CameraSynchronizer,
            ExactTimeSynchronizer,
            SyncedSet,
        )

        if sync not in SYNC_POLICIES:
            raise BagError(f"{self.path}: sync {sync!r} is not one of {', '.join(SYNC_POLICIES)}")
        names = self._select(cameras)
        poses = {n: self._camera_pose(n) for n in names}
        joint_order = self._joint_order()
        image_topics = {tp.image_topic(n): i for i, n in enumerate(names)}
        info_topics = {tp.camera_info_topic(n): n for n in names}
        topics = [*image_topics, *info_topics, tp.GROUND_TRUTH_JOINTS]
        wanted = set(topics)
        infos: dict[str, dict[int, Any]] = {n: {} for n in names}
        latest_info: dict[str, Any] = {}
        ground_truth: dict[int, Any] = {}
        camera_cache: dict[str, tuple[tuple, Camera]] = {}
        ready: list[SyncedSet] = []
        seen: set[int] = set()
        unused: list[dict[int, int]] = [{} for _ in names]  # per camera: stamp -> bag time
        self.dropped_frame_sets = 0
        self.damage.frame_sets_skipped = 0
        self.missing_views = dict.fromkeys(names, 0)

        def policy(n_inputs: int, callback: Any) -> Any:
            if sync == "exact":
                return ExactTimeSynchronizer(n_inputs, SYNC_QUEUE_SIZE, callback)
            return ApproximateTimeSynchronizer(n_inputs, SYNC_QUEUE_SIZE, callback)

        # Offline the whole stream is there and bag time stands in for arrival time: a
        # camera is left out once later sets of the others exist (OFFLINE_TIMEOUT_FRAMES
        # intervals ahead: one interval is the normal lead within one bag time, plus
        # jitter); the sets it missed in the meantime are formed from the others then.
        synchroniser = CameraSynchronizer(len(names), policy, ready.append,
                                          inputs_per_camera=1,
                                          timeout_frames=OFFLINE_TIMEOUT_FRAMES,
                                          min_timeout_s=0.0)

        def info_of(n: str, stamp: int) -> Any:
            info = infos[n].get(stamp) or latest_info.get(n)
            if info is None:
                raise BagError(f"{self.path}: no {tp.camera_info_topic(n)} message before "
                               f"its image stamped {stamp}")
            return info

        def real(m: Any) -> bool:
            return m is not ABSENT and m is not _END

        def emit(synced: SyncedSet) -> FrameSet:
            stamp = synced.stamp_ns
            views = []
            for i, n in enumerate(names):
                if not real(synced.messages[i]):
                    self.missing_views[n] += 1
                    continue
                _t, msg = synced.messages[i]
                cam = self._cached_camera(camera_cache, n, info_of(n, synced.stamps_ns[i]),
                                          poses[n])
                image = image_to_array(msg, tp.image_topic(n))
                if image.shape[:2] != (cam.height, cam.width):
                    raise BagError(f"{self.path}: {tp.image_topic(n)} at stamp "
                                   f"{synced.stamps_ns[i]}: image {image.shape[1]}x"
                                   f"{image.shape[0]} differs from camera_info "
                                   f"{cam.width}x{cam.height}")
                views.append(CameraView(name=n, camera=cam, image=image))
            gt = ground_truth.get(stamp)
            if gt is None and sync == "approximate":
                near = [s for s in ground_truth
                        if abs(s - stamp) <= synchroniser.interval_ns // 2]
                gt = ground_truth[min(near, key=lambda s: abs(s - stamp))] if near else None
            joints = (None if gt is None else
                      pose_array_to_joints(gt, tp.GROUND_TRUTH_JOINTS)[joint_order])
            return FrameSet(stamp_ns=stamp, views=views, frame=self._frame_number(stamp),
                            ground_truth=joints)

        def flush(before: int | None) -> Iterator[FrameSet]:
            """Sets whose messages all lie before bag time ``before`` (None: every set).

            Waiting for the bag time to move past them lets the camera_info and ground
            truth that share their bag time arrive first, whatever their order.
            """
            while ready:
                synced = ready[0]
                if sum(real(m) for m in synced.messages) < min(2, len(names)):
                    ready.pop(0)  # the end marker's own set
                    continue
                times = {m[0] for m in synced.messages if real(m)}
                if before is not None and max(times) >= before:
                    return
                ready.pop(0)
                for i, m in enumerate(synced.messages):
                    if real(m):
                        unused[i].pop(synced.stamps_ns[i], None)
                if self._damaged_frame_set(synced.stamp_ns, times, wanted):
                    self.damage.frame_sets_skipped += 1
                else:
                    yield emit(synced)

        batch: list[tuple[int, int, int, Any]] = []   # the images of one bag time

        def feed() -> None:
            # Reference camera last: a camera coming back with this bag time's image is
            # live again before the reference's stamp would be filled in for it.
            for index, stamp, t_ns, msg in sorted(batch, key=lambda b: -b[0]):
                synchroniser.add(index, stamp, (t_ns, msg), t_ns * 1e-9)
            batch.clear()

        last_stamp = 0
        for topic, t_ns, msg in self.messages(topics):
            if batch and t_ns != batch[0][2]:
                feed()
            yield from flush(t_ns)
            stamp = header_stamp_ns(msg)
            seen.update((stamp, t_ns))
            last_stamp = max(last_stamp, stamp)
            if topic in image_topics:
                index = image_topics[topic]
                unused[index][stamp] = t_ns
                batch.append((index, stamp, t_ns, msg))
            elif topic in info_topics:
                n = info_topics[topic]
                latest_info[n] = msg
                infos[n][stamp] = msg
                del_before = stamp - SYNC_QUEUE_SIZE * synchroniser.interval_ns
                for old in [s for s in infos[n] if s < del_before]:
                    del infos[n][old]
            else:
                ground_truth[stamp] = msg
        feed()
        # The end of the bag: a later message on every camera publishes the last sets.
        end = last_stamp + 4 * SYNC_QUEUE_SIZE * synchroniser.interval_ns
        for i in range(len(names)):
            synchroniser.add(i, end, _END, end * 1e-9)
        yield from flush(None)
        # Images no set used: lost to a damaged region (one frame set per stamp), else
        # dropped (the frame sets lost: the most such images of one camera).
        damaged = {s for left in unused for s, t in left.items()
                   if self._damaged_frame_set(s, {t}, wanted)}
        self.damage.frame_sets_skipped += len(damaged)
        self.dropped_frame_sets = max(sum(s not in damaged for s in left) for left in unused)
        self.damage.frame_sets_skipped += self._lost_frame_sets(seen, list(image_topics))
        if self.damage.frame_sets_skipped:
            log.warning("%s: %d frame set(s) skipped for damaged regions (cameras %s)",
                        self.path, self.damage.frame_sets_skipped, names)
        if self.dropped_frame_sets:
            log.warning("%s: %d incomplete frame set(s) dropped (cameras %s)", self.path,
                        self.dropped_frame_sets, names)
        for n, count in self.missing_views.items():
            if count:
                log.warning("%s: camera %s missing from %d frame set(s), formed from the "
                            "other cameras", self.path, n, count)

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
    """The metadata YAML stored inside a bare ``.db3`` file, if any (MCAP: ``McapIndex``)."""
    with closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True)) as db:
        row = db.execute(
            "SELECT metadata FROM metadata ORDER BY metadata_version DESC LIMIT 1").fetchone()
    return None if row is None else str(row[0])


def read_frame_sets(path: str | os.PathLike[str],
                    cameras: Sequence[str] | None = None) -> Iterator[FrameSet]:
    """Frame sets of the bag at ``path`` (opened and closed around the iteration)."""
    with BagReader(path) as bag:
        yield from bag.frame_sets(cameras)
