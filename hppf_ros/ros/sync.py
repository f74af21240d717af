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

"""Message synchronisers for the tracker node: exact and approximate (C++ message_filters).

The tracker needs one Image and one CameraInfo per camera for the same instant. rclpy's
``message_filters`` offers only a greedy, arrival-order-dependent approximate policy, so both
policies are re-implemented here after the C++ ``sync_policies`` (ros2/message_filters,
``exact_time.hpp`` and ``approximate_time.hpp``). This module imports no ROS code: inputs are
plain ``(index, stamp_ns, msg)`` calls, so every property is unit-testable without ROS.

Shared rules of both policies (deliberate, documented choices):

- Stamps are integer nanoseconds (``header.stamp`` as ``sec * 10**9 + nanosec``).
- **Duplicates**: a second message on one input with a stamp that input already delivered
  is ignored and counted (``duplicates`` and ``dropped``). The first copy may already be
  part of a search or of an emitted set; a re-delivery (DDS retransmission, a looping bag
  replayed twice) carries no new information, and keeping the first makes the output
  independent of how often a message is repeated. (C++ ExactTime overwrites instead.)
- **Out of order**: a message older than what its input already delivered (exact: older
  than the last emitted set) is dropped and counted (``out_of_order`` and ``dropped``):
  accepting it could make sets cross. After a clock jump back (looping bag) call ``reset``.
- Callbacks run after the synchroniser's state is consistent again, in emission order, so a
  callback may raise or even call ``add`` again without corrupting the queues.

``CameraSynchronizer`` wraps either policy for cameras that fail (issue 13, "degrade,
don't stop"): an input that lags the others by more than a timeout (``timeout_frames``
frame intervals, measured from the stamps) is declared *absent* and the policy is fed an
``ABSENT`` placeholder at the reference input's stamps in its place, so sets complete with
the inputs that deliver (while at least ``min_cameras`` cameras do); its next message newer
than its last placeholder takes it back. Feeding placeholders instead of rebuilding the
policy over fewer inputs keeps one policy, its statistics and its duplicate and
out-of-order history over the whole run.
"""

from __future__ import annotations

import dataclasses
import operator
from collections import deque
from collections.abc import Callable, Sequence
from typing import Any


@dataclasses.dataclass(frozen=True)
class SyncedSet:
    """One synchronised set: one message per input, with the stamps they carried.

    ``stamps_ns[i]`` and ``messages[i]`` belong to input ``i``. With exact sync all stamps
    are equal; with approximate sync the set's stamp is the reference (first) input's.
    """

    stamps_ns: tuple[int, ...]
    messages: tuple[Any, ...]

    @property
    def stamp_ns(self) -> int:
        """Stamp of the set: the reference input's (index 0), used for every output."""
        return self.stamps_ns[0]

    @property
    def span_ns(self) -> int:
        """Latest minus earliest stamp of the set (0 for exact sync)."""
        return max(self.stamps_ns) - min(self.stamps_ns)


@dataclasses.dataclass
class SyncStatistics:
    """Counters for the node's diagnostics; per-input lists are indexed like the inputs.

    Every accepted call of ``add`` counts in ``received``; a message ends up used (each
    complete set uses one per input), ``dropped`` (for any reason, including duplicates
    and out-of-order ones, which are also counted on their own), or still pending.
    ``incomplete_sets`` counts partial sets given up: exact sync's partially filled stamps
    discarded by the drop-older rule or the queue limit; approximate sync's candidate sets
    destroyed by a queue overflow before they could be published.
    ``lower_bound_violations`` (approximate only) counts messages that came closer to their
    predecessor than the declared inter-message lower bound, which voids the optimality
    proof of the look-ahead.
    """

    received: list[int]
    dropped: list[int]
    duplicates: list[int]
    out_of_order: list[int]
    lower_bound_violations: list[int]
    complete_sets: int = 0
    incomplete_sets: int = 0

    @classmethod
    def zeros(cls, n_inputs: int) -> SyncStatistics:
        """All counters at zero for ``n_inputs`` inputs."""
        return cls(*([0] * n_inputs for _ in range(5)))

    def copy(self) -> SyncStatistics:
        """An independent snapshot (the synchroniser keeps counting in its own object)."""
        return SyncStatistics(
            list(self.received),
            list(self.dropped),
            list(self.duplicates),
            list(self.out_of_order),
            list(self.lower_bound_violations),
            self.complete_sets,
            self.incomplete_sets,
        )

    def key_values(self, input_names: Sequence[str] | None = None) -> list[tuple[str, str]]:
        """Flat ``(key, value)`` strings, the shape of diagnostic_msgs/KeyValue.

        Per-input counters are keyed ``<counter>.<input name>`` (default names: the index).
        """
        n = len(self.received)
        names = [str(i) for i in range(n)] if input_names is None else list(input_names)
        if len(names) != n:
            raise ValueError(f"key_values: {len(names)} input names given for {n} inputs")
        out = [
            ("complete_sets", str(self.complete_sets)),
            ("incomplete_sets", str(self.incomplete_sets)),
        ]
        per_input = ("received", "dropped", "duplicates", "out_of_order", "lower_bound_violations")
        for field in per_input:
            values = getattr(self, field)
            out.extend((f"{field}.{name}", str(v)) for name, v in zip(names, values, strict=True))
        return out


