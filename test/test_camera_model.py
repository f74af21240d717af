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

"""Camera projection against OpenCV and an independent per-point model (humaneva.md 7.6 #2, #3)."""

import math

import cv2
import numpy as np
import pytest

from hppf_ros.camera import CalibrationError, Camera
from hppf_ros.camera.model import rotation_vector

DIST = np.array([-0.25, 0.12, 0.001, -0.0005, 0.02])


def ring_camera(azimuth_deg, skew=0.0, dist=DIST, name="C1"):
    """A HumanEva-II-like camera 4 m from the origin at 1.5 m height, aimed at (0, 0, 1)."""
    a = math.radians(azimuth_deg)
    return Camera.look_at(
        name, [4.0 * math.cos(a), 4.0 * math.sin(a), 1.5], [0.0, 0.0, 1.0], 656, 490,
        fx=765.0, fy=764.0, cx=327.5, cy=244.5, skew=skew, dist=dist,
    )


def volume_points(rng, n):
    """Points in a 2 m x 2 m x 2 m capture volume around the origin (metres)."""
    return rng.uniform([-1.0, -1.0, 0.0], [1.0, 1.0, 2.0], size=(n, 3))


def per_point_projection(cam, X):
    """humaneva.md 2.2 steps 2-7 written out per point, in plain Python floats."""
    k1, k2, p1, p2, k3 = (float(k) for k in cam.dist)
    out = []
    for p in X:
        xc = [sum(cam.R[i, j] * p[j] for j in range(3)) + cam.t[i] for i in range(3)]
        a, b = xc[0] / xc[2], xc[1] / xc[2]
        r2 = a * a + b * b
        radial = 1 + k1 * r2 + k2 * r2**2 + k3 * r2**3
        dx = 2 * p1 * a * b + p2 * (r2 + 2 * a * a)
        dy = p1 * (r2 + 2 * b * b) + 2 * p2 * a * b
        xd, yd = a * radial + dx, b * radial + dy
        out.append([cam.fx * (xd + cam.skew * yd) + cam.cx, cam.fy * yd + cam.cy])
    return np.array(out)


@pytest.mark.parametrize("azimuth", [45.0, 135.0, 225.0, 315.0])
def test_agrees_with_opencv_projectpoints(azimuth):
    rng = np.random.default_rng(int(azimuth))
    cam = ring_camera(azimuth, dist=DIST * rng.uniform(0.5, 1.5, 5))
    X = volume_points(rng, 5000)
    uv, valid = cam.project(X)
    assert valid.all()
    ref, _ = cv2.projectPoints(X, rotation_vector(cam.R), cam.t, cam.K, cam.dist)
    np.testing.assert_allclose(uv, ref.reshape(-1, 2), rtol=0, atol=1e-9)


def test_skew_against_a_per_point_implementation():
    rng = np.random.default_rng(11)
    cam = ring_camera(100.0, skew=0.0123)
    X = volume_points(rng, 300)
    uv, _ = cam.project(X)
    ref = per_point_projection(cam, X)
    np.testing.assert_allclose(uv, ref, rtol=0, atol=1e-9)
    # and the skew really moves u by skew * fx * yd (OpenCV, which ignores it, does not)
    no_skew, _ = ring_camera(100.0).project(X)
    assert np.max(np.abs(uv[:, 0] - no_skew[:, 0])) > 0.5
    np.testing.assert_array_equal(uv[:, 1], no_skew[:, 1])
    np.testing.assert_allclose(cam.K, [[765.0, 0.0123 * 765.0, 327.5], [0, 764.0, 244.5],
                                       [0, 0, 1]], rtol=0, atol=0)


def test_look_at_geometry():
    cam = ring_camera(30.0, dist=None)
    np.testing.assert_allclose(cam.centre, [4 * math.cos(math.pi / 6), 2.0, 1.5], atol=1e-15)
    uv, _ = cam.project(np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.5]]))
    np.testing.assert_allclose(uv[0], [327.5, 244.5], atol=1e-12)  # target on the axis
    assert uv[1, 1] < uv[0, 1] - 50  # world up is image up (0.5 m at 4 m: ~95 px)
    # x_c is horizontal (no roll) and points to the camera's right
    assert abs(cam.R[0, 2]) < 1e-15
    right = cam.project(np.array([[0.0, 0.0, 1.0]]) + 0.1 * cam.R[0])[0][0]
    assert right[0] > 327.5 + 10
    np.testing.assert_allclose(np.linalg.det(cam.R), 1.0, atol=1e-15)
    with pytest.raises(CalibrationError, match="vertical"):
        Camera.look_at("top", [0, 0, 5], [0, 0, 0], 656, 490, 765, 764, 327.5, 244.5)
    with pytest.raises(CalibrationError, match="equals the centre"):
        Camera.look_at("nil", [1, 0, 0], [1, 0, 0], 656, 490, 765, 764, 327.5, 244.5)


