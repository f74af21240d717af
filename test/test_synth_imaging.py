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

"""Realistic imaging in ``hppf synth``: each effect at its documented size; off = same bytes.

Sizes measured on the written frames of a clean and a realistic sequence made from the same
seed (same body, cameras and room), against docs/synthetic-imaging.md.
"""

import dataclasses
import hashlib
import math
import subprocess
import sys

import cv2
import numpy as np
import pytest

from hppf_ros.data.clips import load_clip
from hppf_ros.data.synth.cache import cache_key
from hppf_ros.data.synth.imaging import (
    Drift,
    Floor,
    ImagingParams,
    body_at,
    expose,
    sense,
    shadow_darkness,
    subframe_rows,
)
from hppf_ros.data.synth.render import CameraRays, render_body
from hppf_ros.data.synth.rig import RigSpec
from hppf_ros.data.synth.writer import MOCAP_RATE_HZ, SynthParams, plan_sequence, write_sequence

RIG = dataclasses.replace(RigSpec(), n_cameras=2, width=328, height=245)
BASE = SynthParams(start_s=1.0, seconds=0.25, n_background=2, rig=RIG)
IM = ImagingParams()
CLIP = "cmu_02_05_punch"
SEED = 5
#: Digest of the 2-camera 0.25 s walk (seed 3) as rendered before imaging existed.
CLEAN_DIGEST = "1df85fd91bdf06a39208ff2b09fb82863c746cbba8c4cf9a7a02cc52aa77893e"


def _digest(root):
    h = hashlib.sha256()
    for f in sorted(root.rglob("*")):
        if f.is_file():
            h.update(str(f.relative_to(root)).encode())
            # a .mat header carries its creation time; the rest is the data
            h.update(f.read_bytes()[128 if f.suffix == ".mat" else 0:])
    return h.hexdigest()


def _read(root, cam, f, background=False):
    d = f"Background/Background_1_({cam})" if background else f"Image_Data/Combo_1_({cam})"
    img = cv2.imread(str(root / "S2" / d / f"img_{f:04d}.png"))
    assert img is not None
    return img[..., ::-1].astype(float)


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    clip = load_clip(CLIP)
    out = {}
    for name, imaging in (("clean", None), ("real", IM)):
        params = dataclasses.replace(BASE, imaging=imaging)
        root = tmp_path_factory.mktemp(name)
        write_sequence(clip, root, params, np.random.default_rng(SEED))
        out[name] = root
    out["plan"] = plan_sequence(clip, dataclasses.replace(BASE, imaging=IM),
                                np.random.default_rng(SEED))
    return out


def test_off_is_byte_identical_to_the_sequence_before_imaging(tmp_path):
    rig = dataclasses.replace(RigSpec(), n_cameras=2, width=164, height=122)
    params = SynthParams(seconds=0.25, n_background=2, rig=rig)
    write_sequence(load_clip("cmu_07_01_walk"), tmp_path, params, np.random.default_rng(3))
    assert _digest(tmp_path) == CLEAN_DIGEST
    # the cache key: a new one only with imaging, and the clean one ignores imaging.py
    assert cache_key("c", 0, params) != cache_key("c", 0, dataclasses.replace(params,
                                                                              imaging=IM))


def test_cli_realistic_flag_writes_realistic_frames(tmp_path):
    args = [sys.executable, "-m", "hppf_ros.cli", "synth", "--clip", "cmu_07_01_walk",
            "--seconds", "0.05", "--cameras", "1", "--width", "164", "--height", "122"]
    for sub, extra in (("clean", []), ("real", ["--realistic"])):
        r = subprocess.run(args + ["--out", str(tmp_path / sub)] + extra,
                           capture_output=True, text=True, timeout=300)
        assert r.returncode == 0, r.stderr
    manifest = (tmp_path / "real" / "synth_S2_Combo_1.json").read_text()
    assert '"jpeg_quality": 75' in manifest
    assert "imaging" not in (tmp_path / "clean" / "synth_S2_Combo_1.json").read_text()
    a, b = _read(tmp_path / "clean", "C1", 1), _read(tmp_path / "real", "C1", 1)
    assert np.abs(a - b).mean() > 1.0


def test_shadow_darkens_the_floor_by_the_documented_fraction(pair):
    plan = pair["plan"]
    cam = plan.cameras[0]
    view = CameraRays.of(cam)
    background, depth = plan.scene.render(view)
    floor = Floor.of(view, depth)
    f = 8
    dark = shadow_darkness(floor.points, plan.body, 2 * (f - 1), IM)
    covered = np.zeros(depth.size, bool)
    for r in subframe_rows(2 * (f - 1), IM, MOCAP_RATE_HZ):
        covered |= render_body(view, body_at(plan.body, float(r)), plan.shape.palette, 0,
                               background, depth)[1].reshape(-1)
    umbra = floor.index[(dark == IM.shadow_strength) & ~covered[floor.index]]
    lit = floor.index[(dark == 0.0) & ~covered[floor.index]]
    assert umbra.size > 50
    clean = _read(pair["clean"], cam.name, f).reshape(-1, 3).sum(axis=1)
    real = _read(pair["real"], cam.name, f).reshape(-1, 3).sum(axis=1)
    # drift scales the whole frame alike: divide it out with the lit floor's ratio
    ratio = np.median(real[umbra] / clean[umbra]) / np.median(real[lit] / clean[lit])
    assert ratio == pytest.approx(1.0 - IM.shadow_strength, abs=0.04)


