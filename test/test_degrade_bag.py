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

"""Real rigs offline: jittered stamps (free-running cameras) and a camera that stops, read by
``BagReader.frame_sets`` and tracked by ``hppf track`` from bags the converter wrote."""

import json

import numpy as np
import pytest

from hppf_ros.cli import main
from hppf_ros.data.bag import topics as tp
from hppf_ros.data.bag.codec import build
from hppf_ros.data.bag.humaneva2bag import convert_sequence
from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.bag.writer import AtomicBagWriter
from hppf_ros.data.humaneva import HumanEvaSequence
from hppf_ros.data.messages import header_stamp_ns, stamp_fields
from hppf_ros.data.synth.cache import default_sequence

#: The measured case of issue 13: C2's stamps 4 ms late, C4's 3 ms early.
JITTER_NS = {"C2": 4_000_000, "C4": -3_000_000}
N_SETS = 24
#: Frame sets (0-based, of N_SETS) without C2's messages: 8 sets = 0.4 s at 20 Hz.
OUTAGE = range(8, 16)


@pytest.fixture(scope="module")
def walk(tmp_path_factory):
    seq = HumanEvaSequence(default_sequence(), "S2", "Combo", 1)
    out = tmp_path_factory.mktemp("bags") / "walk.bag"
    convert_sequence(seq, out, step=3, first=1, last=1 + 3 * (N_SETS - 1), progress=False)
    return out


def rewrite(src, dst, edit):
    """Copy bag ``src`` to ``dst``: ``edit(topic, msg, index)`` restamps a message in place
    or returns False to leave it out (``index``: the frame set's, by its original stamp)."""
    with BagReader(src) as r, AtomicBagWriter(dst) as w:
        stamps = sorted({header_stamp_ns(m) for _, _, m in r.messages([tp.image_topic("C1")])})
        index = {s: i for i, s in enumerate(stamps)}
        conns = {}
        for topic, (msgtype, _n) in r.topics.items():
            qos = r.offered_qos(topic) or tp.STREAM_QOS
            conns[topic] = w.add_connection(topic, msgtype, qos)
        for topic, t_ns, msg in r.messages(list(r.topics)):
            stamp = header_stamp_ns(msg) if hasattr(msg, "header") else None
            if edit(topic, msg, index.get(stamp)) is False:
                continue
            w.write(conns[topic], t_ns, msg)
        for key, value in r.custom_data.items():
            w.set_custom_data(key, value)


def restamp(msg, delta_ns):
    msg.header.stamp = build("builtin_interfaces/msg/Time",
                             stamp_fields(header_stamp_ns(msg) + delta_ns))


@pytest.fixture(scope="module")
def jittered(walk, tmp_path_factory):
    out = tmp_path_factory.mktemp("bags") / "jittered.bag"

    def edit(topic, msg, _i):
        for cam, delta in JITTER_NS.items():
            if topic in (tp.image_topic(cam), tp.camera_info_topic(cam)):
                restamp(msg, delta)
    rewrite(walk, out, edit)
    return out


@pytest.fixture(scope="module")
def outage(walk, tmp_path_factory):
    out = tmp_path_factory.mktemp("bags") / "outage.bag"

    def edit(topic, _msg, i):
        if topic in (tp.image_topic("C2"), tp.camera_info_topic("C2")) and i in OUTAGE:
            return False
        return True
    rewrite(walk, out, edit)
    return out


def test_jittered_stamps_form_every_frame_set_with_the_reference_stamp(walk, jittered):
    with BagReader(walk) as r:
        plain = list(r.frame_sets())
    with BagReader(jittered) as r:
        exact = list(r.frame_sets(sync="exact"))
        assert r.dropped_frame_sets == N_SETS          # the measured failure, still available
        sets = list(r.frame_sets())
        assert r.dropped_frame_sets == 0 and r.missing_views == dict.fromkeys(
            ["C1", "C2", "C3", "C4"], 0)
    assert exact == []
    assert len(sets) == N_SETS
    for got, want in zip(sets, plain, strict=True):
        assert got.stamp_ns == want.stamp_ns and got.frame == want.frame   # C1's stamps
        assert got.camera_names == ["C1", "C2", "C3", "C4"]
        np.testing.assert_array_equal(got.ground_truth, want.ground_truth)
        for a, b in zip(got.views, want.views, strict=True):
            np.testing.assert_array_equal(a.image, b.image)


def test_a_camera_that_stops_is_left_out_and_taken_back(walk, outage):
    with BagReader(outage) as r:
        sets = list(r.frame_sets())
        assert r.missing_views == {"C1": 0, "C2": len(OUTAGE), "C3": 0, "C4": 0}
        assert r.dropped_frame_sets == 0
    with BagReader(walk) as r:
        plain = list(r.frame_sets())
    assert [s.stamp_ns for s in sets] == [s.stamp_ns for s in plain]
    for i, fs in enumerate(sets):
        want = ["C1", "C3", "C4"] if i in OUTAGE else ["C1", "C2", "C3", "C4"]
        assert fs.camera_names == want, i


def track(bag, tmp_path, name, *extra):
    js = tmp_path / f"{name}.json"
    assert main(["track", str(bag), "--particles", "100", "--seed", "1", "--quiet",
                 "--json", str(js), *extra]) == 0
    return json.loads(js.read_text())


def test_hppf_track_goes_on_through_an_outage_and_jitter(walk, jittered, outage, tmp_path,
                                                        capsys):
    plain = track(walk, tmp_path, "plain")
    jitter = track(jittered, tmp_path, "jitter")
    out = track(outage, tmp_path, "outage")
    printed = capsys.readouterr().out
    for s in (plain, jitter, out):
        assert s["frame_sets"] == N_SETS and s["sync"] == "approximate"
        assert [st["event"] for st in s["steps"]] == ["initialised"] + ["tracked"] * (N_SETS - 1)
    assert plain["missing_cameras"] == {} and jitter["missing_cameras"] == {}
    runs = out["missing_cameras"]["C2"]
    first, last = OUTAGE[0], OUTAGE[-1]
    assert runs == [{"from_stamp_ns": plain["steps"][first]["stamp_ns"],
                     "from_frame": plain["steps"][first]["frame"],
                     "to_stamp_ns": plain["steps"][last]["stamp_ns"],
                     "to_frame": plain["steps"][last]["frame"], "frame_sets": len(OUTAGE)}]
    assert "camera C2 missing from 8 frame sets (1 outage(s))" in printed
    # Measured (100 particles, seed 1): 37.4 mm all cameras, 47.3 mm through the outage;
    # dropping those sets instead lost the body (issue 13: 481 mm mean on the 40-set walk).
    # The <= 10 % goal is over 5 seeds at 200 particles (docs, not this one-seed test).
    assert out["error_3d_abs_mm"] <= 1.5 * plain["error_3d_abs_mm"]
    assert max(out["per_frame_3d_mm"]) < 100
    assert jitter["error_3d_abs_mm"] <= 1.5 * plain["error_3d_abs_mm"]
