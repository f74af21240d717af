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

"""BagReader on real bags (MCAP and sqlite3) written by the package's own writer."""

import json
import logging
import shutil

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, Message
from mcap.stream_reader import StreamReader, breakup_chunk
from rosbags.rosbag2 import Reader

from hppf_ros.camera import Camera
from hppf_ros.data.bag import topics as tp
from hppf_ros.data.bag.errors import BagError
from hppf_ros.data.bag.humaneva2bag import write_frame_sets
from hppf_ros.data.bag.reader import BagReader, read_frame_sets
from hppf_ros.data.bag.writer import AtomicBagWriter
from hppf_ros.data.messages import (
    camera_info_message_fields,
    image_fields,
    joints_to_pose_array_fields,
    transform_fields,
)
from hppf_ros.frame import CameraView, FrameSet
from hppf_ros.joints import JOINT_NAMES

W, H = 24, 16


def _cameras(width: int = W, height: int = H) -> list[Camera]:
    cams = []
    for i, az in enumerate((0.3, 2.0)):
        centre = [4.0 * np.cos(az), 4.0 * np.sin(az), 1.5]
        cams.append(Camera.look_at(f"C{i + 1}", centre, [0.0, 0.0, 1.0], width, height,
                                   fx=20.0 + i, fy=19.5, cx=11.5, cy=7.5 - i, skew=0.0,
                                   dist=np.array([-0.1 * i, 0.01, 0.0, 0.001, 0.0])))
    return cams


def _frame_sets(cams, frames, rng, gt_every=2):
    out = []
    for f in frames:
        views = [CameraView(c.name, c, rng.integers(0, 256, (c.height, c.width, 3),
                                                    dtype=np.uint8))
                 for c in cams]
        gt = rng.normal(size=(15, 3)) if f % gt_every == 1 else None
        out.append(FrameSet(stamp_ns=0, views=views, frame=f, ground_truth=gt))
    return out


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_round_trip_images_cameras_stamps_ground_truth(tmp_path, storage):
    cams = _cameras()
    sets = _frame_sets(cams, [1, 4, 7, 10], np.random.default_rng(0))
    bag = tmp_path / "bag"
    with AtomicBagWriter(bag, storage=storage) as w:
        report = write_frame_sets(w, cams, sets, ground_truth=True,
                                  tf_stamp_ns=tp.frame_stamp_ns(1))
        w.set_custom_data("cameras", '["C1", "C2"]')
        w.set_custom_data("stamp_epoch_ns", str(tp.HUMANEVA_EPOCH_NS))
    assert report.frames_written == [1, 4, 7, 10] and report.ground_truth_frames == 2

    with BagReader(bag) as r:
        assert r.camera_names == ["C1", "C2"]
        assert r.has_ground_truth
        assert r.topics[tp.image_topic("C2")] == (tp.IMAGE_TYPE, 4)
        assert r.topics[tp.TF_STATIC] == (tp.TF_MESSAGE_TYPE, 1)
        assert r.metadata["storage_identifier"] == storage
        read_cams = r.cameras
        got = list(r.frame_sets())
        gt = r.ground_truth()
        assert r.dropped_frame_sets == 0
    for cam in cams:
        rc = read_cams[cam.name]
        assert (rc.width, rc.height) == (W, H)
        for name in ("fx", "fy", "cx", "cy", "skew"):
            assert getattr(rc, name) == pytest.approx(getattr(cam, name), abs=1e-12)
        np.testing.assert_allclose(rc.dist, cam.dist, atol=1e-15)
        np.testing.assert_allclose(rc.R, cam.R, atol=1e-12)
        np.testing.assert_allclose(rc.t, cam.t, atol=1e-12)
    assert [fs.frame for fs in got] == [1, 4, 7, 10]
    assert [fs.stamp_ns for fs in got] == [tp.frame_stamp_ns(f) for f in (1, 4, 7, 10)]
    for want, fs in zip(sets, got, strict=True):
        assert fs.camera_names == ["C1", "C2"]
        for v_want, v in zip(want.views, fs.views, strict=True):
            np.testing.assert_array_equal(v.image, v_want.image)
            assert v.camera == read_cams[v.name]
        if want.ground_truth is None:
            assert fs.ground_truth is None
        else:
            np.testing.assert_array_equal(fs.ground_truth, want.ground_truth)
    assert sorted(gt) == [tp.frame_stamp_ns(1), tp.frame_stamp_ns(7)]
    # camera subset, in the requested order
    only = list(read_frame_sets(bag, cameras=["C2"]))
    assert [fs.camera_names for fs in only] == [["C2"]] * 4
    np.testing.assert_array_equal(only[2].views[0].image, sets[2].views[1].image)


