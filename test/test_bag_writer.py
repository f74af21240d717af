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

"""AtomicBagWriter: a bag appears whole under its name or not at all (real rosbags files)."""

from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.rosbag2 import Reader

from hppf_ros.data.bag import topics as tp
from hppf_ros.data.bag.codec import deserialize
from hppf_ros.data.bag.errors import BagError
from hppf_ros.data.bag.writer import AtomicBagWriter


def _header(stamp_ns: int) -> dict:
    return {"stamp": {"sec": stamp_ns // 10**9, "nanosec": stamp_ns % 10**9}, "frame_id": "C1"}


def _write_small_bag(path: Path, storage: str = "mcap", force: bool = False,
                     values: tuple[int, ...] = (7, 8)) -> None:
    with AtomicBagWriter(path, storage=storage, force=force) as w:
        conn = w.add_connection("/C1/image_raw", tp.IMAGE_TYPE, tp.STREAM_QOS)
        for i, v in enumerate(values):
            w.write_fields(conn, 1000 + i, {
                "header": _header(1000 + i), "height": 1, "width": 2, "encoding": "rgb8",
                "is_bigendian": 0, "step": 6, "data": np.full(6, v, np.uint8)})
        w.set_custom_data("who", "test")


def _siblings(path: Path) -> list[str]:
    return sorted(p.name for p in path.parent.iterdir())


@pytest.mark.parametrize("storage,suffix", [("mcap", ".mcap"), ("sqlite3", ".db3")])
def test_complete_bag_is_renamed_into_place(tmp_path, storage, suffix):
    bag = tmp_path / "out"
    _write_small_bag(bag, storage)
    assert _siblings(bag) == ["out"]  # no temporary directory left
    assert sorted(p.name for p in bag.iterdir()) == ["metadata.yaml", f"out{suffix}"]
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["version"] == 9
    assert meta["storage_identifier"] == storage
    assert meta["custom_data"] == {"who": "test", "written_by": "hppf_ros"}
    with Reader(bag) as r:
        got = [(t, deserialize(raw, c.msgtype).data.tolist()) for c, t, raw in r.messages()]
    assert got == [(1000, [7] * 6), (1001, [8] * 6)]


def test_existing_output_refused_unless_force(tmp_path):
    bag = tmp_path / "out"
    _write_small_bag(bag, values=(1,))
    with pytest.raises(BagError, match=str(bag)):
        _write_small_bag(bag, values=(2,))
    with Reader(bag) as r:  # the old bag is untouched
        assert [deserialize(raw, c.msgtype).data[0] for c, _, raw in r.messages()] == [1]
    _write_small_bag(bag, force=True, values=(3, 4))
    assert _siblings(bag) == ["out"]
    with Reader(bag) as r:
        assert [deserialize(raw, c.msgtype).data[0] for c, _, raw in r.messages()] == [3, 4]


@pytest.mark.parametrize("exc", [RuntimeError("disk on fire"), KeyboardInterrupt()])
@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_error_inside_leaves_nothing(tmp_path, exc, storage):
    bag = tmp_path / "out"
    with pytest.raises(type(exc)):
        with AtomicBagWriter(bag, storage=storage) as w:
            conn = w.add_connection("/C1/image_raw", tp.IMAGE_TYPE, tp.STREAM_QOS)
            w.write_fields(conn, 5, {
                "header": _header(5), "height": 1, "width": 1, "encoding": "rgb8",
                "is_bigendian": 0, "step": 3, "data": np.zeros(3, np.uint8)})
            raise exc
    assert list(tmp_path.iterdir()) == []


def test_error_with_force_keeps_the_old_bag(tmp_path):
    bag = tmp_path / "out"
    _write_small_bag(bag, values=(9,))
    with pytest.raises(KeyboardInterrupt):
        with AtomicBagWriter(bag, force=True):
            raise KeyboardInterrupt
    assert _siblings(bag) == ["out"]
    with Reader(bag) as r:
        assert [deserialize(raw, c.msgtype).data[0] for c, _, raw in r.messages()] == [9]


def test_bad_message_fields_leave_nothing_and_name_the_field(tmp_path):
    bag = tmp_path / "out"
    with pytest.raises(KeyError, match="height"):
        with AtomicBagWriter(bag) as w:
            conn = w.add_connection("/C1/image_raw", tp.IMAGE_TYPE, tp.STREAM_QOS)
            w.write_fields(conn, 5, {"header": _header(5)})
    assert list(tmp_path.iterdir()) == []


def test_unknown_storage_and_missing_parent(tmp_path):
    with pytest.raises(BagError, match="unknown storage 'zip'"):
        AtomicBagWriter(tmp_path / "b", storage="zip")
    with pytest.raises(BagError, match=f"directory {tmp_path / 'no'} does not exist"):
        with AtomicBagWriter(tmp_path / "no" / "b"):
            pass


def test_tf_static_qos_is_latched_in_metadata(tmp_path):
    bag = tmp_path / "out"
    with AtomicBagWriter(bag) as w:
        conn = w.add_connection(tp.TF_STATIC, tp.TF_MESSAGE_TYPE, tp.TF_STATIC_QOS)
        w.write_fields(conn, 1, {"transforms": []})
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    (topic,) = meta["topics_with_message_count"]
    (qos,) = topic["topic_metadata"]["offered_qos_profiles"]
    assert (qos["durability"], qos["reliability"], qos["history"], qos["depth"]) == (
        "transient_local", "reliable", "keep_last", 1)


def test_frame_stamps_are_exact_integers():
    # 60 Hz frame F <-> integer ns and back, over a long take.
    frames = np.arange(1, 20001)
    stamps = [tp.frame_stamp_ns(int(f)) for f in frames]
    assert stamps[0] == tp.HUMANEVA_EPOCH_NS
    assert stamps[60] - stamps[0] == 10**9  # frame 61 is exactly one second later
    assert stamps[1] - stamps[0] == 16_666_667  # 16.666... ms rounded half up
    assert [tp.stamp_frame(s) for s in stamps] == frames.tolist()
    assert all(isinstance(s, int) for s in stamps)


def test_bag_is_marked_and_only_our_bags_are_replaced(tmp_path):
    bag = tmp_path / "out"
    _write_small_bag(bag)
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())
    assert meta["rosbag2_bagfile_information"]["custom_data"]["written_by"] == "hppf_ros"
    foreign = tmp_path / "photos"
    foreign.mkdir()
    (foreign / "holiday.jpg").write_bytes(b"\xff\xd8 not ours")
    with pytest.raises(BagError, match=f"{foreign}: refusing to replace a directory"):
        _write_small_bag(foreign, force=True)
    assert [p.name for p in foreign.iterdir()] == ["holiday.jpg"]
    assert (foreign / "holiday.jpg").read_bytes() == b"\xff\xd8 not ours"
    assert _siblings(bag) == ["out", "photos"]


@pytest.mark.parametrize("where", ["same", "inside", "parent", "symlink"])
def test_output_colliding_with_an_input_is_refused(tmp_path, where):
    source = tmp_path / "input_bag"
    _write_small_bag(source, values=(5,))
    out = {"same": source, "inside": source / "result", "parent": tmp_path,
           "symlink": tmp_path / "link"}[where]
    if where == "symlink":
        out.symlink_to(source)
    with pytest.raises(BagError, match="the input"):
        with AtomicBagWriter(out, force=True, inputs=[source]):
            pass
    with Reader(source) as r:
        assert [deserialize(raw, c.msgtype).data[0] for c, _, raw in r.messages()] == [5]
