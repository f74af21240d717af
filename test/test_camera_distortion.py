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

"""rational_polynomial and equidistant projection against OpenCV's own (cv2.projectPoints,
cv2.fisheye.projectPoints) on random cameras and points; their CameraInfo round trip."""

import math

import cv2
import numpy as np
import pytest

from hppf_ros.camera import CalibrationError, Camera, camera_from_info, camera_info_fields
from hppf_ros.camera.model import project_all, rotation_vector

N_CAMERAS = 6
N_POINTS = 2000


def random_camera(rng, model, name="C1", skew=0.0):
    """A camera on a 3-5 m ring aimed into the volume, with random intrinsics and distortion."""
    a = rng.uniform(0, 2 * math.pi)
    r = rng.uniform(3.0, 5.0)
    if model == "rational_polynomial":   # k1 k2 p1 p2 k3 k4 k5 k6, as real 8-coefficient fits
        dist = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3), rng.uniform(-2e-3, 2e-3),
                         rng.uniform(-2e-3, 2e-3), rng.uniform(-0.1, 0.1), rng.uniform(-0.5, 0.5),
                         rng.uniform(-0.3, 0.3), rng.uniform(-0.1, 0.1)])
    else:                                # fisheye k1..k4
        dist = rng.uniform([-0.1, -0.05, -0.02, -0.01], [0.1, 0.05, 0.02, 0.01])
    cam = Camera.look_at(
        name, [r * math.cos(a), r * math.sin(a), rng.uniform(1.0, 2.5)],
        [rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 1.0], 1280, 960,
        fx=rng.uniform(300.0, 900.0), fy=rng.uniform(300.0, 900.0), cx=rng.uniform(600, 680),
        cy=rng.uniform(440, 520), skew=skew)
    return Camera(name=name, width=cam.width, height=cam.height, fx=cam.fx, fy=cam.fy,
                  cx=cam.cx, cy=cam.cy, skew=cam.skew, dist=dist, R=cam.R, t=cam.t,
                  distortion_model=model)


def volume_points(rng, n):
    """Points in a 2 m x 2 m x 2 m capture volume around the origin (metres)."""
    return rng.uniform([-1.0, -1.0, 0.0], [1.0, 1.0, 2.0], size=(n, 3))


def opencv_projection(cam, X):
    """OpenCV's projection of world points ``X (N, 3)`` through ``cam`` (float64)."""
    rvec, tvec = rotation_vector(cam.R), cam.t.reshape(3, 1)
    if cam.distortion_model == "equidistant":
        uv, _ = cv2.fisheye.projectPoints(X.reshape(-1, 1, 3), rvec, tvec, cam.K, cam.dist,
                                          alpha=cam.skew)
    else:
        uv, _ = cv2.projectPoints(X, rvec, tvec, cam.K, cam.dist)
    return uv.reshape(-1, 2)


@pytest.mark.parametrize("model", ["rational_polynomial", "equidistant"])
@pytest.mark.parametrize("dtype, atol_px", [(np.float64, 1e-7), (np.float32, 2e-3)])
def test_projection_agrees_with_opencv(model, dtype, atol_px):
    rng = np.random.default_rng(13)
    for i in range(N_CAMERAS):
        # cv2.projectPoints has no skew; the fisheye model takes it as alpha
        skew = rng.uniform(-1e-3, 1e-3) if model == "equidistant" else 0.0
        cam = random_camera(rng, model, skew=skew)
        X = volume_points(rng, N_POINTS)
        uv, valid = cam.project(X.astype(dtype))
        assert uv.dtype == dtype and valid.all()
        ref = opencv_projection(cam, X)
        assert np.abs(ref - [cam.cx, cam.cy]).max() > 100      # far from the centre too
        np.testing.assert_allclose(uv, ref, rtol=0, atol=atol_px, err_msg=f"camera {i}")


@pytest.mark.parametrize("model", ["rational_polynomial", "equidistant"])
@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_project_all_equals_each_camera(model, dtype):
    rng = np.random.default_rng(7)
    cams = [random_camera(rng, model, name=f"C{i}") for i in range(4)]
    X = volume_points(rng, 500).reshape(5, 100, 3).astype(dtype)
    uv, valid = project_all(cams, X)
    for c, cam in enumerate(cams):
        one_uv, one_valid = cam.project(X)
        np.testing.assert_array_equal(uv[c], one_uv)
        np.testing.assert_array_equal(valid[c], one_valid)


def test_mixed_models_project_one_by_one():
    rng = np.random.default_rng(8)
    cams = [random_camera(rng, "rational_polynomial", "C1"), random_camera(rng, "equidistant",
                                                                          "C2")]
    X = volume_points(rng, 300)
    uv, _ = project_all(cams, X)
    for c, cam in enumerate(cams):
        np.testing.assert_allclose(uv[c], opencv_projection(cam, X), rtol=0, atol=1e-7)


@pytest.mark.parametrize("model", ["rational_polynomial", "equidistant"])
def test_pixel_rays_invert_the_projection(model):
    rng = np.random.default_rng(9)
    cam = random_camera(rng, model, skew=2e-4)
    X = volume_points(rng, 1000)
    uv, _ = cam.project(X)
    rays = cam.pixel_rays(uv)
    want = X - cam.centre
    want /= np.linalg.norm(want, axis=1, keepdims=True)
    assert np.abs(rays - want).max() < 1e-9       # unit vectors: ~rad


@pytest.mark.parametrize("model", ["rational_polynomial", "equidistant"])
def test_camera_info_round_trip(model):
    rng = np.random.default_rng(10)
    cam = random_camera(rng, model, name="C3")
    fields = camera_info_fields(cam)
    assert fields["distortion_model"] == model and len(fields["d"]) == len(cam.dist)
    back = camera_from_info(fields, "C3", cam.R, cam.t)
    assert back == cam and back.distortion_model == model


def test_wrong_coefficient_count_and_unknown_model_are_refused():
    rng = np.random.default_rng(11)
    cam = random_camera(rng, "equidistant")
    with pytest.raises(CalibrationError, match=r"camera 'C1': dist must be finite of shape \(4,\)"):
        Camera(name="C1", width=640, height=480, fx=500, fy=500, cx=320, cy=240, skew=0,
               dist=np.zeros(5), R=cam.R, t=cam.t, distortion_model="equidistant")
    with pytest.raises(CalibrationError, match="distortion_model 'kannala' is not one of"):
        Camera(name="C1", width=640, height=480, fx=500, fy=500, cx=320, cy=240, skew=0,
               dist=np.zeros(4), R=cam.R, t=cam.t, distortion_model="kannala")
    with pytest.raises(CalibrationError, match="a .cal file holds plumb_bob"):
        cam.to_cal()