def _write_by_hand(bag, cams, messages, custom=None):
    """messages: (topic, bag time, field dict); topics registered on first use."""
    types = {tp.TF_STATIC: (tp.TF_MESSAGE_TYPE, tp.TF_STATIC_QOS),
             tp.GROUND_TRUTH_JOINTS: (tp.POSE_ARRAY_TYPE, tp.STREAM_QOS)}
    for c in cams:
        types[tp.image_topic(c.name)] = (tp.IMAGE_TYPE, tp.STREAM_QOS)
        types[tp.camera_info_topic(c.name)] = (tp.CAMERA_INFO_TYPE, tp.STREAM_QOS)
    with AtomicBagWriter(bag) as w:
        conns = {}
        for topic, t, fields in messages:
            if topic not in conns:
                conns[topic] = w.add_connection(topic, *types[topic])
            w.write_fields(conns[topic], t, fields)
        for key, value in (custom or {}).items():
            w.set_custom_data(key, value)


def test_grouping_ignores_order_within_a_bag_time_and_drops_incomplete(tmp_path):
    cams = _cameras()
    rng = np.random.default_rng(1)
    imgs = {(c.name, s): rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
            for c in cams for s in (100, 200, 300)}
    joints = rng.normal(size=(15, 3))
    msgs = [(tp.TF_STATIC, 50, {"transforms": [
        transform_fields(c, 50, "world", tp.optical_frame(c.name)) for c in cams]})]
    for s in (100, 200, 300):
        if s == 100:  # ground truth and camera_info before the images of the same time
            msgs.append((tp.GROUND_TRUTH_JOINTS, s, joints_to_pose_array_fields(joints, s,
                                                                                "world")))
        for c in reversed(cams):
            if s == 200 and c.name == "C1":
                continue  # C1's image of stamp 200 is lost: that set must be dropped
            if s != 300:  # stamp 300 has no camera_info: the earlier one is reused
                msgs.append((tp.camera_info_topic(c.name), s,
                             camera_info_message_fields(c, s, tp.optical_frame(c.name))))
            msgs.append((tp.image_topic(c.name), s,
                         image_fields(imgs[(c.name, s)], s, tp.optical_frame(c.name))))
    bag = tmp_path / "bag"
    _write_by_hand(bag, cams, msgs)
    with BagReader(bag) as r:
        got = list(r.frame_sets())
        assert r.dropped_frame_sets == 1
    assert [fs.stamp_ns for fs in got] == [100, 300]
    assert [fs.frame for fs in got] == [-1, -1]  # no HumanEva time base in this bag
    np.testing.assert_array_equal(got[0].ground_truth, joints)
    assert got[1].ground_truth is None
    for fs in got:
        for v in fs.views:
            np.testing.assert_array_equal(v.image, imgs[(v.name, fs.stamp_ns)])