Callback = Callable[[SyncedSet], Any]


class _Synchronizer:
    """Argument checks, statistics and deferred callbacks shared by both policies."""

    def __init__(self, n_inputs: int, queue_size: int, callback: Callback) -> None:
        self.n_inputs = _positive_int("n_inputs", n_inputs)
        self.queue_size = _positive_int("queue_size", queue_size)
        if not callable(callback):
            raise TypeError(f"callback must be callable, got {type(callback).__name__}")
        self._callback = callback
        self._stats = SyncStatistics.zeros(self.n_inputs)
        self._ready: list[SyncedSet] = []

    @property
    def statistics(self) -> SyncStatistics:
        """A snapshot of the counters."""
        return self._stats.copy()

    def _accept(self, index: int, stamp_ns: int) -> tuple[int, int]:
        """Validate one ``add`` call's index and stamp; count it as received."""
        try:
            index = operator.index(index)
            stamp_ns = operator.index(stamp_ns)
        except TypeError:
            raise TypeError(
                f"add(index, stamp_ns, msg): index and stamp_ns must be integers (stamp in "
                f"nanoseconds), got {type(index).__name__} and {type(stamp_ns).__name__}"
            ) from None
        if not 0 <= index < self.n_inputs:
            raise ValueError(
                f"add: input index {index} out of range for a synchroniser of "
                f"{self.n_inputs} inputs"
            )
        self._stats.received[index] += 1
        return index, stamp_ns

    def _reject(self, index: int, duplicate: bool) -> None:
        """Count an input message that is ignored on arrival."""
        self._stats.dropped[index] += 1
        if duplicate:
            self._stats.duplicates[index] += 1
        else:
            self._stats.out_of_order[index] += 1

    def _flush(self) -> None:
        """Call the callback for every set that became ready, oldest first."""
        while self._ready:
            self._callback(self._ready.pop(0))


class ExactTimeSynchronizer(_Synchronizer):
    """Emit a set when every input has a message with the same stamp (C++ ExactTime).

    After a set is emitted, it and every older (partially filled) stamp are discarded; when
    more than ``queue_size`` distinct stamps are waiting, the oldest are discarded. Each
    discarded stamp counts once in ``incomplete_sets`` and its messages in ``dropped``.
    """

    def __init__(self, n_inputs: int, queue_size: int, callback: Callback) -> None:
        super().__init__(n_inputs, queue_size, callback)
        self._tuples: dict[int, list[tuple[Any] | None]] = {}
        self._last_emitted: int | None = None

    def add(self, index: int, stamp_ns: int, msg: Any) -> None:
        """Offer message ``msg`` of input ``index`` with header stamp ``stamp_ns`` [ns]."""
        index, stamp = self._accept(index, stamp_ns)
        if self._last_emitted is not None and stamp <= self._last_emitted:
            self._reject(index, duplicate=stamp == self._last_emitted)
            return
        slots = self._tuples.setdefault(stamp, [None] * self.n_inputs)
        if slots[index] is not None:
            self._reject(index, duplicate=True)
            return
        slots[index] = (msg,)
        if all(s is not None for s in slots):
            del self._tuples[stamp]
            self._last_emitted = stamp
            self._stats.complete_sets += 1
            msgs = tuple(s[0] for s in slots if s is not None)
            self._ready.append(SyncedSet((stamp,) * self.n_inputs, msgs))
            for older in sorted(t for t in self._tuples if t < stamp):
                self._discard(older)
        while len(self._tuples) > self.queue_size:
            self._discard(min(self._tuples))
        self._flush()

    def pending(self) -> list[int]:
        """Messages waiting per input (received but neither used nor dropped)."""
        return [sum(slots[i] is not None for slots in self._tuples.values())
                for i in range(self.n_inputs)]

    def reset(self) -> None:
        """Forget waiting messages and the last emitted stamp (e.g. after a clock jump back).

        The waiting messages count as dropped; statistics are otherwise kept.
        """
        for stamp in sorted(self._tuples):
            self._discard(stamp)
        self._last_emitted = None

    def _discard(self, stamp: int) -> None:
        slots = self._tuples.pop(stamp)
        self._stats.incomplete_sets += 1
        for i, s in enumerate(slots):
            if s is not None:
                self._stats.dropped[i] += 1


