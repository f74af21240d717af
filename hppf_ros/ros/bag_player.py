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

"""``bag_player``: replay a rosbag2 bag with pure rclpy + rosbags (ros-conventions.md 6).

``ros2 run hppf_ros bag_player BAG [--rate R] [--clock [HZ]] [--loop] [--start-offset S]
[--delay S] [--topics T ...] [--exclude-topics T ...] [--lockstep] [--lockstep-topic T]
[--lockstep-timeout S]``

Why not ``ros2 bag play``: rosbag2 has no pip wheel, and the bags' extrinsics live on
``/tf_static`` (tf2_msgs/TFMessage), a type rclpy cannot publish without tf2_msgs. So:

- every topic whose type imports is replayed as the **raw CDR bytes** of the bag
  (``publisher.publish(bytes)``: nothing is decoded or re-encoded), in bag-time order,
  paced by bag time / rate from a monotonic wall clock, with the QoS rosbag2 would re-offer
  (``qos.bag_qos``: recorded reliability/durability, keep-last 10, or the recorded depth of
  a deeper transient-local topic: the ``/<cam>/background`` frames stay latched, all of
  them, for a tracker that joins late). After a group of messages with a reliable
  transient-local topic the player waits (up to ``LATCHED_ACK_TIMEOUT_S``) until every
  matched reader has acknowledged them: without it the tracker node received 4 of a burst
  of ten 60 kB background frames before the first frame set (the rest came later, from
  a repair) and started with a model that ``hppf track`` does not have;
- ``/tf_static`` is read in full before playback (several TFMessages merged by child frame,
  later wins, as tf2 does) and each ``world -> <cam>_optical_frame`` transform is relayed as
  a latched geometry_msgs/TransformStamped on ``/<cam>/extrinsics`` (the package convention
  of ros-conventions.md 4.5); when tf2_msgs *is* importable ``/tf_static`` is replayed too;
- ``--clock [HZ]`` publishes rosgraph_msgs/Clock on ``/clock`` at HZ (default 40 Hz),
  carrying the player's bag time (paused while ``--lockstep`` waits), so nodes run with
  ``use_sim_time:=true``; a ``/clock`` recorded in the bag is then not replayed. The ticks
  come from a thread of their own on the monotonic clock, not from an executor timer: the
  player itself may be given ``use_sim_time:=true`` (a launch file passes it to every
  node), and a timer on its ROS clock would wait for the ``/clock`` only it publishes; and
  rclpy's executor costs ~0.5 ms of Python per timer callback, which at 200 Hz was a third
  of the player's CPU in a live replay (``hppf bench node``). Every other wait of the
  player is on the monotonic wall clock too, so a paused ``/clock`` holds up nothing;
- ``--lockstep`` first waits until every replayed topic has a subscriber, then after each
  frame set (all messages sharing one bag time, at least one of them an ``/<cam>/image_raw``;
  the background frames, 1 ms before the first set, go out before it unanswered) waits until
  the tracker's ``--lockstep-topic`` (``/hppf_tracker/joints``) carried a message whose
  header stamp is at least the frame set's image stamp, or ``--lockstep-timeout`` passed
  (warning, then it goes on). So an evaluation run drops nothing however slow the tracker.

The bag is read through ``BagReader``: each MCAP chunk is checked against its CRC as it is
read, and a damaged chunk is one warning (bag, topics, time range, as the reader says it)
and skipped, the rest replays. ``--lockstep`` does not wait for a frame set that may have
lost a message to the damage (the tracker's synchroniser would never complete it); the
end-of-play summary line names the damaged regions and counts the messages skipped (from
the chunks' message indexes) and those frame sets. A bag without CRCs is said to be
unverified, once.

Exit code 0 at the end of the bag, and after SIGINT or SIGTERM (the replay stops between
two messages, the bag is closed, the publishers destroyed before the context shuts down:
``hppf_ros.ros.shutdown``); 2 with a message naming the bag when it is missing, corrupt, or
has nothing to replay.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import importlib
import logging
import struct
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from typing import Any

from hppf_ros.data.bag import topics as tp
from hppf_ros.data.bag.codec import deserialize, serialize
from hppf_ros.errors import HppfError
from hppf_ros.ros.shutdown import (
    ShutdownRequest,
    Spinner,
    program_args,
    refuse,
    ros_session,
)

DEFAULT_CLOCK_HZ = 40.0
DEFAULT_LOCKSTEP_TOPIC = "/hppf_tracker/joints"
DEFAULT_LOCKSTEP_TIMEOUT_S = 30.0
#: Lockstep gives up when the answer topic has had no publisher for this long.
LOCKSTEP_GONE_S = 2.0
#: Longest wait for the readers to acknowledge a group's messages of a latched topic.
LATCHED_ACK_TIMEOUT_S = 10.0
#: The acknowledgement wait runs in steps of this many seconds, to see a stop request.
ACK_POLL_S = 0.1
CLOCK_TOPIC = "/clock"
EXTRINSICS_SUFFIX = "/extrinsics"
TRANSFORM_STAMPED_TYPE = "geometry_msgs/msg/TransformStamped"


class PlayerError(RuntimeError, HppfError):
    """The bag cannot be replayed; the message names the bag and the reason."""


# ---------------------------------------------------------------- ROS-free helpers

def message_class(msgtype: str) -> type | None:
    """The rclpy class of ``pkg/msg/Type``, or None when its package does not import."""
    try:
        package, kind, name = msgtype.split("/")
        return getattr(importlib.import_module(f"{package}.{kind}"), name)
    except (ValueError, ImportError, AttributeError):
        return None


def cdr_header_stamp_ns(raw: bytes) -> int:
    """``header.stamp`` [ns] of a CDR-serialised stamped message, read without decoding it.

    A stamped message starts with its std_msgs/Header, whose first member is the stamp
    (int32 sec, uint32 nanosec) right after the 4-byte encapsulation header, whose second
    byte gives the endianness (1 = little endian).
    """
    if len(raw) < 12:
        raise ValueError(f"CDR message of {len(raw)} bytes is too short for a header stamp")
    order = "<" if raw[1] == 1 else ">"
    sec, nanosec = struct.unpack_from(order + "iI", raw, 4)
    return sec * 1_000_000_000 + nanosec


def extrinsics_topic(camera: str) -> str:
    """``/<camera>/extrinsics``: where the world -> optical-frame transform is latched."""
    return f"/{camera}{EXTRINSICS_SUFFIX}"


def merged_static_transforms(messages: Sequence[bytes]) -> dict[str, Any]:
    """``{child_frame_id: rosbags TransformStamped}`` of CDR TFMessages, later wins (tf2)."""
    merged: dict[str, Any] = {}
    for raw in messages:
        for tf in deserialize(raw, tp.TF_MESSAGE_TYPE).transforms:
            merged[tf.child_frame_id] = tf
    return merged


def camera_extrinsics_cdr(transforms: dict[str, Any]) -> dict[str, bytes]:
    """``{camera: CDR TransformStamped}`` for every ``<cam>_optical_frame`` child."""
    out = {}
    for child, tf in transforms.items():
        camera = tp.camera_of_frame(child)
        if camera is not None:
            out[camera] = serialize(tf)
    return out


@dataclasses.dataclass
class Group:
    """All messages that share one bag time, in bag order: ``(topic, raw CDR)``.

    ``image_stamps_ns`` are the stamps of its ``/<cam>/image_raw`` messages (not of other
    Image topics such as ``/<cam>/background``, which no tracker answers). ``damaged``: a
    damaged region of the bag may have held more of its messages (they were skipped), so
    a tracker may never answer it.
    """

    time_ns: int
    messages: list[tuple[str, bytes]]
    image_stamps_ns: list[int]
    damaged: bool = False

    @property
    def is_frame_set(self) -> bool:
        """Whether the group carries images (a frame set the tracker will answer)."""
        return bool(self.image_stamps_ns)


class BagSource:
    """The replayable content of one bag: topics, types, QoS and message groups.

    Read through ``BagReader``, so MCAP chunks are checked against their CRCs: a damaged
    region is warned once (by the reader's log) and skipped, and the rest replays.
    """

    def __init__(self, path: str, topics: Sequence[str] | None = None,
                 exclude: Sequence[str] = (), skip_clock: bool = False) -> None:
        from hppf_ros.data.bag.reader import BagReader

        self.path = path
        self.reader = BagReader(path)  # BagError naming the bag when missing or corrupt
        try:
            self._select(topics, exclude, skip_clock)
        except BaseException:
            self.reader.close()
            raise

    def _select(self, topics: Sequence[str] | None, exclude: Sequence[str],
                skip_clock: bool) -> None:
        recorded = {t: msgtype for t, (msgtype, _n) in self.reader.topics.items()}
        self.skipped: dict[str, str] = {}  # topic -> why it is not replayed
        self.types: dict[str, str] = {}  # replayed topic -> msgtype
        wanted = set(topics) if topics else None
        if wanted is not None and (missing := wanted - recorded.keys()):
            raise PlayerError(f"{self.path}: no topic(s) {sorted(missing)} in the bag")
        for topic, msgtype in recorded.items():
            if wanted is not None and topic not in wanted:
                continue
            if topic in exclude or (skip_clock and topic == CLOCK_TOPIC):
                continue
            if topic != tp.TF_STATIC and message_class(msgtype) is None:
                self.skipped[topic] = f"type {msgtype} is not importable"
                continue
            self.types[topic] = msgtype
        self.static_transforms: dict[str, Any] = {}
        if tp.TF_STATIC in self.types:
            raws = [bytes(raw) for _t, _ns, raw in self.reader.raw_messages([tp.TF_STATIC])]
            try:
                self.static_transforms = merged_static_transforms(raws)
            except Exception as err:  # noqa: BLE001 - rosbags raises several types
                raise PlayerError(f"{self.path}: {tp.TF_STATIC}: cannot decode ({err})"
                                  ) from err
            if message_class(tp.TF_MESSAGE_TYPE) is None:
                self.skipped[tp.TF_STATIC] = (f"type {tp.TF_MESSAGE_TYPE} is not importable; "
                                              f"relayed as /<cam>{EXTRINSICS_SUFFIX}")
                del self.types[tp.TF_STATIC]
        if not self.types and not self.static_transforms:
            raise PlayerError(f"{self.path}: nothing to replay (skipped: {self.skipped})")

    @property
    def start_time_ns(self) -> int:
        """Bag time of the first message."""
        return self.reader.start_time_ns

    @property
    def streamed_topics(self) -> list[str]:
        """The topics ``groups`` replays (``/tf_static`` went out before, merged)."""
        return [t for t in self.types if t != tp.TF_STATIC]

    def topic_types(self) -> dict[str, tuple[str, list[Any]]]:
        """``{topic: (msgtype, recorded QoS profiles)}`` of the replayed topics."""
        return {t: (msgtype, self.reader.offered_qos(t)) for t, msgtype in self.types.items()}

    def groups(self, start_offset_ns: int = 0) -> Iterator[Group]:
        """Message groups from ``start + start_offset_ns`` on, one per distinct bag time.

        A group is marked ``damaged`` when a damaged region of the replayed topics covers
        its time or its image stamps (the reader knows every such region by the time the
        next group's first message is drawn).
        """
        streamed = self.streamed_topics
        if not streamed:
            return
        start = self.start_time_ns + max(0, start_offset_ns)
        current: Group | None = None

        def finished(group: Group) -> Group:
            group.damaged = self.reader.damaged_at(
                (group.time_ns, *group.image_stamps_ns), streamed)
            return group

        for topic, t_ns, raw in self.reader.raw_messages(streamed, start_ns=start):
            if current is not None and t_ns != current.time_ns:
                yield finished(current)
                current = None
            if current is None:
                current = Group(t_ns, [], [])
            data = bytes(raw)
            current.messages.append((topic, data))
            if self.types[topic] == tp.IMAGE_TYPE and tp.camera_of_image_topic(topic):
                current.image_stamps_ns.append(cdr_header_stamp_ns(data))
        if current is not None:
            yield finished(current)

    def close(self) -> None:
        """Close the bag."""
        self.reader.close()


class PlaybackClock:
    """The player's bag time: runs at ``rate`` from a monotonic wall clock, can pause.

    Thread-safe: the play loop moves it, the /clock thread reads it. It starts paused at
    ``bag_start_ns`` (``--delay`` and the lockstep start-up wait do not advance it).
    """

    def __init__(self, bag_start_ns: int, rate: float) -> None:
        self.rate = rate
        self._lock = threading.Lock()
        self._bag_ref = bag_start_ns
        self._wall_ref = time.monotonic_ns()
        self._paused_at: int | None = bag_start_ns
        self._paused_wall: int | None = None
        self._credit_ns = 0

    def now_ns(self) -> int:
        """Current bag time [ns]."""
        with self._lock:
            if self._paused_at is not None:
                return self._paused_at
            return self._bag_ref + int((time.monotonic_ns() - self._wall_ref) * self.rate)

    def wall_delay_s(self, bag_ns: int) -> float:
        """Wall seconds until bag time ``bag_ns`` is due (<= 0: due now)."""
        return (bag_ns - self.now_ns()) / self.rate / 1e9

    def pause(self) -> None:
        """Freeze the bag time (lockstep wait)."""
        with self._lock:
            if self._paused_at is None:
                self._paused_wall = time.monotonic_ns()
                self._paused_at = (self._bag_ref
                                   + int((self._paused_wall - self._wall_ref) * self.rate))

    def resume(self) -> None:
        """Let the bag time run on from where it was frozen.

        The wait is kept as credit for :meth:`catch_up`: a tracker that took longer than a
        frame interval to answer gets the next set at once, not one more interval later.
        """
        with self._lock:
            if self._paused_at is not None:
                now = time.monotonic_ns()
                if self._paused_wall is not None:
                    self._credit_ns += int((now - self._paused_wall) * self.rate)
                self._bag_ref = self._paused_at
                self._wall_ref = now
                self._paused_at = None
                self._paused_wall = None

    def catch_up(self, bag_ns: int) -> None:
        """Spend the lockstep credit: move the bag time on towards ``bag_ns``, never past it.

        So lock-step replay keeps the bag's pace when the tracker is faster than it, and
        runs at the tracker's pace (no idle interval after each answer) when it is slower;
        ``/clock`` never shows a time beyond the next message.
        """
        with self._lock:
            if self._credit_ns <= 0 or self._paused_at is not None:
                self._credit_ns = 0
                return
            now = self._bag_ref + int((time.monotonic_ns() - self._wall_ref) * self.rate)
            self._bag_ref += max(0, min(self._credit_ns, bag_ns - now))
            self._credit_ns = 0

    def restart(self, bag_ns: int) -> None:
        """Jump to bag time ``bag_ns`` now (start of a loop)."""
        with self._lock:
            self._bag_ref = bag_ns
            self._wall_ref = time.monotonic_ns()
            self._paused_at = None
            self._paused_wall = None
            self._credit_ns = 0


# ---------------------------------------------------------------- the ROS node

def _parse_args(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="bag_player", description="Replay a rosbag2 bag (MCAP or sqlite3) with rclpy.",
        epilog="Extrinsics in /tf_static are relayed as latched /<cam>/extrinsics.")
    p.add_argument("bag", help="bag directory, .mcap or .db3 file")
    p.add_argument("-r", "--rate", type=float, default=1.0, help="playback rate (> 0)")
    p.add_argument("--clock", nargs="?", type=float, const=DEFAULT_CLOCK_HZ, default=None,
                   metavar="HZ", help=f"publish /clock at HZ (default {DEFAULT_CLOCK_HZ:g})")
    p.add_argument("-l", "--loop", action="store_true", help="replay until shut down")
    p.add_argument("--start-offset", type=float, default=0.0, metavar="S",
                   help="start S seconds after the bag's start")
    p.add_argument("-d", "--delay", type=float, default=0.0, metavar="S",
                   help="sleep S seconds before each pass")
    p.add_argument("--topics", nargs="+", default=None, metavar="T", help="only these topics")
    p.add_argument("--exclude-topics", nargs="+", default=[], metavar="T",
                   help="not these topics")
    p.add_argument("--lockstep", action="store_true",
                   help="after each frame set wait for the tracker's output with its stamp")
    p.add_argument("--lockstep-topic", default=DEFAULT_LOCKSTEP_TOPIC,
                   help=f"stamped output to wait for (default {DEFAULT_LOCKSTEP_TOPIC})")
    p.add_argument("--lockstep-timeout", type=float, default=DEFAULT_LOCKSTEP_TIMEOUT_S,
                   metavar="S", help="give up waiting after S seconds (default "
                   f"{DEFAULT_LOCKSTEP_TIMEOUT_S:g})")
    p.add_argument("--linger", type=float, default=1.0, metavar="S",
                   help="keep the publishers up S seconds after the end (default 1)")
    args = p.parse_args(list(argv))
    if not args.rate > 0:
        p.error(f"--rate must be > 0, got {args.rate}")
    if args.clock is not None and not args.clock > 0:
        p.error(f"--clock must be > 0 Hz, got {args.clock}")
    if args.start_offset < 0:
        print(f"bag_player: warning: negative --start-offset {args.start_offset} ignored",
              file=sys.stderr)
        args.start_offset = 0.0
    return args


class BagPlayer:
    """The replay node (``hppf_bag_player``); ``play()`` runs one or more passes.

    Every wait (pacing, lockstep, acknowledgements, ``--delay``, ``--linger``) ends early
    when ``stop`` is requested (SIGINT/SIGTERM).
    """

    def __init__(self, source: BagSource, args: argparse.Namespace,
                 stop: ShutdownRequest) -> None:
        from rclpy.node import Node

        from hppf_ros.ros import qos

        self.source = source
        self.args = args
        self.stop = stop
        self.node = Node("hppf_bag_player")
        self.log = self.node.get_logger()
        self.clock = PlaybackClock(source.start_time_ns + int(args.start_offset * 1e9),
                                   args.rate)
        self.publishers: dict[str, Any] = {}
        self._latched: set[str] = set()
        for topic, (msgtype, profiles) in source.topic_types().items():
            cls = message_class(msgtype)
            profile = qos.bag_qos(profiles)
            self.publishers[topic] = self.node.create_publisher(cls, topic, profile)
            if profile.durability == qos.LATCHED_QOS.durability and \
                    profile.reliability == qos.LATCHED_QOS.reliability:
                self._latched.add(topic)
        for topic, why in source.skipped.items():
            self.log.warning(f"{source.path}: not replaying {topic}: {why}")
        self._extrinsics = camera_extrinsics_cdr(source.static_transforms)
        if self._extrinsics:
            from geometry_msgs.msg import TransformStamped

            for camera, raw in self._extrinsics.items():
                pub = self.node.create_publisher(TransformStamped, extrinsics_topic(camera),
                                                 qos.LATCHED_QOS)
                pub.publish(raw)
                self.publishers[extrinsics_topic(camera)] = pub
        self._clock_pub = None
        self._clock_thread: threading.Thread | None = None
        self._clock_done = threading.Event()
        if args.clock is not None:
            from rosgraph_msgs.msg import Clock

            self._clock_pub = self.node.create_publisher(Clock, CLOCK_TOPIC, qos.CLOCK_QOS)
            self._clock_thread = threading.Thread(target=self._tick_clock, args=(args.clock,),
                                                  name="hppf_clock", daemon=True)
            self._clock_thread.start()
        self._answered = threading.Condition()
        self._latest_answer_ns: int | None = None
        if args.lockstep:
            from geometry_msgs.msg import PoseArray

            self.node.create_subscription(PoseArray, args.lockstep_topic, self._on_answer,
                                          qos.OUTPUT_QOS)
        self.frame_sets_published = 0
        self.lockstep_timeouts = 0
        #: topic -> messages the middleware refused to publish (warned once per topic)
        self.publish_failures: dict[str, int] = {}
        #: frame sets published without some of their messages (damaged regions)
        self.frame_sets_damaged = 0
        #: messages of the replayed topics skipped in damaged regions (None: unknown)
        self.messages_lost: int | None = 0

    def _tick_clock(self, hz: float) -> None:
        """Publish ``/clock`` every ``1 / hz`` s of monotonic time until :meth:`close`.

        Ticks are due on a fixed grid from the start, so a late tick does not shift the
        next ones; ticks missed altogether (the process was not scheduled) are skipped.
        """
        from rosgraph_msgs.msg import Clock

        period, msg = 1.0 / hz, Clock()
        due = time.monotonic()
        while not self._clock_done.wait(max(0.0, due - time.monotonic())):
            msg.clock.sec, msg.clock.nanosec = divmod(self.clock.now_ns(), 1_000_000_000)
            self._clock_pub.publish(msg)
            due += period
            if due < time.monotonic():
                due = time.monotonic() + period

    def close(self) -> None:
        """Stop the ``/clock`` ticks and destroy the node (before the context shuts down)."""
        self._clock_done.set()
        if self._clock_thread is not None:
            self._clock_thread.join(timeout=5.0)
        self.node.destroy_node()

    def _on_answer(self, msg: Any) -> None:
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        with self._answered:
            if self._latest_answer_ns is None or stamp > self._latest_answer_ns:
                self._latest_answer_ns = stamp
            self._answered.notify_all()

    def _wait_for_answer(self, stamp_ns: int) -> bool:
        """Wait for the answer to a frame set; PlayerError once the answering node is gone."""
        deadline = time.monotonic() + self.args.lockstep_timeout
        alone_since = None
        with self._answered:
            while self._latest_answer_ns is None or self._latest_answer_ns < stamp_ns:
                now = time.monotonic()
                if now >= deadline or self.stop.requested:
                    return False
                if self.node.count_publishers(self.args.lockstep_topic) > 0:
                    alone_since = None
                elif alone_since is None:
                    alone_since = now
                elif now - alone_since > LOCKSTEP_GONE_S:
                    raise PlayerError(f"lockstep: nothing publishes {self.args.lockstep_topic} "
                                      f"any more (the tracker stopped?)")
                self._answered.wait(min(deadline - now, 0.1))
        return True

    def wait_for_subscribers(self, timeout_s: float) -> bool:
        """Lockstep start: every replayed topic matched, and the answer topic has a writer."""
        deadline = time.monotonic() + timeout_s
        lonely = list(self.publishers)
        while time.monotonic() < deadline and not self.stop.requested:
            lonely = [t for t, p in self.publishers.items() if p.get_subscription_count() == 0]
            answer = self.node.count_publishers(self.args.lockstep_topic) > 0
            if not lonely and answer:
                self.stop.sleep(0.2)  # let the readers' side of the matching settle too
                return True
            self.stop.sleep(0.05)
        if self.stop.requested:
            return False
        self.log.warning(f"lockstep: still no subscriber on {lonely} or no publisher on "
                         f"{self.args.lockstep_topic} after {timeout_s:g} s; playing anyway")
        return False

    def _wait_for_acks(self, topics: set[str]) -> None:
        """Wait until every matched reader has the latched messages just published."""
        from rclpy.duration import Duration

        for topic in sorted(topics):
            deadline = time.monotonic() + LATCHED_ACK_TIMEOUT_S
            while not self.publishers[topic].wait_for_all_acked(Duration(seconds=ACK_POLL_S)):
                if self.stop.requested:
                    return
                if time.monotonic() >= deadline:
                    self.log.warning(f"{topic}: not acknowledged by every reader within "
                                     f"{LATCHED_ACK_TIMEOUT_S:g} s; going on")
                    break

    def play_once(self) -> None:
        """One pass over the bag from the start offset (ends early on a stop request)."""
        offset_ns = int(self.args.start_offset * 1e9)
        self.clock.restart(self.source.start_time_ns + offset_ns)
        # A new pass replays the same stamps: answers of the last pass must not count.
        with self._answered:
            self._latest_answer_ns = None
        last_ns = None
        with contextlib.closing(self.source.groups(offset_ns)) as groups:
            for group in groups:
                self.clock.catch_up(group.time_ns)
                if self.stop.sleep(self.clock.wall_delay_s(group.time_ns)):
                    break
                self._play_group(group)
                last_ns = group.time_ns
        self.clock.pause()  # /clock stays at the last message's time after the end
        if last_ns is not None:
            lost = self.source.reader.lost_messages(
                self.source.streamed_topics, self.source.start_time_ns + offset_ns, last_ns)
            self.messages_lost = (None if lost is None or self.messages_lost is None
                                  else self.messages_lost + lost)

    def _publish(self, topic: str, raw: bytes) -> None:
        """Publish one message; one the middleware refuses is counted and skipped.

        Fast DDS can refuse a publication while a subscriber leaves (seen as ``RCLError:
        cannot publish data`` when a tracker node was stopped mid-replay); the replay goes on
        for the subscribers that remain.
        """
        from rclpy._rclpy_pybind11 import RCLError

        try:
            self.publishers[topic].publish(raw)
        except RCLError as err:
            count = self.publish_failures.get(topic, 0)
            self.publish_failures[topic] = count + 1
            if count == 0:
                self.log.warning(f"{topic}: a message could not be published ({err}); "
                                 f"skipped, the replay goes on")

    def _play_group(self, group: Group) -> None:
        for topic, raw in group.messages:
            self._publish(topic, raw)
        self._wait_for_acks({t for t, _ in group.messages} & self._latched)
        if group.is_frame_set and group.damaged:
            self.frame_sets_damaged += 1  # the tracker may never answer it: not waited for
        elif group.is_frame_set:
            self.frame_sets_published += 1
            if self.args.lockstep:
                self.clock.pause()
                stamp = min(group.image_stamps_ns)
                answered = self._wait_for_answer(stamp)
                if not answered and not self.stop.requested:
                    self.lockstep_timeouts += 1
                    self.log.warning(
                        f"lockstep: no {self.args.lockstep_topic} with stamp >= {stamp} "
                        f"within {self.args.lockstep_timeout:g} s; going on")
                self.clock.resume()

    def _damage_summary(self) -> str:
        """``; N damaged region(s) skipped (...): M message(s) skipped, ...`` or ``""``."""
        reader = self.source.reader
        regions = reader.damage.regions
        if not regions:
            return ""
        lost = "an unknown number of" if self.messages_lost is None else self.messages_lost
        return (f"; {len(regions)} damaged region(s) skipped "
                f"({'; '.join(reader.describe(r) for r in regions)}): {lost} message(s) "
                f"skipped, {self.frame_sets_damaged} frame set(s) incomplete (not waited for)")

    def play(self) -> None:
        """``--delay``, then one pass (or passes until stopped with ``--loop``)."""
        if self.args.lockstep:
            self.wait_for_subscribers(self.args.lockstep_timeout)
        while not self.stop.sleep(self.args.delay):
            self.play_once()
            if not self.args.loop:
                break
        self.log.info(f"{self.source.path}: {self.frame_sets_published} frame set(s) "
                      f"replayed, {self.lockstep_timeouts} lockstep timeout(s)"
                      + self._damage_summary()
                      + "".join(f"; {n} message(s) on {t} not published"
                                for t, n in self.publish_failures.items())
                      + (f"; stopped by {self.stop.reason}" if self.stop.requested else ""))
        self.stop.sleep(self.args.linger)  # reliable and latched data reach slow joiners


class _ReaderLog(logging.Handler):
    """The bag reader's log lines (damage, unverified bags) as ``bag_player: warning: ...``.

    They come before the node exists (``/tf_static`` is read first), so they go straight
    to stderr like the player's other early messages.
    """

    def emit(self, record: logging.LogRecord) -> None:
        print(f"bag_player: {record.levelname.lower()}: {record.getMessage()}",
              file=sys.stderr, flush=True)


def _show_reader_log() -> None:
    reader_log = logging.getLogger("hppf_ros.data.bag")
    if not any(isinstance(h, _ReaderLog) for h in reader_log.handlers):
        reader_log.addHandler(_ReaderLog(logging.INFO))
    reader_log.setLevel(logging.INFO)
    reader_log.propagate = False


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point ``bag_player``: 0 at the end or on SIGINT/SIGTERM, 2 on a bad bag."""
    argv = list(sys.argv if argv is None else argv)
    _show_reader_log()
    try:
        args = _parse_args(program_args(argv)[1:])
        source = BagSource(args.bag, args.topics, args.exclude_topics,
                           skip_clock=args.clock is not None)
        with contextlib.closing(source), ros_session(argv) as stop:
            player = BagPlayer(source, args, stop)
            try:
                with Spinner([player.node], stop):
                    player.play()
            finally:
                player.close()
    except HppfError as err:
        return refuse("bag_player", err)
    return 0


if __name__ == "__main__":
    sys.exit(main())
