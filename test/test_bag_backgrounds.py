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

"""Background frames travel in the bag: ``hppf humaneva2bag`` -> ``/<cam>/background`` -> reader.

The tree is the fabricated HumanEva-II tree of ``test_bag_humaneva2bag`` plus two
background recordings per camera (PNG directories ``Background_<n>_(<cam>)``), so the
converter reads real files; frames must come back bit-identical, in recording order, with
the recorded QoS that lets a replay latch all of them.
"""

from pathlib import Path

import cv2
import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from test_bag_humaneva2bag import CAMS, H, W, _convert, _make_tree

from hppf_ros.data.bag import topics as tp
from hppf_ros.data.bag.codec import deserialize
from hppf_ros.data.bag.errors import BagError
from hppf_ros.data.bag.reader import BagReader
from hppf_ros.data.humaneva.sequence import HumanEvaSequence

#: Frames per recording; two recordings per camera, 7 frames in all.
RECORDINGS = (4, 3)


def _add_backgrounds(root: Path, rng: np.random.Generator) -> dict[str, list[np.ndarray]]:
    frames: dict[str, list[np.ndarray]] = {}
    for cam in CAMS:
        for n, count in enumerate(RECORDINGS, start=1):
            d = root / "S2" / "Background" / f"Background_{n}_({cam})"
            d.mkdir(parents=True)
            for k in range(1, count + 1):
                rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
                assert cv2.imwrite(str(d / f"img_{k:04d}.png"), rgb[:, :, ::-1])
                frames.setdefault(cam, []).append(rgb)
    return frames


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    root = tmp_path_factory.mktemp("humaneva_bg")
    rng = np.random.default_rng(11)
    _make_tree(root, rng)
    return root, _add_backgrounds(root, rng)


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_all_background_frames_round_trip_bit_identical(tree, tmp_path, storage):
    root, frames = tree
    bag = tmp_path / "bag"
    assert _convert(root, bag, "--storage", storage, "--background-frames", "all") == 0
    with BagReader(bag) as r:
        got = r.backgrounds()
        custom = r.custom_json("background_frames")
        sets = list(r.frame_sets())
        topics = r.topics
    assert list(got) == list(CAMS) and custom == {c: 7 for c in CAMS}
    for cam in CAMS:
        assert len(got[cam]) == 7
        for mine, want in zip(got[cam], frames[cam], strict=True):
            assert mine.dtype == np.uint8
            np.testing.assert_array_equal(mine, want)
        assert topics[tp.background_topic(cam)] == (tp.IMAGE_TYPE, 7)
    # The same frames the HumanEva reader gives (what ``hppf track --background`` uses).
    seq = HumanEvaSequence(root, "S2", "Combo", 1)
    for cam in CAMS:
        for mine, direct in zip(got[cam], seq.background(cam), strict=True):
            np.testing.assert_array_equal(mine, direct)
    assert [fs.frame for fs in sets] == [1, 4, 7]  # backgrounds are not frame sets

    with Reader(bag) as raw:
        qos = {c.topic: c.ext.offered_qos_profiles for c in raw.connections}
        first_set = tp.frame_stamp_ns(1)
        for conn, t, data in raw.messages():
            if conn.topic.endswith("/background"):
                msg = deserialize(data, conn.msgtype)
                stamp = msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
                assert stamp == t == first_set - 1_000_000
                assert msg.header.frame_id == f"{conn.topic.split('/')[1]}_optical_frame"
                assert (msg.encoding, msg.width, msg.height) == ("rgb8", W, H)
        assert raw.start_time == first_set - 1_000_000  # before the first frame set
    for cam in CAMS:
        (profile,) = qos[tp.background_topic(cam)]
        assert (profile.reliability.name, profile.durability.name, profile.history.name,
                profile.depth) == ("RELIABLE", "TRANSIENT_LOCAL", "KEEP_LAST", 7)


def test_background_frame_limit_default_and_zero(tree, tmp_path):
    root, frames = tree
    for extra, n in ((("--background-frames", "5"), 5), ((), 7),
                     (("--background-frames", "0"), 0)):
        bag = tmp_path / f"bag_{n}"
        assert _convert(root, bag, *extra) == 0
        with BagReader(bag) as r:
            got = r.backgrounds()
            recorded = r.custom_json("background_frames")
            topics = [t for t in r.topics if t.endswith("/background")]
        with Reader(bag) as raw:
            depths = {c.topic: c.ext.offered_qos_profiles[0].depth for c in raw.connections}
        want = {c: n for c in CAMS} if n else {}   # default 10 > the 7 recorded: all 7
        assert recorded == want and {c: len(v) for c, v in got.items()} == want
        assert sorted(topics) == sorted(tp.background_topic(c) for c in want)
        for cam, v in got.items():
            np.testing.assert_array_equal(np.stack(v), np.stack(frames[cam][:n]))
            assert depths[tp.background_topic(cam)] == n


def test_bad_background_frame_count_is_refused(tree, tmp_path, capsys):
    root, _ = tree
    with pytest.raises(SystemExit):
        _convert(root, tmp_path / "bag", "--background-frames", "-1")
    assert "--background-frames" in capsys.readouterr().err
    assert not (tmp_path / "bag").exists()


def test_background_of_the_wrong_size_writes_no_bag(tmp_path, capsys):
    root = tmp_path / "tree"
    rng = np.random.default_rng(5)
    _make_tree(root, rng)
    _add_backgrounds(root, rng)
    small = root / "S2" / "Background" / "Background_1_(C2)" / "img_0002.png"
    assert cv2.imwrite(str(small), np.zeros((H - 2, W, 3), np.uint8))
    out = tmp_path / "bag"
    assert _convert(root, out) == 2   # a user error: one line, exit 2 (was a ValueError traceback)
    err = capsys.readouterr().err
    assert "camera C2: background frame 1" in err and f"({H}, {W}, 3)" in err
    assert not out.exists()


def test_reader_names_a_bad_background_message(tree, tmp_path):
    """A foreign bag whose background frames change size: BagError naming topic and frame."""
    from hppf_ros.data.bag.codec import build
    from hppf_ros.data.bag.writer import AtomicBagWriter
    from hppf_ros.data.messages import image_fields

    bag = tmp_path / "foreign"
    with AtomicBagWriter(bag) as w:
        conn = w.add_connection("/C1/background", tp.IMAGE_TYPE, tp.background_qos(2))
        for h in (H, H + 1):
            w.write(conn, 5, build(tp.IMAGE_TYPE, image_fields(
                np.zeros((h, W, 3), np.uint8), 5, "C1_optical_frame")))
    with BagReader(bag) as r, pytest.raises(BagError, match=r"/C1/background .* frame 1"):
        r.backgrounds()
