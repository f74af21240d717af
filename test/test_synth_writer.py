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

"""Synthetic HumanEva-II sequences on disk: layout, determinism, images, ground truth."""

import dataclasses
import hashlib
import json

import cv2
import numpy as np
import pytest
import scipy.io

from hppf_ros.cli import main
from hppf_ros.data.clips import load_clip
from hppf_ros.data.humaneva import HumanEvaSequence
from hppf_ros.data.synth.cache import cached_sequence
from hppf_ros.data.synth.render import CameraRays, render_body
from hppf_ros.data.synth.rig import RigError, RigSpec
from hppf_ros.data.synth.writer import SynthError, SynthParams, plan_sequence, write_sequence
from hppf_ros.joints import JOINT_INDEX

CLIP = "cmu_07_01_walk"
SMALL = SynthParams(seconds=0.2, n_background=3,
                    rig=RigSpec(n_cameras=2, width=164, height=123))
FULL = SynthParams(seconds=0.1, start_s=1.0, n_background=3)


def _read_rgb(path):
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert img is not None, path
    return img[..., ::-1]


def _digest(root):
    """Hash of every file; a .mat by its variables (savemat stamps the time in the header)."""
    out = {}
    for p in sorted(root.rglob("*")):
        if p.suffix == ".mat":
            m = scipy.io.loadmat(p)
            labels = [str(c[0]) for c in m["ParameterGroup"][0, 0]["Parameter"][0, 0]["data"][0]]
            data = m["Markers"].tobytes() + "|".join(labels).encode()
        elif p.is_file():
            data = p.read_bytes()
        else:
            continue
        out[str(p.relative_to(root))] = hashlib.sha256(data).hexdigest()
    return out


@pytest.fixture(scope="module")
def clip():
    return load_clip(CLIP)


@pytest.fixture(scope="module")
def small(clip, tmp_path_factory):
    root = tmp_path_factory.mktemp("small")
    result = write_sequence(clip, root, SMALL, np.random.default_rng(5))
    return root, result


@pytest.fixture(scope="module")
def full(clip, tmp_path_factory):
    root = tmp_path_factory.mktemp("full")
    result = write_sequence(clip, root, FULL, np.random.default_rng(1))
    return root, result


def test_full_size_tree_has_the_real_humaneva_ii_layout(full):
    root, result = full
    s2 = root / "S2"
    assert result.n_frames == 6
    cams = [f"C{k}" for k in range(1, 5)]
    for c in cams:
        assert (s2 / "Calibration_Data" / f"{c}.cal").read_text().count("\n") == 22
        ofs = (s2 / "Sync_Data" / f"Combo_1_({c}).ofs").read_text()
        assert ofs == "1.000000 \n1.000000 \n2.000000 \n"
        names = sorted(p.name for p in (s2 / "Image_Data" / f"Combo_1_({c})").iterdir())
        assert names == [f"img_{i:04d}.png" for i in range(1, 7)]
        bg = sorted(p.name for p in (s2 / "Background" / f"Background_1_({c})").iterdir())
        assert bg == [f"img_{i:04d}.png" for i in range(1, 4)]
        img = _read_rgb(s2 / "Image_Data" / f"Combo_1_({c})" / "img_0001.png")
        assert img.shape == (490, 656, 3) and img.dtype == np.uint8
    mocap = s2 / "Mocap_Data"
    assert sorted(p.name for p in mocap.iterdir()) == [
        "Combo_1.c3d", "Combo_1.mat", "S2.mp", "Static.c3d", "Static.mat"]
    assert (mocap / "Combo_1.c3d").stat().st_size == 0
    m = scipy.io.loadmat(mocap / "Combo_1.mat")
    assert m["Markers"].shape[0] == 2 * 6 + 2 and m["Markers"].shape[2] == 3
    assert scipy.io.loadmat(mocap / "Static.mat")["Markers"].shape[0] == 5
    mp = (mocap / "S2.mp").read_text()
    assert "$LShoulderOffset = 0\n" in mp and "$RShoulderOffset = 0\n" in mp
    info = json.loads((root / "synth_S2_Combo_1.json").read_text())
    assert info["clip"] == CLIP and info["first_clip_sample"] == 120
    assert not [p for p in root.iterdir() if p.name.startswith(".")]


def test_reader_ground_truth_equals_targets_and_clip_joints(full, clip):
    root, result = full
    seq = HumanEvaSequence(root, "S2", "Combo", 1)
    assert seq.frame_ids[:6] == list(range(1, 7))
    keep = np.arange(15) != JOINT_INDEX["head"]
    for f in range(1, 7):
        gt = seq.joints15(f)
        assert gt is not None, f
        np.testing.assert_allclose(gt, result.targets_m[f - 1], atol=1e-5, rtol=0)
        # 120 Hz -> 60 Hz: frame F is clip sample round(1.0 s * 120) + 2 (F - 1)
        expect = clip.joints15[120 + 2 * (f - 1)] + result.offset_m
        np.testing.assert_allclose(gt[keep], expect[keep], atol=1e-5, rtol=0)
    # the reader's cameras (from the .cal files) are the ones the images were rendered with
    for cam in result.cameras:
        assert seq.cameras[cam.name] == cam
    fs = seq.frame_set(3)
    assert [v.image.shape for v in fs.views] == [(490, 656, 3)] * 4


def test_every_joint_is_inside_every_image(full):
    root, result = full
    for cam in result.cameras:
        uv, valid = cam.project(result.targets_m.reshape(-1, 3))
        assert valid.all()
        assert (uv >= 7).all() and (uv[:, 0] <= 648).all() and (uv[:, 1] <= 482).all()
    # the path is centred: the pelvis track's horizontal mid-range is the origin
    pelvis = result.targets_m[:, 0, :2]
    np.testing.assert_allclose(pelvis.min(0) + pelvis.max(0), 0.0, atol=1e-9)


