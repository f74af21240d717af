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

"""MCAP CRCs on a real converted synthetic sequence: written, verified, damage isolated."""

import logging
import shutil
import struct
import zlib

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.records import Chunk, DataEnd, Footer
from mcap.stream_reader import StreamReader

from hppf_ros.cli import main
from hppf_ros.data.bag import topics as tp
from hppf_ros.data.bag.errors import BagError
from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.clips import load_clip
from hppf_ros.data.synth.rig import RigSpec
from hppf_ros.data.synth.writer import SynthParams, write_sequence

FOOTER_AND_MAGIC = 37  # footer record (29 bytes) + closing magic (8)


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    """A real synthetic walk (2 cameras, 30 frames) converted by ``hppf humaneva2bag``."""
    root = tmp_path_factory.mktemp("integrity")
    rig = RigSpec(n_cameras=2, width=328, height=244, focal_px=382.0)
    write_sequence(load_clip("cmu_02_01_walk"), root / "synth",
                   SynthParams(seconds=0.5, rig=rig, n_background=1), np.random.default_rng(0))
    out = root / "bag"
    assert main(["humaneva2bag", str(root / "synth"), "--subject", "S2", "--action", "Combo",
                 "--trial", "1", "--out", str(out), "--step", "1", "--no-progress"]) == 0
    return out


def _mcap(bag_dir):
    return bag_dir / f"{bag_dir.name}.mcap"


def _copy(bag_dir, dest):
    shutil.copytree(bag_dir, dest / bag_dir.name)
    return dest / bag_dir.name


def _read(bag_dir):
    with BagReader(bag_dir) as r:
        sets = list(r.frame_sets())
        return sets, r.damage, r.dropped_frame_sets, r.start_time_ns


def _chunk_indexes(path):
    with path.open("rb") as f:
        summary = make_reader(f).get_summary()
    return summary.chunk_indexes, summary.channels


def test_written_bag_has_nonzero_crcs_the_mcap_library_validates(bag):
    path = _mcap(bag)
    chunks, ends, footers = [], [], []
    for rec in StreamReader(str(path), validate_crcs=True, emit_chunks=True).records:
        {Chunk: chunks, DataEnd: ends, Footer: footers}.get(type(rec), []).append(rec)
    assert len(chunks) >= 8
    assert all(c.uncompressed_crc == zlib.crc32(c.data) != 0 for c in chunks)  # no compression
    data = path.read_bytes()
    (end,) = ends
    data_end_at = data.rindex(b"\x0f\x04\x00\x00\x00\x00\x00\x00\x00" + struct.pack(
        "<I", end.data_section_crc))
    assert end.data_section_crc == zlib.crc32(data[:data_end_at]) != 0
    (footer,) = footers
    summary_crc = zlib.crc32(data[footer.summary_start:len(data) - 12])
    assert footer.summary_crc == summary_crc != 0


def test_garbage_over_the_middle_is_one_region_and_costs_only_its_frame_sets(
        bag, tmp_path, caplog):
    clean, clean_damage, clean_dropped, start = _read(bag)
    assert clean_damage.regions == [] and clean_damage.frame_sets_skipped == 0
    assert len(clean) == 30 and clean_dropped == 0
    damaged_bag = _copy(bag, tmp_path)
    path = _mcap(damaged_bag)
    size = path.stat().st_size
    lo, hi = size // 2, size // 2 + 400_000
    with path.open("r+b") as f:
        f.seek(lo)
        f.write(np.random.default_rng(5).integers(0, 256, hi - lo, dtype=np.uint8).tobytes())
    # what the garbage hit, from the mcap library's reading of the (intact) summary
    indexes, channels = _chunk_indexes(path)
    hit = [c for c in indexes
           if c.chunk_start_offset < hi and lo < c.chunk_start_offset + c.chunk_length]
    assert 1 <= len(hit) <= 3
    caplog.set_level(logging.WARNING, logger="hppf_ros.data.bag.reader")
    got, damage, dropped, _ = _read(damaged_bag)
    assert [(r.topics, r.start_ns, r.end_ns) for r in damage.regions] == [
        (tuple(sorted({channels[cid].topic for cid in c.message_index_offsets})),
         c.message_start_time, c.message_end_time) for c in hit]
    assert all("CRC" in r.reason for r in damage.regions)
    # the frame sets with a message in a damaged chunk, from the undamaged bag's bag times
    lost = {fs.stamp_ns for fs in clean
            if any(c.message_start_time <= fs.stamp_ns <= c.message_end_time for c in hit)}
    assert lost and damage.frame_sets_skipped == len(lost) and dropped == 0
    survivors = [fs for fs in clean if fs.stamp_ns not in lost]
    assert [fs.stamp_ns for fs in got] == [fs.stamp_ns for fs in survivors]
    for want, fs in zip(survivors, got, strict=True):
        np.testing.assert_array_equal(fs.ground_truth, want.ground_truth)
        for v_want, v in zip(want.views, fs.views, strict=True):
            np.testing.assert_array_equal(v.image, v_want.image)
            assert v.camera == v_want.camera
    lines = [r.getMessage() for r in caplog.records
             if "damaged region skipped" in r.getMessage()]
    assert len(lines) == len(hit)
    assert f"{len(lost)} frame set(s) skipped for damaged regions" in caplog.text
    first = hit[0]
    assert str(path) in lines[0] and tp.image_topic("C1") in lines[0]
    assert f"{(first.message_start_time - start) * 1e-9:.3f}-" in lines[0]