class ApproximateTimeSynchronizer(_Synchronizer):
    """The C++ message_filters ApproximateTime policy ("best match", no slop needed).

    Guarantees (for in-order inputs and queues big enough): each message is used at most
    once; sets never cross; sets are contiguous (no set could be formed from the messages
    dropped between two sets); each set has the smallest span (with ``age_penalty``
    favouring earlier sets) among sets contiguous to the previous one; and the output
    depends only on the stamps, not on the interleaving of the inputs.

    ``max_interval_ns``: sets spanning more than this are never formed (None: no limit).
    ``inter_message_lower_bounds_ns[i]``: a guaranteed minimum gap between consecutive
    messages of input ``i`` (e.g. a little under the frame period); it lets the search prove
    a set optimal before the next message of a slow input arrives, so sets come out sooner.
    Unlike the C++ policy (which only warns), out-of-order messages are dropped and counted.
    """

    def __init__(
        self,
        n_inputs: int,
        queue_size: int,
        callback: Callback,
        age_penalty: float = 0.1,
        max_interval_ns: int | None = None,
        inter_message_lower_bounds_ns: Sequence[int] | None = None,
    ) -> None:
        super().__init__(n_inputs, queue_size, callback)
        n = self.n_inputs
        if not age_penalty >= 0.0:
            raise ValueError(f"age_penalty must be >= 0, got {age_penalty}")
        self.age_penalty = float(age_penalty)
        if max_interval_ns is not None:
            max_interval_ns = _non_negative_int("max_interval_ns", max_interval_ns)
        self.max_interval_ns = max_interval_ns
        if inter_message_lower_bounds_ns is None:
            bounds = [0] * n
        else:
            bounds = [
                _non_negative_int(f"inter_message_lower_bounds_ns[{i}]", b)
                for i, b in enumerate(inter_message_lower_bounds_ns)
            ]
            if len(bounds) != n:
                raise ValueError(
                    f"inter_message_lower_bounds_ns has {len(bounds)} entries for {n} inputs"
                )
        self.inter_message_lower_bounds_ns = bounds
        self._deques: list[deque[tuple[int, Any]]] = [deque() for _ in range(n)]
        self._past: list[list[tuple[int, Any]]] = [[] for _ in range(n)]
        self._newest: list[int | None] = [None] * n
        self._has_dropped = [False] * n
        self._candidate: tuple[tuple[int, Any], ...] | None = None
        self._candidate_start = 0
        self._candidate_end = 0
        self._pivot: int | None = None
        self._pivot_time = 0

    def add(self, index: int, stamp_ns: int, msg: Any) -> None:
        """Offer message ``msg`` of input ``index`` with header stamp ``stamp_ns`` [ns]."""
        index, stamp = self._accept(index, stamp_ns)
        newest = self._newest[index]
        if newest is not None:
            if stamp <= newest:
                self._reject(index, duplicate=stamp == newest)
                return
            if stamp - newest < self.inter_message_lower_bounds_ns[index]:
                self._stats.lower_bound_violations[index] += 1
        self._newest[index] = stamp
        dq = self._deques[index]
        dq.append((stamp, msg))
        if all(self._deques):
            self._process()
        # During _process the queue of this input may briefly hold queue_size + 1 messages.
        if len(dq) + len(self._past[index]) > self.queue_size:
            self._recover_all()  # cancels any ongoing candidate search
            dq.popleft()
            self._stats.dropped[index] += 1
            self._has_dropped[index] = True
            if self._pivot is not None:
                self._candidate = None
                self._pivot = None
                self._stats.incomplete_sets += 1
                self._process()  # there may still be enough messages for a new candidate
        self._flush()

    def pending(self) -> list[int]:
        """Messages waiting per input (received but neither used nor dropped)."""
        return [len(d) + len(p) for d, p in zip(self._deques, self._past, strict=True)]

    def set_lower_bounds(self, bounds_ns: Sequence[int]) -> None:
        """Replace ``inter_message_lower_bounds_ns`` (e.g. once the frame interval is known)."""
        bounds = [_non_negative_int(f"inter_message_lower_bounds_ns[{i}]", b)
                  for i, b in enumerate(bounds_ns)]
        if len(bounds) != self.n_inputs:
            raise ValueError(f"inter_message_lower_bounds_ns has {len(bounds)} entries for "
                             f"{self.n_inputs} inputs")
        self.inter_message_lower_bounds_ns = bounds

    def reset(self) -> None:
        """Forget every waiting message and stamp history (e.g. after a clock jump back).

        The waiting messages count as dropped (and a pending candidate as incomplete).
        """
        if self._pivot is not None:
            self._stats.incomplete_sets += 1
        for i, n_waiting in enumerate(self.pending()):
            self._stats.dropped[i] += n_waiting
        n = self.n_inputs
        self._deques = [deque() for _ in range(n)]
        self._past = [[] for _ in range(n)]
        self._newest = [None] * n
        self._has_dropped = [False] * n
        self._candidate = None
        self._pivot = None

    # --- the search (process() in approximate_time.hpp) ----------------------------------

    def _penalised(self, duration_ns: int) -> int:
        """``duration * (1 + age_penalty)``, truncated to ns as rclcpp::Duration does."""
        return int(duration_ns * (1.0 + self.age_penalty))

    def _process(self) -> None:
        while all(self._deques):
            end_index, end_time = _boundary([d[0][0] for d in self._deques], latest=True)
            start_index, start_time = _boundary([d[0][0] for d in self._deques], latest=False)
            for i in range(self.n_inputs):
                if i != end_index:
                    # No dropped message could have beaten the ones we hold now, so input i
                    # may serve as pivot again.
                    self._has_dropped[i] = False
            if self._pivot is None:
                too_long = (
                    self.max_interval_ns is not None
                    and end_time - start_time > self.max_interval_ns
                )
                if too_long or self._has_dropped[end_index]:
                    self._deques[start_index].popleft()
                    self._stats.dropped[start_index] += 1
                    continue
                self._make_candidate(start_time, end_time)
                self._pivot = end_index
                self._pivot_time = end_time
                self._move_front_to_past(start_index)
            else:
                better = self._penalised(end_time - self._candidate_end) < (
                    start_time - self._candidate_start
                )
                if better:
                    self._make_candidate(start_time, end_time)  # same pivot and pivot time
                self._move_front_to_past(start_index)
            age_check = self._penalised(end_time - self._candidate_end)
            if start_index == self._pivot:
                # Every candidate for this pivot has been tried: the best one is final.
                self._publish_candidate()
            elif age_check >= self._pivot_time - self._candidate_start:
                # Any future candidate contains [pivot_time, end_time], already too long.
                self._publish_candidate()
            elif not all(self._deques):
                self._virtual_search()

    def _virtual_search(self) -> None:
        """Try to prove the candidate optimal with the inputs' lower bounds on message gaps.

        An empty input's next message cannot come before its last stamp plus its bound (nor
        usefully before the pivot), so assume that optimistic stamp and keep sliding: if
        even that cannot beat the candidate, publish it now instead of waiting.
        """
        moves = [0] * self.n_inputs
        while True:
            times = [self._virtual_time(i) for i in range(self.n_inputs)]
            _, end_time = _boundary(times, latest=True)
            start_index, start_time = _boundary(times, latest=False)
            growth = self._penalised(end_time - self._candidate_end)
            if growth >= self._pivot_time - self._candidate_start:
                self._publish_candidate()  # also undoes the virtual moves
                return
            if growth < start_time - self._candidate_start:
                # An optimistic future candidate beats ours: cannot prove optimality yet.
                for i, k in enumerate(moves):
                    for _ in range(k):
                        self._deques[i].appendleft(self._past[i].pop())
                return
            # start_time < pivot_time here, so start_index has a real (non-virtual) head.
            self._move_front_to_past(start_index)
            moves[start_index] += 1

    def _virtual_time(self, i: int) -> int:
        if self._deques[i]:
            return self._deques[i][0][0]
        last = self._past[i][-1][0]  # non-empty: the candidate holds a message of input i
        return max(last + self.inter_message_lower_bounds_ns[i], self._pivot_time)

    def _make_candidate(self, start_time: int, end_time: int) -> None:
        self._candidate = tuple(d[0] for d in self._deques)
        self._candidate_start = start_time
        self._candidate_end = end_time
        for i, past in enumerate(self._past):
            # A better candidate was found: the older messages set aside are dropped.
            self._stats.dropped[i] += len(past)
            past.clear()

    def _move_front_to_past(self, i: int) -> None:
        self._past[i].append(self._deques[i].popleft())

    def _recover_all(self) -> None:
        for dq, past in zip(self._deques, self._past, strict=True):
            dq.extendleft(reversed(past))
            past.clear()

    def _publish_candidate(self) -> None:
        assert self._candidate is not None
        stamps = tuple(s for s, _ in self._candidate)
        msgs = tuple(m for _, m in self._candidate)
        self._ready.append(SyncedSet(stamps, msgs))
        self._stats.complete_sets += 1
        self._candidate = None
        self._pivot = None
        self._recover_all()
        for dq in self._deques:
            dq.popleft()  # the recovered front of every input is the message just used