def test_missing_tf_and_unknown_camera_are_named(tmp_path):
    cams = _cameras()
    img = np.zeros((H, W, 3), np.uint8)
    msgs = [(tp.TF_STATIC, 1, {"transforms": [
        transform_fields(cams[0], 1, "world", tp.optical_frame("C1"))]})]
    for c in cams:
        msgs.append((tp.camera_info_topic(c.name), 2,
                     camera_info_message_fields(c, 2, tp.optical_frame(c.name))))
        msgs.append((tp.image_topic(c.name), 2, image_fields(img, 2, tp.optical_frame(c.name))))
    bag = tmp_path / "bag"
    _write_by_hand(bag, cams, msgs)
    with BagReader(bag) as r:
        with pytest.raises(BagError, match=r"/tf_static has no transform world -> "
                                           r"C2_optical_frame for camera C2"):
            list(r.frame_sets())
        with pytest.raises(BagError, match=r"no camera\(s\) \['C9'\]"):
            list(r.frame_sets(["C9"]))
        assert [fs.camera_names for fs in r.frame_sets(["C1"])] == [["C1"]]


def test_wrong_joint_order_and_bad_path(tmp_path):
    with pytest.raises(BagError, match="cannot open bag"):
        BagReader(tmp_path / "nothing")
    cams = _cameras()[:1]
    bag = tmp_path / "bag"
    with AtomicBagWriter(bag) as w:
        write_frame_sets(w, cams, _frame_sets(cams, [1], np.random.default_rng(2)),
                         ground_truth=True, tf_stamp_ns=1)
        w.set_custom_data("joint_order", '["pelvis"]')
    with BagReader(bag) as r:
        assert r.custom_json("joint_order") == ["pelvis"]
        with pytest.raises(BagError, match="not a permutation"):
            r.ground_truth()
    # a permuted order is mapped back to JOINT_NAMES order
    bag2 = tmp_path / "bag2"
    joints = np.arange(45.0).reshape(15, 3)
    order = list(reversed(JOINT_NAMES))
    _write_by_hand(bag2, cams, [(tp.GROUND_TRUTH_JOINTS, 5, joints_to_pose_array_fields(
        joints[::-1], 5, "world"))], custom={"joint_order": json.dumps(order)})
    with BagReader(bag2) as r:
        np.testing.assert_array_equal(r.ground_truth()[5], joints)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_raw_messages_are_the_recorded_bytes_from_a_start_time_with_the_recorded_qos(
        tmp_path, storage):
    cams = _cameras()
    sets = _frame_sets(cams, [1, 4, 7, 10], np.random.default_rng(1))
    bag = tmp_path / "bag"
    with AtomicBagWriter(bag, storage=storage) as w:
        write_frame_sets(w, cams, sets, ground_truth=True, tf_stamp_ns=tp.frame_stamp_ns(1))
    topics = [tp.image_topic("C1"), tp.camera_info_topic("C2"), tp.GROUND_TRUTH_JOINTS]
    with Reader(bag) as ref:  # rosbags itself, as the reference
        conns = [c for c in ref.connections if c.topic in topics]
        want = [(c.topic, t, bytes(raw)) for c, t, raw in ref.messages(connections=conns)]
        recorded_qos = {c.topic: c.ext.offered_qos_profiles for c in ref.connections}
    from_7 = tp.frame_stamp_ns(7)
    with BagReader(bag) as r:
        got = [(topic, t, bytes(raw)) for topic, t, raw in r.raw_messages(topics)]
        later = [(topic, t) for topic, t, _ in r.raw_messages(topics, start_ns=from_7)]
        decoded = [(topic, t) for topic, t, _ in r.messages(topics, start_ns=from_7)]
        offered = {topic: r.offered_qos(topic) for topic in r.topics}
        assert r.offered_qos("/not/recorded") == []
    assert len(got) == 4 + 4 + 2 and got == want
    assert later == decoded == [(topic, t) for topic, t, _ in want if t >= from_7]
    assert len(later) == 2 + 2 + 1
    assert offered == recorded_qos and all(offered.values())
    latched = offered[tp.TF_STATIC][0]
    assert (latched.durability.name, latched.reliability.name) == ("TRANSIENT_LOCAL",
                                                                  "RELIABLE")