def test_batched_shapes_and_points_behind():
    rng = np.random.default_rng(5)
    cam = ring_camera(200.0)
    X = volume_points(rng, 60).reshape(3, 4, 5, 3)
    uv, valid = cam.project(X)
    assert uv.shape == (3, 4, 5, 2) and valid.shape == (3, 4, 5)
    flat, _ = cam.project(X.reshape(-1, 3))
    np.testing.assert_array_equal(uv.reshape(-1, 2), flat)
    single, ok = cam.project(X[1, 2, 3])
    assert single.shape == (2,) and ok.shape == () and bool(ok)
    np.testing.assert_array_equal(single, uv[1, 2, 3])
    # behind the camera, on its plane, NaN: invalid and NaN pixels
    c = cam.centre
    bad = np.stack([c - (X[0, 0, 0] - c), c, c + 1e-9 * cam.R[2], np.full(3, np.nan)])
    uvb, vb = cam.project(np.concatenate([bad, X[0, 0]]))
    np.testing.assert_array_equal(vb, [False] * 4 + [True] * 5)
    assert np.isnan(uvb[:4]).all() and np.isfinite(uvb[4:]).all()
    with pytest.raises(ValueError, match=r"expected an array of shape \(\.\.\., 3\)"):
        cam.project(np.zeros((4, 2)))


def test_undistortion_inverts_distortion_near_the_centre():
    rng = np.random.default_rng(9)
    cam = ring_camera(60.0, skew=0.004)
    uv = np.array([cam.cx, cam.cy]) + rng.uniform(-150, 150, size=(2000, 2))
    xy = cam.undistort_pixels(uv)
    # camera-frame points on those normalised coordinates, back to the world and re-projected
    depth = rng.uniform(2.0, 6.0, size=(2000, 1))
    xc = np.concatenate([xy, np.ones((2000, 1))], axis=1) * depth
    X = (xc - cam.t) @ cam.R
    np.testing.assert_allclose(cam.world_to_camera(X), xc, rtol=0, atol=1e-12)
    again, valid = cam.project(X)
    assert valid.all()
    np.testing.assert_allclose(again, uv, rtol=0, atol=1e-6)
    # the inverse is not the identity: the distortion is really there
    assert np.max(np.abs(xy - (uv - [cam.cx, cam.cy]) / [cam.fx, cam.fy])) > 1e-3


def test_pixel_rays_hit_the_projected_points():
    rng = np.random.default_rng(13)
    cam = ring_camera(290.0)
    X = volume_points(rng, 1000)
    uv, _ = cam.project(X)
    near = np.linalg.norm(uv - [cam.cx, cam.cy], axis=1) < 200
    rays = cam.pixel_rays(uv[near])
    np.testing.assert_allclose(np.linalg.norm(rays, axis=1), 1.0, atol=1e-14)
    to_point = X[near] - cam.centre
    dist = np.linalg.norm(to_point, axis=1)
    # the ray through a point's pixel passes through the point (within 1e-6 px ~ 1e-8 m at 5 m)
    np.testing.assert_allclose(rays * dist[:, None], to_point, rtol=0, atol=1e-7)
    back, _ = cam.project(cam.centre + rays * 3.0)
    np.testing.assert_allclose(back, uv[near], rtol=0, atol=1e-6)


def test_float32_in_float32_out():
    rng = np.random.default_rng(17)
    cam = ring_camera(10.0, skew=0.002)
    X = volume_points(rng, 20000)
    uv64, v64 = cam.project(X)
    uv32, v32 = cam.project(X.astype(np.float32))
    assert uv32.dtype == np.float32 and v32.dtype == bool
    np.testing.assert_array_equal(v32, v64)
    assert np.max(np.abs(uv32 - uv64)) < 1e-3
    assert cam.world_to_camera(X.astype(np.float32)).dtype == np.float32
    und = cam.undistort_pixels(uv32)
    assert und.dtype == np.float32
    np.testing.assert_allclose(und, cam.undistort_pixels(uv64), rtol=0, atol=1e-5)
    assert cam.pixel_rays(uv32).dtype == np.float32
    # integer and list input are computed in float64
    assert cam.project([[0, 0, 1]])[0].dtype == np.float64