def _boundary(times: Sequence[int], latest: bool) -> tuple[int, int]:
    """Index and value of the earliest (or latest) time, with C++'s tie rule.

    Ties go to the lowest index for the earliest and to the highest index for the latest
    (``checkBoundary``/``getVirtualCandidateBoundary``); the pivot choice depends on it.
    """
    index, best = 0, times[0]
    for i, t in enumerate(times):
        if (t < best) != latest:
            index, best = i, t
    return index, best


def _positive_int(name: str, value: int) -> int:
    try:
        value = operator.index(value)
    except TypeError:
        raise TypeError(f"{name} must be an integer, got {type(value).__name__}") from None
    if value < 1:
        raise ValueError(f"{name} must be >= 1, got {value}")
    return value


def _non_negative_int(name: str, value: int) -> int:
    try:
        value = operator.index(value)
    except TypeError:
        raise TypeError(
            f"{name} must be an integer number of nanoseconds, got {type(value).__name__}"
        ) from None
    if value < 0:
        raise ValueError(f"{name} must be >= 0 ns, got {value}")
    return value


# --- cameras that fail: sets of the inputs that deliver ------------------------------------


class _Absent:
    """The placeholder type of an input missing from a set (one instance: ``ABSENT``)."""

    def __repr__(self) -> str:
        return "ABSENT"