def _zero_crcs(path):
    """Rewrite every CRC field as 0, as rosbags and older versions of this package wrote."""
    indexes, _ = _chunk_indexes(path)
    data = bytearray(path.read_bytes())
    for c in indexes:
        data[c.chunk_start_offset + 9 + 24:c.chunk_start_offset + 9 + 28] = bytes(4)
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - FOOTER_AND_MAGIC + 9)
    data_end_at = summary_start - 13  # DataEnd: opcode, length 4, crc; right before summary
    assert data[data_end_at] == 0x0F
    data[data_end_at + 9:data_end_at + 13] = bytes(4)
    data[len(data) - 12:len(data) - 8] = bytes(4)
    path.write_bytes(bytes(data))


def test_bag_without_crcs_reads_as_before_and_says_unverified(bag, tmp_path, caplog):
    clean, _, _, _ = _read(bag)
    old = _copy(bag, tmp_path)
    _zero_crcs(_mcap(old))
    for rec in StreamReader(str(_mcap(old)), emit_chunks=True).records:
        assert getattr(rec, "uncompressed_crc", 0) == getattr(rec, "data_section_crc", 0) == 0
    caplog.set_level(logging.INFO, logger="hppf_ros.data.bag.reader")
    got, damage, dropped, _ = _read(old)
    assert damage.regions == [] and dropped == 0
    assert [r.getMessage() for r in caplog.records].count(
        f"{_mcap(old)}: written without chunk CRCs; read unverified") == 1
    assert len(got) == len(clean)
    for want, fs in zip(clean, got, strict=True):
        for v_want, v in zip(want.views, fs.views, strict=True):
            np.testing.assert_array_equal(v.image, v_want.image)


def test_damaged_summary_falls_back_to_a_scan_or_refuses(bag, tmp_path, caplog):
    clean, _, _, _ = _read(bag)
    scanned = _copy(bag, tmp_path)
    path = _mcap(scanned)
    indexes, _ = _chunk_indexes(path)
    data = bytearray(path.read_bytes())
    (summary_start,) = struct.unpack_from("<Q", data, len(data) - FOOTER_AND_MAGIC + 9)
    data[summary_start + 40:summary_start + 60] = b"\xa5" * 20  # inside the schema records
    path.write_bytes(bytes(data))
    caplog.set_level(logging.WARNING, logger="hppf_ros.data.bag.reader")
    got, damage, _, _ = _read(scanned)
    assert "summary CRC" in caplog.text and "linear scan" in caplog.text
    assert damage.regions == [] and len(got) == len(clean)
    for want, fs in zip(clean, got, strict=True):
        assert fs.stamp_ns == want.stamp_ns
        np.testing.assert_array_equal(fs.views[1].image, want.views[1].image)
    with BagReader(scanned) as r:  # metadata from the scanned data section
        assert r.custom_json("cameras") == ["C1", "C2"]
    # the data section's record structure broken as well: one BagError naming the file
    middle = indexes[len(indexes) // 2].chunk_start_offset
    data[middle + 1:middle + 9] = struct.pack("<Q", 2**60)
    path.write_bytes(bytes(data))
    with pytest.raises(BagError, match=rf"^{path}: summary damaged .* data section is "
                                       rf"damaged at byte {middle}; cannot read the bag$"):
        BagReader(scanned)
