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

"""End-to-end observation on a rendered scene: textured background, sensor noise, a person."""


import cv2
import numpy as np
import pytest

from hppf_ros.config import ObserveConfig
from hppf_ros.frame import CameraView, FrameSet
from hppf_ros.observe import (
    ObserveError,
    Observer,
    edge_mask,
    histograms,
    observe_frame_set,
    pixel_index,
    take,
)

H, W = 490, 656
NOISE = 4.0  # grey levels, per channel


def _background(rng):
    low = cv2.resize(rng.random((12, 16, 3)), (W, H), interpolation=cv2.INTER_CUBIC)
    yy, xx = np.mgrid[0:H, 0:W]
    checker = (((xx // 24) + (yy // 24)) % 2)[..., None] * np.array([30.0, 25.0, 20.0])
    return 60.0 + 90.0 * np.clip(low, 0, 1) + checker


def _person(cx=330, cy=260):
    """Label image: 1 head, 2 torso, 3 legs (0 elsewhere)."""
    lab = np.zeros((H, W), np.uint8)
    cv2.ellipse(lab, (cx, cy - 90), (22, 28), 0, 0, 360, 1, -1)
    cv2.ellipse(lab, (cx, cy), (45, 70), 0, 0, 360, 2, -1)
    cv2.rectangle(lab, (cx - 30, cy + 60), (cx - 8, cy + 170), 3, -1)
    cv2.rectangle(lab, (cx + 8, cy + 60), (cx + 30, cy + 170), 3, -1)
    return lab


COLOURS = {1: (225, 185, 150), 2: (200, 40, 40), 3: (30, 40, 120)}


def _shot(rng, img):
    return np.clip(img + rng.normal(0, NOISE, img.shape), 0, 255).round().astype(np.uint8)


def _compose(bg, lab):
    img = bg.copy()
    for k, colour in COLOURS.items():
        img[lab == k] = colour
    return img


def _iou(mask, truth):
    mask = mask.astype(bool)
    return (mask & truth).sum() / (mask | truth).sum()


@pytest.fixture(scope="module")
def scene():
    rng = np.random.default_rng(11)
    bg = _background(rng)
    lab = _person()
    return {
        "bg": bg,
        "lab": lab,
        "background_frames": [_shot(rng, bg) for _ in range(10)],
        "frame": _shot(rng, _compose(bg, lab)),
        "rng": rng,
    }


@pytest.mark.parametrize("camera", ["C1", "C3", "cam_left"])  # risk 1e80, 1e30, 1
def test_gaussian_background_recovers_the_silhouette(scene, camera):
    obs = Observer(camera, ObserveConfig(), scene["background_frames"]).observe(scene["frame"])
    truth = scene["lab"] > 0
    assert obs.foreground_ready
    assert _iou(obs.foreground, truth) > 0.95
    # Blob removal leaves no specks: every remaining pixel touches the person.
    n, _ = cv2.connectedComponents(obs.foreground, connectivity=4)
    assert n - 1 <= 3


def test_observation_maps_are_consistent(scene):
    cfg = ObserveConfig()
    obs = Observer("C2", cfg, scene["background_frames"], shape=(H, W)).observe(scene["frame"])
    assert obs.shape == (H, W) and obs.camera == "C2"
    for arr, dtype in ((obs.foreground, np.uint8), (obs.foreground_map, np.float32),
                       (obs.edges, np.uint8), (obs.edge_map, np.float32),
                       (obs.colour, np.int16)):
        assert arr.shape == (H, W) and arr.dtype == dtype and arr.flags.c_contiguous
    assert obs.foreground_integral.shape == (H + 1, W + 1)
    assert obs.foreground_integral[-1, -1] == obs.foreground.sum()
    truth = scene["lab"] > 0
    # The smoothed map is 1 deep inside the mask, 0 far outside, in between at its border.
    kernel = np.ones((15, 15), np.uint8)
    inner = cv2.erode(obs.foreground, kernel).astype(bool)
    outer = ~cv2.dilate(obs.foreground, kernel).astype(bool)
    assert obs.foreground_map[inner].min() > 0.99 and obs.foreground_map[outer].max() < 0.01
    border = obs.foreground.astype(bool) & ~cv2.erode(obs.foreground, np.ones((3, 3))).astype(bool)
    assert 0.3 < obs.foreground_map[border].mean() < 0.9
    np.testing.assert_array_equal(obs.edge_map[obs.edges.astype(bool)], 1.0)
    # The person's outline is on an edge (or right next to one).
    contour = truth & ~cv2.erode(truth.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool)
    assert obs.edge_map[contour].mean() > 0.9
    # Colour: the torso's histogram is concentrated and unlike the background's.
    rows, cols = np.nonzero(scene["lab"] == 2)
    uv = np.stack([cols, rows], -1).astype(float)
    torso = histograms(take(obs.colour, *pixel_index(uv, obs.shape), fill=-1)[None], 128)[0]
    assert torso.max() > 0.9
    bg_hist = histograms(obs.colour[~truth][None], 128)[0]
    assert bg_hist[torso.argmax()] < 0.05


def test_adaptive_model_learns_static_background_within_warmup(scene):
    for method, threshold in (("mog2", 16.0), ("knn", 400.0)):
        cfg = ObserveConfig(adaptive_method=method, adaptive_threshold=threshold)
        observer = Observer("C1", cfg)
        rng = np.random.default_rng(12)
        for _ in range(cfg.adaptive_warmup_frames):
            obs = observer.observe(_shot(rng, scene["bg"]))
            assert not obs.foreground_ready and not obs.foreground.any()
        obs = observer.observe(_shot(rng, scene["bg"]))
        assert obs.foreground_ready and obs.foreground.mean() < 1e-4
        obs = observer.observe(_shot(rng, _compose(scene["bg"], scene["lab"])))
        assert _iou(obs.foreground, scene["lab"] > 0) > 0.95, method


def test_observe_frame_set_in_view_order(scene):
    observers = [Observer(c, ObserveConfig(), scene["background_frames"]) for c in ("C1", "C2")]
    frame_set = FrameSet(  # the observation never reads the calibration
        stamp_ns=5, views=[CameraView("C2", None, scene["frame"]),
                           CameraView("C1", None, scene["frame"])]
    )
    out = observe_frame_set(frame_set, observers)
    assert [o.camera for o in out] == ["C2", "C1"]
    by_name = {o.camera: o for o in observers}
    assert [o.camera for o in observe_frame_set(frame_set, by_name)] == ["C2", "C1"]
    with pytest.raises(ObserveError, match="no observer for camera 'C2'"):
        observe_frame_set(frame_set, observers[:1])


def test_bad_images_name_the_camera(scene):
    observer = Observer("C4", ObserveConfig(), scene["background_frames"])
    with pytest.raises(ObserveError, match=r"camera C4: image is \(480, 640\)"):
        observer.observe(np.zeros((480, 640, 3), np.uint8))
    with pytest.raises(ObserveError, match="camera C4: expected an .* uint8 RGB image"):
        observer.observe(scene["frame"].astype(np.float32))
    with pytest.raises(ObserveError, match="camera C4: expected an .* uint8 RGB image"):
        observer.observe(scene["frame"][..., 0])
    with pytest.raises(ObserveError, match="camera C4: background frames are"):
        Observer("C4", ObserveConfig(), scene["background_frames"], shape=(480, 640))
    with pytest.raises(ObserveError, match="camera C6: observe.adaptive_method"):
        Observer("C6", ObserveConfig(adaptive_method="gmm"))
    adaptive = Observer("C5", ObserveConfig())
    adaptive.observe(scene["frame"])
    with pytest.raises(ObserveError, match="camera C5: image is"):
        adaptive.observe(scene["frame"][:100])


def test_edge_maps_are_computed_on_demand_and_match_the_eager_functions(scene):
    """The edge cue is off by default, so its maps cost nothing until someone reads them."""
    cfg = ObserveConfig()
    obs = Observer("C2", cfg, scene["background_frames"], shape=(H, W)).observe(scene["frame"])
    assert obs._edge_maps is None
    np.testing.assert_array_equal(obs.edges, edge_mask(scene["frame"], cfg.edge_threshold))
    assert obs._edge_maps is not None
    assert obs.edges is obs.edges  # computed once
    assert obs.edges.sum() > 0
    np.testing.assert_array_equal(obs.edge_map[obs.edges.astype(bool)], 1.0)