#: Stands in a ``SyncedSet.messages`` slot for an input that did not deliver.
ABSENT = _Absent()
#: Share of the frame interval assumed as every input's minimum gap between messages.
LOWER_BOUND_SHARE = 0.5
#: Frame-interval estimate: the median of this many recent gaps of the inputs' stamps.
INTERVAL_GAPS = 16


class CameraSynchronizer:
    """Sets of ``inputs_per_camera`` inputs per camera, going on without a camera that fails.

    Inputs are numbered camera-major (camera ``c``'s inputs are ``c * k .. c * k + k - 1``,
    ``k = inputs_per_camera``; the node's are image, camera_info). ``policy`` is an
    ``ExactTimeSynchronizer`` or ``ApproximateTimeSynchronizer`` factory
    ``policy(n_inputs, callback)``; its sets reach ``callback`` with ``ABSENT`` in the slots
    of absent inputs, so a camera is in a set when none of its slots is ``ABSENT``.

    **Absent**: an input is *late* while the newest stamp of the live inputs is more than
    half a frame interval ahead of its own newest. A late input becomes absent when it has
    delivered nothing for ``timeout_frames`` frame intervals of wall time since it fell
    behind (a camera that stopped: what a lock-step replay, whose stamps wait for the
    tracker, shows) or its stamps lag by that much (a camera that lags or stopped while the
    others stream), and when at least ``min_cameras`` cameras with every input live remain.
    The timeout is in frames because what a tracker can afford to wait for is a number of
    frame sets whatever the rate; ``min_timeout_s`` keeps it above delivery jitter of a fast
    camera. The frame interval is the median gap of the inputs' recent stamps;
    ``default_interval_s`` stands in until two stamps of one input are known.
    An absent input is fed ``ABSENT`` at every stamp of the reference input (the first live
    one); its first real message newer than its last placeholder is forwarded and makes it
    live again; one with the stamp of its last placeholder (give or take half an interval)
    is held back (counted in ``held_back``) but makes it live from its next message on, and
    older ones are held back only.

    Approximate sync needs lower bounds on the inputs' message gaps to publish a set
    without waiting for the next frame (which a lock-step replay never sends before the
    answer): they are set to ``LOWER_BOUND_SHARE`` of the frame interval.
    """

    def __init__(self, n_cameras: int, policy: Callable[[int, Callback], Any],
                 callback: Callback, *, inputs_per_camera: int = 2, min_cameras: int = 2,
                 timeout_frames: float = 3.0, min_timeout_s: float = 0.1,
                 default_interval_s: float = 0.05) -> None:
        self.n_cameras = _positive_int("n_cameras", n_cameras)
        self.inputs_per_camera = _positive_int("inputs_per_camera", inputs_per_camera)
        self.min_cameras = _positive_int("min_cameras", min_cameras)
        if not timeout_frames > 0 or not min_timeout_s >= 0 or not default_interval_s > 0:
            raise ValueError(f"timeout_frames ({timeout_frames}) and default_interval_s "
                             f"({default_interval_s}) must be > 0, min_timeout_s "
                             f"({min_timeout_s}) >= 0")
        self.timeout_frames = float(timeout_frames)
        self.min_timeout_s = float(min_timeout_s)
        self.default_interval_s = float(default_interval_s)
        n = self.n_inputs = self.n_cameras * self.inputs_per_camera
        self._callback = callback
        self._policy = policy(n, self._on_set)
        self._gaps: deque[int] = deque(maxlen=INTERVAL_GAPS)
        self._bound_ns: int | None = None
        self.held_back = [0] * n
        self.absent_sets = [0] * n
        self._placeholders = [0] * n
        self.reset()
        self._update_bounds()

    # --- state -----------------------------------------------------------------------

    def reset(self) -> None:
        """Forget stamps and absences (after a clock jump back); the policy is reset too."""
        n = self.n_inputs
        self._policy.reset()
        self._newest: list[int | None] = [None] * n
        self._behind_since: list[float | None] = [None] * n
        self._absent = [False] * n
        self._last_placeholder: list[int | None] = [None] * n
        self._ref_stamps: deque[int] = deque(maxlen=getattr(self._policy, "queue_size", 10))
        self._last_set_ns: int | None = None

    @property
    def statistics(self) -> SyncStatistics:
        """The policy's counters with ``received`` counting real messages only.

        Per input: ``received + absent_sets = complete_sets + dropped + pending``.
        """
        stats = self._policy.statistics
        stats.received = [r - p for r, p in zip(stats.received, self._placeholders,
                                                strict=True)]
        return stats

    def key_values(self, input_names: Sequence[str]) -> list[tuple[str, str]]:
        """The policy's key/values plus ``absent_sets.<input>`` and ``held_back.<input>``."""
        out = self.statistics.key_values(input_names)
        out += [(f"absent_sets.{name}", str(v))
                for name, v in zip(input_names, self.absent_sets, strict=True)]
        out += [(f"held_back.{name}", str(v))
                for name, v in zip(input_names, self.held_back, strict=True)]
        return out

    def pending(self) -> list[int]:
        """Messages (and placeholders) waiting per input in the policy."""
        return self._policy.pending()

    @property
    def interval_ns(self) -> int:
        """The frame interval [ns]: median recent stamp gap, or ``default_interval_s``."""
        if not self._gaps:
            return int(self.default_interval_s * 1e9)
        return int(sorted(self._gaps)[len(self._gaps) // 2])

    @property
    def timeout_s(self) -> float:
        """How long a late input is waited for [s] before it is declared absent."""
        return max(self.timeout_frames * self.interval_ns * 1e-9, self.min_timeout_s)

    def absent_inputs(self) -> list[int]:
        """Indices of the inputs declared absent now."""
        return [i for i, a in enumerate(self._absent) if a]

    def absent_cameras(self) -> list[int]:
        """Cameras with at least one absent input."""
        k = self.inputs_per_camera
        return sorted({i // k for i in self.absent_inputs()})

    # --- input -------------------------------------------------------------------------

    def add(self, index: int, stamp_ns: int, msg: Any, now_s: float) -> None:
        """Offer ``msg`` of input ``index`` stamped ``stamp_ns`` [ns], arrived at ``now_s``.

        ``now_s`` is a monotonic time in seconds (the node's steady clock).
        """
        index = operator.index(index)
        stamp_ns = operator.index(stamp_ns)
        if not 0 <= index < self.n_inputs:
            raise ValueError(f"add: input index {index} out of range for "
                             f"{self.n_inputs} inputs")
        if self._absent[index]:
            last = self._last_placeholder[index]
            if last is not None and stamp_ns <= last:
                if stamp_ns >= last - self.interval_ns // 2:
                    # Back in step (the stand-in of its stamp was already fed): live again
                    # from its next message on.
                    self._absent[index] = False
                    self._newest[index] = max(stamp_ns, self._newest[index] or stamp_ns)
                    self._behind_since[index] = None
                self.held_back[index] += 1
                return
            self._absent[index] = False  # back: this message is newer than its stand-ins
        newest = self._newest[index]
        if newest is not None and stamp_ns > newest:
            self._gaps.append(stamp_ns - newest)
            self._update_bounds()
        if newest is None or stamp_ns > newest:
            self._newest[index] = stamp_ns
        self._behind_since[index] = None
        is_reference = index == self._reference()
        self._policy.add(index, stamp_ns, msg)
        if is_reference and (not self._ref_stamps or stamp_ns > self._ref_stamps[-1]):
            self._ref_stamps.append(stamp_ns)
            self._fill_absent([stamp_ns])
        self.poll(now_s)

    def poll(self, now_s: float) -> None:
        """Declare the inputs absent that waited too long (call it from a steady timer too)."""
        live = [i for i in range(self.n_inputs) if not self._absent[i]]
        stamps = [self._newest[i] for i in live if self._newest[i] is not None]
        if not stamps:
            return
        lead = max(stamps)
        tolerance = self.interval_ns // 2
        timeout_ns = int(self.timeout_frames * self.interval_ns)
        for i in live:
            newest = self._newest[i]
            if newest is not None and lead - newest <= tolerance:
                self._behind_since[i] = None
                continue
            if self._behind_since[i] is None:
                self._behind_since[i] = now_s
            lag_ns = None if newest is None else lead - newest
            waited = now_s - self._behind_since[i]
            if waited >= self.timeout_s or (lag_ns is not None and lag_ns > timeout_ns):
                self._declare_absent(i)

    # --- internals ---------------------------------------------------------------------

    def _reference(self) -> int:
        """The first live input: its stamps are the sets' stamps while others are absent."""
        return next((i for i in range(self.n_inputs) if not self._absent[i]), 0)

    def _complete_cameras(self, without: int) -> int:
        k = self.inputs_per_camera
        return sum(all(not self._absent[j] for j in range(c * k, c * k + k))
                   for c in range(self.n_cameras) if c != without // k)

    def _declare_absent(self, index: int) -> None:
        if self._complete_cameras(index) < self.min_cameras:
            return
        self._absent[index] = True
        self._behind_since[index] = None
        # Stand in for the stamps the reference delivered since its last set.
        floor = max(s for s in (self._last_set_ns, self._newest[index], -1) if s is not None)
        self._fill_absent([s for s in self._ref_stamps if s > floor])

    def _fill_absent(self, stamps: Sequence[int]) -> None:
        for stamp in stamps:
            for i in self.absent_inputs():
                last = self._last_placeholder[i]
                if last is not None and stamp <= last:
                    continue
                self._last_placeholder[i] = stamp
                self._placeholders[i] += 1
                self._policy.add(i, stamp, ABSENT)

    def _update_bounds(self) -> None:
        """Approximate policy: lower bounds from the frame interval, once it is known."""
        if not hasattr(self._policy, "set_lower_bounds"):
            return
        bound = int(LOWER_BOUND_SHARE * self.interval_ns)
        if self._bound_ns is None or abs(bound - self._bound_ns) > self._bound_ns // 4:
            self._bound_ns = bound
            self._policy.set_lower_bounds([bound] * self.n_inputs)

    def _on_set(self, synced: SyncedSet) -> None:
        self._last_set_ns = synced.stamp_ns
        for i, m in enumerate(synced.messages):
            if m is ABSENT:
                self.absent_sets[i] += 1
        self._callback(synced)