def test_undistorted_camera_is_a_pinhole():
    cam = ring_camera(75.0, dist=None)
    assert not cam.distorted
    X = volume_points(np.random.default_rng(1), 100)
    xc = cam.world_to_camera(X)
    uv, _ = cam.project(X)
    np.testing.assert_allclose(uv, xc[:, :2] / xc[:, 2:] * [765.0, 764.0] + [327.5, 244.5],
                               rtol=0, atol=1e-10)
    np.testing.assert_allclose(cam.undistort_pixels(uv), xc[:, :2] / xc[:, 2:], atol=1e-14)


def test_camera_validates_its_parameters():
    good = ring_camera(0.0)
    fields = dict(name="C9", width=656, height=490, fx=765.0, fy=764.0, cx=327.5, cy=244.5,
                  skew=0.0, dist=DIST, R=good.R, t=good.t)
    assert Camera(**fields) == Camera(**fields)
    assert hash(Camera(**fields)) == hash(Camera(**fields))
    assert Camera(**fields) != Camera(**{**fields, "t": good.t + 1e-9})
    cases = [
        ({"width": 0}, "width must be a positive integer"),
        ({"height": 10.5}, "height must be a positive integer"),
        ({"fx": -1.0}, "focal lengths must be positive"),
        ({"cy": math.nan}, "cy must be finite"),
        ({"dist": np.zeros(4)}, r"dist must be finite of shape \(5,\)"),
        ({"t": [0.0, math.inf, 0.0]}, r"t must be finite of shape \(3,\)"),
        ({"R": good.R * 1.001}, "R is not a rotation"),
        ({"R": -good.R}, r"R is not a rotation .*det = -1;"),
    ]
    for change, message in cases:
        with pytest.raises(CalibrationError, match=f"camera 'C9': {message}"):
            Camera(**{**fields, **change})
    cam = Camera(**fields)
    with pytest.raises(ValueError):
        cam.R[0, 0] = 2.0  # read-only: a frozen camera cannot be changed behind the caches


def _ring(distorted: bool, skew: float) -> list[Camera]:
    dist = np.array([-0.25, 0.12, 1e-3, -2e-3, 0.01]) if distorted else None
    cams = []
    for i, ang in enumerate(np.linspace(0, 2 * np.pi, 4, endpoint=False)):
        centre = [4 * math.cos(ang), 4 * math.sin(ang), 1.6 + 0.1 * i]
        cams.append(Camera.look_at(f"C{i}", centre, [0, 0, 1], 656, 490, 760 + 10 * i,
                                   765 - 5 * i, 320 + i, 245 - i, skew=skew * (i + 1),
                                   dist=None if dist is None else dist * (1 + 0.1 * i)))
    return cams


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
@pytest.mark.parametrize(("distorted", "skew"), [(True, 0.0), (False, 0.0), (True, 1e-3)])
def test_project_all_equals_per_camera_projections_bit_for_bit(dtype, distorted, skew):
    from hppf_ros.camera.model import project_all

    cams = _ring(distorted, skew)
    rng = np.random.default_rng(2)
    pts = (rng.normal(0, 0.6, (30, 7, 3)) + [0, 0, 1]).astype(dtype)
    pts[0, 0] = cams[0].centre          # on camera 0's centre: invalid there
    pts[0, 1] = np.nan
    uv, valid = project_all(cams, pts)
    assert uv.shape == (4, 30, 7, 2) and valid.shape == (4, 30, 7) and uv.dtype == dtype
    for c, cam in enumerate(cams):
        want_uv, want_valid = cam.project(pts)
        np.testing.assert_array_equal(valid[c], want_valid)
        np.testing.assert_array_equal(uv[c], want_uv)     # NaN where invalid, like project
    assert not valid[0, 0, 0] and not valid[:, 0, 1].any() and valid.mean() > 0.9
    mixed = [_ring(True, 0.0)[0], _ring(False, 0.0)[1]]  # one distorts, one not: per camera
    uv_m, _ = project_all(mixed, pts)
    np.testing.assert_array_equal(uv_m[1], mixed[1].project(pts)[0])
