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

"""Exact and approximate message synchronisers (hppf_ros.ros.sync), without ROS.

The approximate policy is checked against the five guarantees of the C++ message_filters
ApproximateTime policy on seeded random stamp streams, with brute force on small cases.
"""

import itertools
import subprocess
import sys

import numpy as np
import pytest

from hppf_ros.ros.sync import (
    ABSENT,
    ApproximateTimeSynchronizer,
    CameraSynchronizer,
    ExactTimeSynchronizer,
    SyncedSet,
    SyncStatistics,
)

MS = 1_000_000  # ns


def collector():
    out: list[SyncedSet] = []
    return out, out.append


def assert_accounting(sync, stats: SyncStatistics):
    """Every received message is used, dropped or still pending: nothing is lost silently."""
    pending = sync.pending()
    for i in range(sync.n_inputs):
        assert stats.received[i] == stats.complete_sets + stats.dropped[i] + pending[i]


# --- exact ------------------------------------------------------------------------------


def test_exact_interleaved_inputs_emit_every_frame_in_order():
    rng = np.random.default_rng(1)
    sets, cb = collector()
    sync = ExactTimeSynchronizer(3, 5, cb)
    frames = [1_000 * MS + k * 16_666_667 for k in range(30)]
    # Each frame's three messages arrive in a random input order, and the first message of
    # frame k+1 arrives before the last one of frame k: inputs overlap frames.
    arrivals = []
    for k, stamp in enumerate(frames):
        order = rng.permutation(3)
        arrivals.extend((int(i), stamp, (int(i), k)) for i in order)
    for j in range(2, len(arrivals) - 1, 3):
        arrivals[j], arrivals[j + 1] = arrivals[j + 1], arrivals[j]
    for a in arrivals:
        sync.add(*a)
    assert [s.stamp_ns for s in sets] == frames
    for k, s in enumerate(sets):
        assert s.stamps_ns == (frames[k],) * 3
        assert s.messages == ((0, k), (1, k), (2, k))
        assert s.span_ns == 0
    st = sync.statistics
    assert st.complete_sets == 30
    assert st.incomplete_sets == 0
    assert st.dropped == [0, 0, 0]
    assert sync.pending() == [0, 0, 0]


def test_exact_set_drops_every_older_partial_set():
    sets, cb = collector()
    sync = ExactTimeSynchronizer(2, 10, cb)
    sync.add(0, 1 * MS, "a1")
    sync.add(0, 2 * MS, "a2")
    sync.add(0, 3 * MS, "a3")
    sync.add(1, 2 * MS, "b2")  # completes 2: partial set 1 is given up, 3 stays
    assert [s.messages for s in sets] == [("a2", "b2")]
    st = sync.statistics
    assert st.incomplete_sets == 1
    assert st.dropped == [1, 0]
    assert sync.pending() == [1, 0]
    sync.add(1, 1 * MS, "b1")  # too late: older than the last emitted set
    assert sync.statistics.out_of_order == [0, 1]
    assert sync.pending() == [1, 0]
    sync.add(1, 3 * MS, "b3")
    assert [s.messages for s in sets] == [("a2", "b2"), ("a3", "b3")]
    assert_accounting(sync, sync.statistics)


def test_exact_queue_overflow_drops_oldest_stamps():
    sets, cb = collector()
    sync = ExactTimeSynchronizer(2, 3, cb)
    for k in range(1, 6):
        sync.add(0, k * MS, f"a{k}")
    st = sync.statistics
    assert st.incomplete_sets == 2  # stamps 1 and 2 evicted
    assert st.dropped == [2, 0]
    assert sync.pending() == [3, 0]
    sync.add(1, 1 * MS, "b1")  # a new, oldest stamp beyond the limit: evicted at once
    assert sync.statistics.dropped == [2, 1]
    assert sync.pending() == [3, 0]
    sync.add(1, 4 * MS, "b4")  # 4 completes; 3 is older and given up; 5 waits
    assert [s.messages for s in sets] == [("a4", "b4")]
    st = sync.statistics
    assert st.incomplete_sets == 4
    assert sync.pending() == [1, 0]
    assert_accounting(sync, st)