def test_same_seed_same_bytes_other_seed_other_person(small, clip, tmp_path):
    root, _ = small
    again = write_sequence(clip, tmp_path / "again", SMALL, np.random.default_rng(5))
    assert _digest(root) == _digest(again.root)
    other = write_sequence(clip, tmp_path / "other", SMALL, np.random.default_rng(6))
    a, b = _digest(root), _digest(other.root)
    assert a.keys() == b.keys()
    assert a["S2/Image_Data/Combo_1_(C1)/img_0001.png"] != \
        b["S2/Image_Data/Combo_1_(C1)/img_0001.png"]
    assert a["S2/Mocap_Data/Static.mat"] != b["S2/Mocap_Data/Static.mat"]  # other body


def test_background_frames_are_the_empty_room_plus_noise(small, clip):
    root, result = small
    plan = plan_sequence(clip, SMALL, np.random.default_rng(5))
    for cam in plan.cameras:
        clean, _ = plan.scene.render(CameraRays.of(cam))
        frames = [_read_rgb(p).astype(float) for p in
                  sorted((root / "S2" / "Background" / f"Background_1_({cam.name})").iterdir())]
        diff = np.stack(frames) - clean * 255.0
        assert abs(diff.mean()) < 0.1
        assert 1.8 < diff.std() < 2.3          # sigma 2 levels, plus 8-bit rounding
        # the noise is independent between frames
        assert np.corrcoef(diff[0].ravel(), diff[1].ravel())[0, 1] < 0.05


def test_body_pixels_differ_from_background_at_the_projected_joints(small, clip):
    root, result = small
    plan = plan_sequence(clip, SMALL, np.random.default_rng(5))
    keep = np.arange(15) != JOINT_INDEX["head"]   # the GT head top is above the body
    for cam in plan.cameras:
        view = CameraRays.of(cam)
        bg, depth = plan.scene.render(view)
        for f in range(plan.n_frames):
            clean, mask = render_body(view, plan.body, plan.shape.palette, 2 * f, bg, depth)
            png = _read_rgb(root / "S2" / "Image_Data" / f"Combo_1_({cam.name})"
                            / f"img_{f + 1:04d}.png").astype(float)
            assert np.abs(png - clean * 255).max() <= 12    # only sensor noise (6 sigma)
            uv, _ = cam.project(plan.targets_m[f, keep])
            px = np.rint(uv).astype(int)
            assert mask[px[:, 1], px[:, 0]].all()
            assert 0.01 < mask.mean() < 0.5
            change = np.abs(png - bg * 255).sum(axis=2)
            assert change[mask].mean() > 40 and change[~mask].mean() < 8


def test_rig_grows_to_fit_or_fails_clearly(clip):
    short = plan_sequence(clip, SMALL, np.random.default_rng(5)).radius_m
    whole = dataclasses.replace(SMALL, seconds=None)
    # the whole 4 m walk needs a wider circle than 0.2 s of it
    assert plan_sequence(clip, whole, np.random.default_rng(5)).radius_m >= short + 1.0
    tight = dataclasses.replace(whole, rig=dataclasses.replace(SMALL.rig, max_radius_m=short))
    with pytest.raises(RigError, match=f"no camera radius in 4.0..{short} m"):
        plan_sequence(clip, tight, np.random.default_rng(5))


def test_bad_ranges_and_existing_output_are_refused(clip, small):
    with pytest.raises(SynthError, match="--seconds 9.0 gives 540 video frames"):
        plan_sequence(clip, dataclasses.replace(SMALL, seconds=9.0), np.random.default_rng(0))
    with pytest.raises(SynthError, match="--start 5.0 s outside"):
        plan_sequence(clip, dataclasses.replace(SMALL, start_s=5.0), np.random.default_rng(0))
    root, _ = small
    with pytest.raises(SynthError, match="already exists"):
        write_sequence(clip, root, SMALL, np.random.default_rng(5))


def test_command_line(tmp_path, capsys):
    args = ["synth", "--clip", CLIP, "--out", str(tmp_path), "--seconds", "0.05",
            "--cameras", "1", "--width", "82", "--height", "62", "--seed", "3"]
    assert main(args) == 0
    assert "wrote" in capsys.readouterr().out
    assert len(list((tmp_path / "S2" / "Image_Data" / "Combo_1_(C1)").iterdir())) == 3
    assert main(args) == 2
    assert "exists already" in capsys.readouterr().err
    assert main(args + ["--force"]) == 0
    assert main(["synth", "--clip", "no_such_clip", "--out", str(tmp_path / "new")]) == 2
    assert "no_such_clip" in capsys.readouterr().err


def test_cache_renders_once_and_keys_on_parameters(tmp_path):
    tiny = dataclasses.replace(SMALL, seconds=0.05, n_background=1,
                               rig=RigSpec(n_cameras=1, width=82, height=62))
    first = cached_sequence(CLIP, tiny, 0, tmp_path)
    stamp = (first / "S2" / "Mocap_Data" / "Combo_1.mat").stat().st_mtime_ns
    assert cached_sequence(CLIP, tiny, 0, tmp_path) == first
    assert (first / "S2" / "Mocap_Data" / "Combo_1.mat").stat().st_mtime_ns == stamp
    other = cached_sequence(CLIP, tiny, 1, tmp_path)
    assert other != first
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([first.name, other.name])