def test_exposure_and_white_balance_follow_the_drift_within_its_range(pair):
    plan = pair["plan"]
    for k, cam in enumerate(plan.cameras):
        rng = np.random.default_rng(SEED).spawn(4)[3].spawn(len(plan.cameras))[k]
        drift = Drift.sample(IM, rng.spawn(1)[0])
        for f in (1, 15):
            ratio = np.median(_read(pair["real"], cam.name, f).reshape(-1, 3)
                              / np.maximum(_read(pair["clean"], cam.name, f).reshape(-1, 3),
                                           1.0), axis=0)
            np.testing.assert_allclose(ratio, drift.gains((f - 1) / 60.0), atol=0.015)
    # over a minute: within +-(exposure + white balance) range, slow, and really moving
    t = np.arange(0.0, 60.0, 0.05)
    g = np.array([drift.gains(x) for x in t])
    bound = IM.exposure_range + IM.white_balance_range
    assert np.abs(g - 1.0).max() <= bound + 1e-12
    assert np.abs(g - 1.0).max() > 0.3 * bound
    rate = np.abs(np.diff(g, axis=0)).max() / 0.05
    assert rate <= 2 * math.pi * IM.drift_max_hz * bound


def test_motion_blur_is_the_mean_of_the_subframes_over_the_exposure(pair):
    plan = pair["plan"]
    # the video frame whose primitives move fastest (the punch's fist)
    ends = np.concatenate([plan.body.cap_a, plan.body.cap_b, plan.body.ell_c], axis=1)
    speed = np.linalg.norm(ends[2:] - ends[:-2], axis=2).max(axis=1)
    row = 2 * int(np.argmax(speed[1:2 * plan.n_frames - 1:2])) + 2
    rows = subframe_rows(row, IM, MOCAP_RATE_HZ)
    np.testing.assert_allclose(rows, row + np.array([-0.8, -0.4, 0.0, 0.4, 0.8]))
    view = CameraRays.of(plan.cameras[0])
    background, depth = plan.scene.render(view)
    frames = [render_body(view, body_at(plan.body, float(r)), plan.shape.palette, 0,
                          background, depth) for r in rows]
    sharp, mask = render_body(view, plan.body, plan.shape.palette, row, background, depth)
    blurred = np.mean([im for im, _ in frames], axis=0)
    coverage = np.mean([m for _, m in frames], axis=0)
    partial = (coverage > 0) & (coverage < 1)
    # and only by their image motion over the exposure (the fastest primitive end's)
    ends = []
    for r in rows[[0, -1]]:
        b = body_at(plan.body, float(r))
        ends.append(plan.cameras[0].project(np.concatenate([b.cap_a[0], b.cap_b[0],
                                                            b.ell_c[0]]))[0])
    motion_px = float(np.linalg.norm(ends[1] - ends[0], axis=1).max())
    changed = np.abs(blurred - sharp).max(axis=2) > 1e-9
    dist = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 5)
    assert dist[changed].max() <= motion_px + 2.0
    # the smeared band: present, and no wider than the motion along the silhouette's edge
    edge = mask & (cv2.distanceTransform(mask.astype(np.uint8), cv2.DIST_L2, 5) <= 1.0)
    assert motion_px > 2.0
    assert 0.2 * edge.sum() < partial.sum() <= 2 * (motion_px + 1.0) * edge.sum()


def test_sensor_noise_is_shot_plus_read_at_the_documented_sigma():
    rng = np.random.default_rng(0)
    for level in (40.0, 200.0):
        flat = np.full((200, 200, 3), level / 255.0)
        noisy = sense(flat, np.ones(3), IM, rng).astype(float)
        expected = math.sqrt(IM.read_noise ** 2 + IM.shot_noise_gain * level)
        assert noisy.mean() == pytest.approx(level, abs=0.1)
        assert noisy.std() == pytest.approx(expected, rel=0.05)
        # after the JPEG (4:2:0 chroma, quantised DCT) less of it is left, but not none
        delivered = expose(flat, np.ones(3), IM, rng).astype(float).std()
        assert 0.1 * expected < delivered < expected


def test_jpeg_leaves_block_edges(pair):
    def blockiness(img):
        g = np.abs(np.diff(img.mean(axis=2), axis=1))
        at = g[:, 7::8].mean()
        inside = np.delete(g, np.s_[7::8], axis=1).mean()
        return at / inside

    clean = _read(pair["clean"], "C1", 1, background=True)
    real = _read(pair["real"], "C1", 1, background=True)
    assert blockiness(clean) == pytest.approx(1.0, abs=0.05)
    assert blockiness(real) > 1.08