def test_exact_duplicates_keep_the_first_message():
    sets, cb = collector()
    sync = ExactTimeSynchronizer(2, 4, cb)
    sync.add(0, 5 * MS, "first")
    sync.add(0, 5 * MS, "second")
    sync.add(1, 5 * MS, "b")
    sync.add(1, 5 * MS, "b again")  # same stamp as the emitted set
    assert [s.messages for s in sets] == [("first", "b")]
    st = sync.statistics
    assert st.duplicates == [1, 1]
    assert st.out_of_order == [0, 0]
    assert st.dropped == [1, 1]
    assert_accounting(sync, st)


def test_exact_out_of_order_stamps_are_dropped_not_queued():
    sets, cb = collector()
    sync = ExactTimeSynchronizer(2, 4, cb)
    sync.add(0, 10 * MS, "a10")
    sync.add(1, 10 * MS, "b10")
    for i in (0, 1):
        sync.add(i, 7 * MS, "old")
    assert sync.pending() == [0, 0]
    assert sync.statistics.out_of_order == [1, 1]
    sync.add(0, 11 * MS, "a11")
    sync.add(1, 11 * MS, "b11")
    assert [s.stamp_ns for s in sets] == [10 * MS, 11 * MS]


def test_exact_random_losses_emit_exactly_the_complete_frames():
    rng = np.random.default_rng(7)
    n_inputs, n_frames = 4, 200
    present = rng.random((n_frames, n_inputs)) > 0.15
    sets, cb = collector()
    sync = ExactTimeSynchronizer(n_inputs, 3, cb)
    for k in range(n_frames):
        for i in rng.permutation(n_inputs):
            if present[k, i]:
                sync.add(int(i), k * 20 * MS, (int(i), k))
    complete = np.flatnonzero(present.all(axis=1))
    partial = np.flatnonzero(present.any(axis=1) & ~present.all(axis=1))
    assert [s.stamp_ns for s in sets] == [int(k) * 20 * MS for k in complete]
    assert all(s.messages == tuple((i, s.stamp_ns // (20 * MS)) for i in range(4)) for s in sets)
    st = sync.statistics
    assert st.complete_sets == len(complete)
    # A partial last frame may still be waiting; all others were given up.
    last_partial_waits = present[-1].any() and not present[-1].all()
    assert st.incomplete_sets == len(partial) - int(last_partial_waits)
    assert st.received == present.sum(axis=0).tolist()
    assert_accounting(sync, st)


def test_exact_reset_accepts_stamps_after_a_clock_jump_back():
    sets, cb = collector()
    sync = ExactTimeSynchronizer(2, 4, cb)
    sync.add(0, 100 * MS, "a")
    sync.add(1, 100 * MS, "b")
    sync.add(0, 101 * MS, "waiting")
    sync.reset()
    st = sync.statistics
    assert st.dropped == [1, 0]
    assert st.incomplete_sets == 1
    sync.add(0, 1 * MS, "a")
    sync.add(1, 1 * MS, "b")
    assert [s.stamp_ns for s in sets] == [100 * MS, 1 * MS]
    assert_accounting(sync, sync.statistics)


def test_statistics_are_snapshots_and_flatten_to_key_values():
    sets, cb = collector()
    sync = ExactTimeSynchronizer(2, 4, cb)
    sync.add(0, 1, "a")
    sync.add(1, 1, "b")
    sync.add(1, 1, "b")
    snap = sync.statistics
    snap.dropped[0] = 99
    assert sync.statistics.dropped == [0, 1]
    kv = dict(sync.statistics.key_values(["cam1/image_raw", "cam1/camera_info"]))
    assert kv["complete_sets"] == "1"
    assert kv["duplicates.cam1/camera_info"] == "1"
    assert kv["received.cam1/camera_info"] == "2"
    with pytest.raises(ValueError, match="3 input names given for 2 inputs"):
        sync.statistics.key_values(["a", "b", "c"])


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="queue_size must be >= 1"):
        ExactTimeSynchronizer(2, 0, print)
    with pytest.raises(TypeError, match="n_inputs must be an integer"):
        ExactTimeSynchronizer(2.0, 3, print)
    with pytest.raises(TypeError, match="callback must be callable"):
        ExactTimeSynchronizer(2, 3, None)
    with pytest.raises(ValueError, match="age_penalty must be >= 0"):
        ApproximateTimeSynchronizer(2, 3, print, age_penalty=-0.5)
    with pytest.raises(ValueError, match="2 entries for 3 inputs"):
        ApproximateTimeSynchronizer(3, 3, print, inter_message_lower_bounds_ns=[1, 2])
    with pytest.raises(ValueError, match=r"max_interval_ns must be >= 0 ns"):
        ApproximateTimeSynchronizer(3, 3, print, max_interval_ns=-1)
    sync = ExactTimeSynchronizer(2, 3, print)
    with pytest.raises(ValueError, match="input index 2 out of range .* 2 inputs"):
        sync.add(2, 0, "x")
    with pytest.raises(TypeError, match="stamp in nanoseconds"):
        sync.add(0, 1.5, "x")
    sync.add(0, np.int64(5), "numpy integers are fine")
    assert sync.pending() == [1, 0]


def test_sync_module_imports_no_ros():
    code = "import sys, hppf_ros.ros.sync; print(sorted(m for m in sys.modules if 'rclpy' in m))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# --- approximate: hand-traced cases -----------------------------------------------------


def test_approximate_hand_traced_pairs():
    # A: 0 10 20, B: 4 14; all of A arrives first. Traced through process() by hand:
    # pivot B@4, candidate (A0, B4); sliding to (A10, B4) is worse, then the pivot's own
    # head moves: publish. Same again for (A10, B14); A20 waits for a partner.
    sets, cb = collector()
    sync = ApproximateTimeSynchronizer(2, 10, cb, age_penalty=0.0)
    for t in (0, 10, 20):
        sync.add(0, t * MS, f"A{t}")
    for t in (4, 14):
        sync.add(1, t * MS, f"B{t}")
    assert [s.messages for s in sets] == [("A0", "B4"), ("A10", "B14")]
    assert sets[0].stamp_ns == 0 and sets[0].span_ns == 4 * MS
    assert sync.pending() == [1, 0]


def test_approximate_lower_bounds_prove_optimality_earlier():
    # A0 then B1: without a bound on A's spacing, A's next message could come at 1 ms and
    # beat (A0, B1), so the set must wait for it. With "A is at least 9 ms apart" the
    # virtual look-ahead proves (A0, B1) optimal at once.
    for bounds, emitted_after in ((None, 3), ([9 * MS, 0], 2)):
        sets, cb = collector()
        sync = ApproximateTimeSynchronizer(2, 10, cb, inter_message_lower_bounds_ns=bounds)
        arrivals = [(0, 0, "A0"), (1, 1 * MS, "B1"), (0, 10 * MS, "A10")]
        for k, a in enumerate(arrivals, start=1):
            sync.add(*a)
            if k < emitted_after:
                assert sets == []
        assert [s.messages for s in sets] == [("A0", "B1")]


def test_approximate_bound_violations_are_counted():
    sync = ApproximateTimeSynchronizer(2, 10, print, inter_message_lower_bounds_ns=[5 * MS, 0])
    for t in (0, 6, 8, 20):
        sync.add(0, t * MS, None)
    assert sync.statistics.lower_bound_violations == [1, 0]


def test_approximate_queue_overflow_drops_oldest_and_counts():
    sets, cb = collector()
    sync = ApproximateTimeSynchronizer(2, 2, cb, age_penalty=0.0)
    for t in (0, 10, 20, 30, 40):
        sync.add(0, t * MS, f"A{t}")
    st = sync.statistics
    assert st.dropped == [3, 0]
    assert sync.pending() == [2, 0]
    sync.add(1, 31 * MS, "B31")
    assert [s.messages for s in sets] == [("A30", "B31")]
    assert_accounting(sync, sync.statistics)


def test_approximate_overflow_cancels_a_pending_candidate():
    sets, cb = collector()
    sync = ApproximateTimeSynchronizer(2, 3, cb, age_penalty=0.0)
    sync.add(0, 0, "A0")
    sync.add(1, 5 * MS, "B5")  # candidate (A0, B5) waits: A's next message could be closer
    assert sets == [] and sync.pending() == [1, 1]
    for t in (1, 2, 3):  # B piles up beyond its queue while the candidate is open
        sync.add(1, (5 + t) * MS, f"B{5 + t}")
    st = sync.statistics
    assert st.incomplete_sets == 1
    # B5 was dropped, so B may not be the pivot until a later head proves it harmless: the
    # new search (A0, B6) has pivot B and is refused, which drops A0 too (C++ semantics).
    assert st.dropped == [1, 1]
    assert sync.pending() == [0, 3]
    assert sets == []
    sync.add(0, 7 * MS, "A7")
    assert [s.messages for s in sets] == [("A7", "B7")]
    assert_accounting(sync, sync.statistics)


def test_approximate_duplicates_and_out_of_order_are_dropped():
    sets, cb = collector()
    sync = ApproximateTimeSynchronizer(2, 10, cb, age_penalty=0.0)
    sync.add(0, 10 * MS, "A10")
    sync.add(0, 10 * MS, "A10 again")
    sync.add(0, 5 * MS, "A5 late")
    sync.add(1, 10 * MS, "B10")
    assert [s.messages for s in sets] == [("A10", "B10")]
    st = sync.statistics
    assert st.duplicates == [1, 0]
    assert st.out_of_order == [1, 0]
    assert_accounting(sync, st)


# --- approximate: the five guarantees on random streams ---------------------------------


def random_streams(rng, n_topics, n_msgs):
    """Per-topic increasing stamps [ns]: random rates, offsets and jitter."""
    streams = []
    for _ in range(n_topics):
        period = rng.uniform(8, 20) * MS
        gaps = np.maximum(1, period * (1 + rng.uniform(-0.4, 0.4, n_msgs))).astype(np.int64)
        gaps[0] = int(rng.uniform(0, 15 * MS))
        streams.append(np.cumsum(gaps).tolist())
    return streams


def interleave(rng, streams):
    """A random arrival order that keeps each topic's own order."""
    labels = np.concatenate([np.full(len(s), i) for i, s in enumerate(streams)])
    pos = [0] * len(streams)
    out = []
    for i in rng.permutation(labels):
        out.append((int(i), streams[i][pos[i]], (int(i), pos[i])))
        pos[i] += 1
    return out


def run_approx(arrivals, n_topics, **kw):
    """Feed arrivals; return the sets as per-topic message indices and the arrival count
    at which each set came out."""
    sets, cb = collector()
    emitted_at = []
    sync = ApproximateTimeSynchronizer(n_topics, kw.pop("queue_size", 1000), cb, **kw)
    for k, a in enumerate(arrivals):
        sync.add(*a)
        emitted_at.extend([k] * (len(sets) - len(emitted_at)))
    for s in sets:
        assert [m[0] for m in s.messages] == list(range(n_topics))
    index_sets = [tuple(m[1] for m in s.messages) for s in sets]
    return index_sets, emitted_at, sync


def span(streams, idx):
    stamps = [streams[i][k] for i, k in enumerate(idx)]
    return max(stamps) - min(stamps)


def check_structure(streams, index_sets):
    """Guarantees 1-3: used once, never crossing, contiguous."""
    used = [m for s in index_sets for m in enumerate(s)]
    assert len(used) == len(set(used))
    for prev, cur in itertools.pairwise([(-1,) * len(streams), *index_sets]):
        assert all(p < c for p, c in zip(prev, cur, strict=True))  # no crossing
        # Contiguous: if every topic had a message strictly between prev and cur, those
        # dropped messages would form a set of their own.
        assert any(c == p + 1 for p, c in zip(prev, cur, strict=True))


def min_contiguous_span(streams, prev):
    """Brute force: the smallest span of any set after ``prev`` that is contiguous to it."""
    ranges = [range(p + 1, len(s)) for p, s in zip(prev, streams, strict=True)]
    best = None
    for idx in itertools.product(*ranges):
        if any(c == p + 1 for p, c in zip(prev, idx, strict=True)):
            sp = span(streams, idx)
            best = sp if best is None else min(best, sp)
    return best


def test_approximate_guarantees_1_to_4_against_brute_force():
    rng = np.random.default_rng(20240611)
    n_sets = 0
    for trial in range(60):
        n_topics = 2 + trial % 2
        streams = random_streams(rng, n_topics, 7)
        index_sets, _, sync = run_approx(interleave(rng, streams), n_topics, age_penalty=0.0)
        check_structure(streams, index_sets)
        prev = (-1,) * n_topics
        for idx in index_sets:
            assert span(streams, idx) == min_contiguous_span(streams, prev)
            prev = idx
        n_sets += len(index_sets)
        assert_accounting(sync, sync.statistics)
    assert n_sets > 200  # the trials really produced sets to check


@pytest.mark.parametrize("age_penalty", [0.0, 0.1, 1.0])
@pytest.mark.parametrize("use_bounds", [False, True])
def test_approximate_output_independent_of_arrival_order(age_penalty, use_bounds):
    rng = np.random.default_rng(5 + int(10 * age_penalty) + 100 * use_bounds)
    for _ in range(12):
        n_topics = int(rng.integers(2, 5))
        streams = random_streams(rng, n_topics, 25)
        bounds = [int(np.diff(s).min()) for s in streams] if use_bounds else None
        kw = {"age_penalty": age_penalty, "inter_message_lower_bounds_ns": bounds}
        reference, _, _ = run_approx(interleave(rng, streams), n_topics, **kw)
        assert len(reference) >= 5
        check_structure(streams, reference)
        for _ in range(15):
            got, _, sync = run_approx(interleave(rng, streams), n_topics, **kw)
            assert got == reference
            assert sync.statistics.lower_bound_violations == [0] * n_topics


def test_approximate_valid_bounds_change_nothing_but_latency():
    rng = np.random.default_rng(99)
    earlier = 0
    for _ in range(20):
        streams = random_streams(rng, 3, 25)
        arrivals = interleave(rng, streams)
        bounds = [int(np.diff(s).min()) for s in streams]
        plain, at_plain, _ = run_approx(arrivals, 3)
        bounded, at_bounded, _ = run_approx(arrivals, 3, inter_message_lower_bounds_ns=bounds)
        # Bounds may prove the last sets before the stream ends; without them those sets
        # wait for later messages. Far-future messages on every topic release them.
        tail = [(i, streams[i][-1] + 10**9, (i, len(streams[i]))) for i in range(3)]
        released, _, _ = run_approx(arrivals + tail, 3)
        assert bounded[: len(plain)] == plain
        assert released[: len(bounded)] == bounded
        assert all(b <= p for b, p in zip(at_bounded, at_plain, strict=False))
        earlier += sum(b < p for b, p in zip(at_bounded, at_plain, strict=False))
        earlier += len(bounded) - len(plain)
    assert earlier > 20  # the look-ahead really published sets sooner


def test_approximate_max_interval_respected():
    rng = np.random.default_rng(3)
    limit = 4 * MS
    total_sets = 0
    for _ in range(20):
        streams = random_streams(rng, 3, 30)
        index_sets, _, sync = run_approx(interleave(rng, streams), 3, max_interval_ns=limit)
        assert all(span(streams, idx) <= limit for idx in index_sets)
        used = [m for s in index_sets for m in enumerate(s)]
        assert len(used) == len(set(used))
        st = sync.statistics
        assert sum(st.dropped) > 0  # periods up to 20 ms apart: some messages fit nowhere
        assert_accounting(sync, st)
        unlimited, _, _ = run_approx(interleave(rng, streams), 3)
        assert max(span(streams, idx) for idx in unlimited) > limit  # the limit did bite
        total_sets += len(index_sets)
    assert total_sets > 50


def delayed(rng, streams, max_delay_ns):
    """Arrival in stamp order after a random transport delay per message (network-like)."""
    msgs = [(i, t, (i, k)) for i, s in enumerate(streams) for k, t in enumerate(s)]
    arrival = [t + rng.uniform(0, max_delay_ns) for _, t, _ in msgs]
    return [msgs[j] for j in np.argsort(arrival, kind="stable")]


def test_approximate_small_queues_keep_accounting_and_order():
    rng = np.random.default_rng(11)
    for queue_size in (1, 2, 3):
        streams = random_streams(rng, 3, 60)
        arrivals = delayed(rng, streams, 5 * MS)
        index_sets, _, sync = run_approx(arrivals, 3, queue_size=queue_size)
        used = [m for s in index_sets for m in enumerate(s)]
        assert len(used) == len(set(used))
        for prev, cur in itertools.pairwise(index_sets):
            assert all(p < c for p, c in zip(prev, cur, strict=True))
        st = sync.statistics
        assert st.complete_sets == len(index_sets) > 0
        assert all(p <= queue_size for p in sync.pending())
        assert_accounting(sync, st)


def test_approximate_reset_forgets_history():
    sets, cb = collector()
    sync = ApproximateTimeSynchronizer(2, 10, cb)
    sync.add(0, 100 * MS, "A")
    sync.add(1, 100 * MS, "B")
    sync.add(0, 110 * MS, "waiting")
    sync.reset()
    assert sync.pending() == [0, 0]
    sync.add(0, 1 * MS, "A1")
    sync.add(1, 1 * MS, "B1")
    assert [s.messages for s in sets] == [("A", "B"), ("A1", "B1")]
    st = sync.statistics
    assert st.out_of_order == [0, 0]
    assert st.dropped == [1, 0]
    assert_accounting(sync, st)


def test_approximate_modest_queue_suffices_for_network_like_delays():
    # Property 5 in practice: with transport delays under a frame period, a queue of 6
    # already gives the same sets as unbounded queues fed in any order.
    rng = np.random.default_rng(12)
    for _ in range(15):
        streams = random_streams(rng, 3, 60)
        small_queue, _, _ = run_approx(delayed(rng, streams, 5 * MS), 3, queue_size=6)
        unbounded, _, _ = run_approx(interleave(rng, streams), 3)
        assert small_queue == unbounded
        assert len(unbounded) > 20


def test_approximate_on_identical_stamps_behaves_like_exact():
    # The HumanEva case: every camera's Image and CameraInfo carry the frame's stamp. Each
    # set must come out as soon as its last message arrives, whatever the input order.
    rng = np.random.default_rng(4)
    n_inputs, frames = 4, [k * 16_666_667 for k in range(40)]
    sets, cb = collector()
    sync = ApproximateTimeSynchronizer(n_inputs, 5, cb)
    for k, stamp in enumerate(frames):
        for j, i in enumerate(rng.permutation(n_inputs)):
            sync.add(int(i), stamp, (int(i), k))
            assert len(sets) == k + (j == n_inputs - 1)
    assert [s.stamps_ns for s in sets] == [(t,) * n_inputs for t in frames]
    assert all(s.messages == tuple((i, k) for i in range(n_inputs)) for k, s in enumerate(sets))
    assert sync.statistics.dropped == [0] * n_inputs


# --- cameras that fail: CameraSynchronizer -----------------------------------------------

PERIOD = 50 * MS  # a 20 Hz rig
JITTER = (0, 4 * MS, 0, -3 * MS)  # C2 4 ms late, C4 3 ms early (free-running cameras)


def approximate(n, cb):
    return ApproximateTimeSynchronizer(n, 10, cb, max_interval_ns=50 * MS)


def exact(n, cb):
    return ExactTimeSynchronizer(n, 10, cb)


def rig_messages(k: int, cameras=range(4), jitter=JITTER):
    """Image and camera_info of frame ``k`` of the cameras given: (index, stamp, msg)."""
    t0 = 1_000_000 * MS
    return [(2 * c + j, t0 + k * PERIOD + jitter[c], (c, j, k)) for c in cameras for j in (0, 1)]


def stamps_for(policy):
    """Jittered stamps for approximate sync, identical ones for exact sync."""
    return JITTER if policy is approximate else (0, 0, 0, 0)


def cameras_of(synced: SyncedSet) -> list[int]:
    return sorted({m[0] for m in synced.messages if m is not ABSENT})


@pytest.mark.parametrize("policy", [approximate, exact])
def test_camera_sync_lockstep_jitter_forms_every_set_without_waiting(policy):
    """Each set is out as soon as its last message is in (a lock-step player sends nothing
    before the answer), in any arrival order; its stamp is C1's."""
    out, cb = collector()
    sync = CameraSynchronizer(4, policy, cb)
    rng = np.random.default_rng(0)
    for k in range(120):
        msgs = rig_messages(k, jitter=stamps_for(policy))
        for j in rng.permutation(len(msgs)):
            sync.add(*msgs[j], now_s=k * 1.0)
        assert len(out) == k + 1, k
    assert all(cameras_of(s) == [0, 1, 2, 3] for s in out)
    assert [s.stamp_ns for s in out] == [rig_messages(k)[0][1] for k in range(120)]
    assert sync.statistics.lower_bound_violations == [0] * 8
    assert sync.absent_cameras() == []


@pytest.mark.parametrize("policy", [approximate, exact])
def test_camera_sync_lockstep_outage_goes_on_and_takes_the_camera_back(policy):
    """C4 silent for 16 sets of a lock-step replay: each of those sets is formed without C4
    once the timeout passed on the steady clock; C4's return puts it back in the sets."""
    out, cb = collector()
    sync = CameraSynchronizer(4, policy, cb)
    silent = range(10, 26)
    now = 0.0
    absent_seen = []
    for k in range(40):
        cams = [0, 1, 2] if k in silent else [0, 1, 2, 3]
        for i, s, m in rig_messages(k, cams, stamps_for(policy)):
            sync.add(i, s, m, now_s=now)
        if len(out) < k + 1:  # waiting for C4: the node's steady timer polls
            sync.poll(now + sync.timeout_s / 2)
            assert len(out) == k, k
            sync.poll(now + sync.timeout_s)
        assert len(out) == k + 1, k
        absent_seen.append(sync.absent_cameras())
        now += 1.0
    assert sync.timeout_s == pytest.approx(3 * 0.05)
    assert [cameras_of(s) for s in out[:10]] == [[0, 1, 2, 3]] * 10
    assert [cameras_of(s) for s in out[10:26]] == [[0, 1, 2]] * 16
    # C1 comes first here, so set 26 already had C4's stand-in: C4 is back from set 27.
    assert cameras_of(out[26]) == [0, 1, 2]
    assert all(cameras_of(s) == [0, 1, 2, 3] for s in out[27:])
    assert absent_seen[10:26] == [[3]] * 16 and absent_seen[-1] == []
    stats = sync.statistics
    pending = sync.pending()
    for i in range(8):  # real messages + stand-ins = used + dropped + waiting
        assert stats.received[i] + sync.absent_sets[i] == \
            stats.complete_sets + stats.dropped[i] + pending[i]
    assert sync.absent_sets[6] == sync.absent_sets[7] == 17
    assert sync.held_back[6] == sync.held_back[7] == 1  # set 26's C4 messages


def test_camera_sync_streaming_outage_by_stamp_lag():
    """Cameras streaming in real time (arrival = stamp): C4 stops; three frame intervals
    later the sets go on without it, including the ones waiting since it stopped."""
    out, cb = collector()
    sync = CameraSynchronizer(4, approximate, cb)
    for k in range(60):
        cams = [0, 1, 2] if 20 <= k < 36 else [0, 1, 2, 3]
        for i, s, m in sorted(rig_messages(k, cams), key=lambda x: x[1]):
            sync.add(i, s, m, now_s=s * 1e-9)
    stamps = [s.stamp_ns for s in out]
    assert stamps == sorted(set(stamps))
    formed = {(s.stamp_ns - rig_messages(0)[0][1]) // PERIOD: cameras_of(s) for s in out}
    # Every set is formed, the last too (the lower bounds prove it optimal at once).
    assert sorted(formed) == list(range(60))
    assert all(formed[k] == [0, 1, 2] for k in range(20, 36))
    assert all(formed[k] == [0, 1, 2, 3] for k in range(37, 60))


def test_camera_sync_never_below_min_cameras():
    """Two cameras, one stops: no set of one camera; it is not declared absent."""
    out, cb = collector()
    sync = CameraSynchronizer(2, exact, cb)
    for k in range(10):
        for i, s, m in rig_messages(k, [0] if k >= 3 else [0, 1], stamps_for(exact)):
            sync.add(i, s, m, now_s=float(k))
        sync.poll(k + 0.9)
    assert [cameras_of(s) for s in out] == [[0, 1]] * 3
    assert sync.absent_cameras() == []
    assert sync.pending() == [7, 7, 0, 0]  # C1's frames 3..9 wait for C2 (until the queue)


def test_camera_sync_camera_missing_from_the_start():
    """A camera that never delivers is absent after the timeout; sets go on without it."""
    out, cb = collector()
    sync = CameraSynchronizer(3, exact, cb)
    for k in range(5):
        for i, s, m in rig_messages(k, [0, 1], stamps_for(exact)):
            sync.add(i, s, m, now_s=float(k))
        sync.poll(k + 0.5)
    assert [cameras_of(s) for s in out] == [[0, 1]] * 5
    assert sync.absent_cameras() == [2]
