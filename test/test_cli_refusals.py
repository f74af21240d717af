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

"""``hppf`` refusals through the installed console script: one line, exit 2, no traceback.

Every case runs the real ``.venv/bin/hppf`` in a subprocess with a clean environment, on
a small synthetic sequence rendered once (``hppf synth``, two 160x120 cameras, 2 s).
"""

import dataclasses
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest
import yaml
from rosbags.rosbag2 import Reader

from hppf_ros.data.bag.codec import deserialize
from hppf_ros.data.bag.writer import AtomicBagWriter

HPPF = str(Path(sys.executable).parent / "hppf")
SEQ = ["--subject", "S2", "--action", "Combo", "--trial", "1", "--no-progress"]


def _env(home: Path) -> dict[str, str]:
    return {"PATH": os.environ["PATH"], "HOME": str(home), "LANG": "C.UTF-8"}


def hppf(home: Path, *args: str, timeout: float = 120) -> subprocess.CompletedProcess:
    return subprocess.run([HPPF, *map(str, args)], env=_env(home), cwd=home,
                          capture_output=True, text=True, timeout=timeout, check=False)


def assert_refused(proc: subprocess.CompletedProcess, command: str, *names: str) -> str:
    """Exit 2, no traceback, and exactly one ``hppf <command>:`` line naming ``names``."""
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.splitlines() if ln.startswith(f"hppf {command}:")]
    assert len(lines) == 1, proc.stderr
    for name in names:
        assert str(name) in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def home(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("home")


@pytest.fixture(scope="module")
def root(home) -> Path:
    out = home / "data"
    out.mkdir()
    proc = hppf(home, "synth", "--clip", "07_01", "--out", out, "--seconds", "2",
                "--cameras", "2", "--width", "160", "--height", "120")
    assert proc.returncode == 0, proc.stderr
    return out


@pytest.fixture(scope="module")
def bag(home, root) -> Path:
    out = home / "walk_bag"
    proc = hppf(home, "humaneva2bag", root, *SEQ, "--out", out, "--frames", "1:6")
    assert proc.returncode == 0, proc.stderr
    return out


def test_json_in_a_missing_directory_is_refused_before_the_fit(home):
    proc = hppf(home, "fit-mocap", "--clip", "07_01", "--json", "no/such/dir/x.json")
    assert_refused(proc, "fit-mocap", "no/such/dir/x.json", "does not exist")
    assert "mean" not in proc.stdout  # refused before the fit: no error table


def test_force_does_not_replace_a_file_we_did_not_write(home, tmp_path):
    mine = tmp_path / "notes.json"
    mine.write_text('{"my": "data"}\n')
    proc = hppf(home, "fit-mocap", "--clip", "07_01", "--json", mine, "--force")
    assert_refused(proc, "fit-mocap", mine, "did not write")
    assert mine.read_text() == '{"my": "data"}\n'
    ours = tmp_path / "fit.json"
    assert hppf(home, "fit-mocap", "--clip", "07_01", "--json", ours).returncode == 0
    assert_refused(hppf(home, "fit-mocap", "--clip", "07_01", "--json", ours), "fit-mocap",
                   ours, "--force")
    assert hppf(home, "fit-mocap", "--clip", "07_01", "--json", ours, "--force").returncode == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fit.json", "notes.json"]


def test_debug_shows_the_traceback(home):
    proc = hppf(home, "--debug", "fit-mocap", "--clip", "no_such_clip")
    assert proc.returncode == 2
    assert "Traceback" in proc.stderr and "ClipError" in proc.stderr
    assert proc.stderr.rstrip().splitlines()[-1].startswith("hppf fit-mocap: no_such_clip")
    assert_refused(hppf(home, "fit-mocap", "--clip", "no_such_clip"), "fit-mocap",
                   "no_such_clip")


def test_force_onto_a_foreign_directory_keeps_its_files(home, root, tmp_path):
    photos = tmp_path / "photos"
    photos.mkdir()
    (photos / "a.jpg").write_bytes(b"\xff\xd8 one")
    (photos / "b.txt").write_text("two")
    proc = hppf(home, "humaneva2bag", root, *SEQ, "--out", photos, "--force")
    assert_refused(proc, "humaneva2bag", photos, "did not write")
    assert sorted(p.name for p in photos.iterdir()) == ["a.jpg", "b.txt"]
    assert (photos / "a.jpg").read_bytes() == b"\xff\xd8 one"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["photos"]


@pytest.mark.parametrize("where", ["input", "inside"])
def test_out_equal_to_or_inside_the_input_is_refused(home, root, where):
    before = sorted(str(p) for p in root.rglob("*"))
    out = root if where == "input" else root / "S2" / "bag"
    proc = hppf(home, "humaneva2bag", root, *SEQ, "--out", out, "--force")
    line = assert_refused(proc, "humaneva2bag", out, "the input")
    assert "frame sets" not in proc.stderr.replace(line, "")  # nothing was converted
    assert sorted(str(p) for p in root.rglob("*")) == before


def test_empty_mocap_mat_names_the_file(home, root, tmp_path):
    copy = tmp_path / "data"
    subprocess.run(["cp", "-r", str(root), str(copy)], check=True)
    mat = copy / "S2" / "Mocap_Data" / "Combo_1.mat"
    mat.write_bytes(b"")
    proc = hppf(home, "humaneva2bag", copy, *SEQ, "--out", tmp_path / "bag")
    assert_refused(proc, "humaneva2bag", mat, "empty")
    mat.write_bytes((root / "S2" / "Mocap_Data" / "Combo_1.mat").read_bytes()[:200])
    proc = hppf(home, "humaneva2bag", copy, *SEQ, "--out", tmp_path / "bag")
    assert_refused(proc, "humaneva2bag", mat, "truncated")
    assert not (tmp_path / "bag").exists()


def _copy_with_small_background(src: Path, dst: Path, camera: str) -> None:
    """``src`` rewritten with the ``camera`` background frames at half size (OpenCV)."""
    with Reader(src) as r, AtomicBagWriter(dst) as w:
        conns = {c.id: w.add_connection(c.topic, c.msgtype, c.ext.offered_qos_profiles)
                 for c in r.connections}
        meta = yaml.safe_load((src / "metadata.yaml").read_text())
        for key, value in meta["rosbag2_bagfile_information"]["custom_data"].items():
            if key != "written_by":
                w.set_custom_data(key, value)
        for c, t, raw in r.messages():
            msg = deserialize(raw, c.msgtype)
            if c.topic == f"/{camera}/background":
                img = msg.data.reshape(msg.height, msg.width, 3)
                small = cv2.resize(img, (msg.width // 2, msg.height // 2))
                msg = dataclasses.replace(msg, height=small.shape[0], width=small.shape[1],
                                          step=small.shape[1] * 3, data=small.ravel())
            w.write(conns[c.id], t, msg)


def test_background_of_another_size_is_refused_naming_the_camera(home, bag, tmp_path):
    bad = tmp_path / "bad_bag"
    _copy_with_small_background(bag, bad, "C1")
    proc = hppf(home, "track", bad, "--particles", "20", "--frames", "2", "--quiet")
    assert_refused(proc, "track", "C1", "(60, 80)", "(120, 160)")


def test_sigterm_leaves_no_partial_and_no_output(home, root, tmp_path):
    out = tmp_path / "bag"
    proc = subprocess.Popen([HPPF, "humaneva2bag", str(root), *SEQ, "--out", str(out),
                             "--step", "1"], env=_env(home), cwd=home,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        while proc.poll() is None and not any(tmp_path.iterdir()):
            time.sleep(0.005)
        assert [p.name for p in tmp_path.iterdir()][0].startswith(".bag.partial-")
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 143, err
    assert "Traceback" not in err
    assert err.rstrip().splitlines()[-1] == "hppf humaneva2bag: interrupted (SIGTERM)"
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("config, flags, names", [
    ({"filter": {"survival": 0.0}}, [], ["filter.survival", "(0, 1]"]),
    ({"particels": 500}, [], ["particels", "did you mean 'particles'"]),
    ({"filter": {"lost_frame": 3}}, [], ["filter.lost_frame", "filter.lost_frames"]),
    ({"other_node": {"ros__parameters": {"particles": 50}}}, [], ["other_node", "hppf_tracker"]),
    (None, ["--particles", "100000000"], ["particles", "100000"]),
    (None, ["--frames", "-1"], ["--frames", "-1"]),
    (None, ["--body-id", "9lives"], ["body_id", "9lives"]),
    (None, ["--json", "no/such/dir/x.json"], ["--json", "no/such"]),
])
def test_track_refuses_bad_configuration_and_flags_before_tracking(home, bag, tmp_path, config,
                                                                   flags, names):
    args = ["track", bag, "--quiet", *flags]
    if config is not None:
        path = tmp_path / "tracker.yaml"
        path.write_text(yaml.safe_dump(config))
        args += ["--config", path]
    proc = hppf(home, *args)
    assert_refused(proc, "track", *names)
    assert "frame sets, mean 3D error" not in proc.stdout    # refused before tracking


def test_track_never_writes_over_its_input_bag(home, bag):
    before = sorted((p.name, p.stat().st_size) for p in bag.iterdir())
    proc = hppf(home, "track", bag, "--out", bag, "--force", "--quiet")
    assert_refused(proc, "track", "--out", "input")
    assert sorted((p.name, p.stat().st_size) for p in bag.iterdir()) == before