def _chunk_contents(mcap_path):
    """``[(start ns, end ns, [(topic, log time ns), ...])]`` of every chunk, by the mcap
    library (its own parse of the chunk records), in file order."""
    with mcap_path.open("rb") as f:
        channels = make_reader(f).get_summary().channels
    out = []
    for rec in StreamReader(str(mcap_path), emit_chunks=True).records:
        if isinstance(rec, Chunk):
            out.append((rec.message_start_time, rec.message_end_time,
                        [(channels[m.channel_id].topic, m.log_time)
                         for m in breakup_chunk(rec, validate_crc=True)
                         if isinstance(m, Message)]))
    return out


def test_damaged_chunk_is_skipped_once_and_what_it_held_is_counted(tmp_path, caplog):
    cams = _cameras(200, 150)  # 90 kB images: 30 frame sets fill several 1 MB chunks
    bag = tmp_path / "bag"
    with AtomicBagWriter(bag) as w:
        write_frame_sets(w, cams, _frame_sets(cams, range(1, 31), np.random.default_rng(4)),
                         ground_truth=True, tf_stamp_ns=tp.frame_stamp_ns(1))
    chunks = _chunk_contents(bag / "bag.mcap")
    assert len(chunks) >= 4
    with BagReader(bag) as r:
        clean = [(topic, t) for topic, t, _ in r.raw_messages(list(r.topics))]
        start = r.start_time_ns
    damaged = tmp_path / "damaged"
    shutil.copytree(bag, damaged)
    with (damaged / "bag.mcap").open("r+b") as f, (bag / "bag.mcap").open("rb") as g:
        offsets = [c.chunk_start_offset for c in make_reader(g).get_summary().chunk_indexes]
        middle = sorted(offsets)[len(offsets) // 2]
        f.seek(middle + 5000)
        f.write(np.random.default_rng(5).integers(0, 256, 2000, dtype=np.uint8).tobytes())
    lo, hi, held = chunks[len(chunks) // 2]
    held_topics = sorted({topic for topic, _ in held})
    image = tp.image_topic("C1")
    assert image in held_topics and tp.TF_STATIC not in held_topics
    caplog.set_level(logging.WARNING, logger="hppf_ros.data.bag.reader")
    with BagReader(damaged) as r:
        got = [(topic, t) for topic, t, _ in r.raw_messages(list(r.topics))]
        again = [(topic, t) for topic, t, _ in r.raw_messages([image])]
        (region,) = r.damage.regions
        counts = (r.lost_messages(r.topics), r.lost_messages([image]),
                  r.lost_messages(r.topics, start_ns=hi + 1),
                  r.lost_messages([tp.TF_STATIC]))
        hits = (r.damaged_at([lo], [image]), r.damaged_at([start, hi], [image]),
                r.damaged_at([lo - 1, hi + 1], [image]), r.damaged_at([lo], ["/elsewhere"]))
        told = r.describe(region)
    survivors = list(clean)
    for m in held:
        survivors.remove(m)
    assert got == survivors and again == [m for m in survivors if m[0] == image]
    assert (region.topics, region.start_ns, region.end_ns) == (tuple(held_topics), lo, hi)
    assert counts == (len(held), sum(1 for m in held if m[0] == image), 0, 0)
    assert hits == (True, True, False, False)
    assert told == (f"topics {', '.join(held_topics)}, {(lo - start) * 1e-9:.3f}-"
                    f"{(hi - start) * 1e-9:.3f} s from the bag start")
    lines = [r.getMessage() for r in caplog.records]
    assert lines == [f"{damaged / 'bag.mcap'}: damaged region skipped ({region.reason}): "
                     f"{told}"]  # one line for three reads of the region
    with BagReader(damaged) as r:  # a read that starts after the damage never meets it
        after = [(topic, t) for topic, t, _ in r.raw_messages(list(r.topics), start_ns=hi + 1)]
        assert r.damage.regions == []
    assert after == [m for m in clean if m[1] > hi]
