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

"""Ray casting of the synthetic body: analytic hits, nearest-hit occlusion, shading, noise."""

import dataclasses

import numpy as np
import pytest

from hppf_ros.camera import Camera
from hppf_ros.data.synth.body import SHIRT, SKIN, BodyGeometry, BodyShape
from hppf_ros.data.synth.render import (
    AMBIENT,
    DIFFUSE,
    LIGHT_DIR,
    CameraRays,
    add_sensor_noise,
    intersect_capsule,
    intersect_ellipsoid,
    render_body,
)


def test_capsule_hits_body_and_caps_at_the_analytic_distance():
    a, b, r = np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), 0.1
    o = np.array([2.0, 0.0, 0.5])
    d = np.array([[-1.0, 0.0, 0.0],                          # side of the cylinder
                  [0.0, 0.0, -1.0],                          # misses (parallel, outside)
                  (np.array([0.0, 0.0, 1.6]) - o) / np.linalg.norm([-2.0, 0.0, 1.1])])
    t, n = intersect_capsule(o, d[:2], a, b, r)
    assert t[0] == pytest.approx(1.9, abs=1e-12)
    np.testing.assert_allclose(n[0], [1.0, 0.0, 0.0], atol=1e-12)
    assert np.isinf(t[1])
    # a ray from above onto the top cap: hits the sphere around b at distance |o'-b| - r
    o2 = np.array([0.0, 0.0, 3.0])
    t2, n2 = intersect_capsule(o2, np.array([[0.0, 0.0, -1.0]]), a, b, r)
    assert t2[0] == pytest.approx(3.0 - 1.0 - r, abs=1e-12)
    np.testing.assert_allclose(n2[0], [0.0, 0.0, 1.0], atol=1e-12)


def test_ellipsoid_hit_distance_and_normal():
    axes = np.diag([0.2, 0.1, 0.3])
    o = np.array([0.0, 2.0, 0.0])
    t, n, q = intersect_ellipsoid(o, np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]),
                                  np.zeros(3), axes)
    assert t[0] == pytest.approx(1.9, abs=1e-12)
    np.testing.assert_allclose(n[0], [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(q[0], [0.0, 1.0, 0.0], atol=1e-12)
    assert np.isinf(t[1])


def _scene_camera():
    return Camera.look_at("C1", [0.0, -4.0, 1.0], [0.0, 0.0, 1.0], 160, 120, 200.0, 200.0,
                          79.5, 59.5, dist=np.array([-0.1, 0.02, 0.0, 0.0, 0.0]))


def _two_capsules(y_front: float) -> BodyGeometry:
    """A vertical SHIRT capsule at y_front and a horizontal SKIN capsule at y = 0."""
    a = np.array([[[0.0, y_front, 0.6], [-0.6, 0.0, 1.0]]])
    b = np.array([[[0.0, y_front, 1.4], [0.6, 0.0, 1.0]]])
    return BodyGeometry(
        cap_names=("front", "back"), cap_a=a, cap_b=b, cap_r=np.array([0.1, 0.1]),
        cap_material=np.array([SHIRT, SKIN]), cap_frame=np.tile(np.eye(3), (1, 2, 1, 1)),
        ell_names=(), ell_c=np.zeros((1, 0, 3)), ell_axes=np.zeros((1, 0, 3, 3)),
        ell_material=np.zeros(0, dtype=int),
    )


def test_nearest_capsule_hides_the_one_behind_it():
    cam = _scene_camera()
    view = CameraRays.of(cam)
    palette = BodyShape.nominal().palette
    bg = np.full((120, 160, 3), 0.5)
    depth = np.full((120, 160), 100.0)
    centre = cam.project(np.array([0.0, 0.0, 1.0]))[0]   # where both capsules cross
    u, v = np.rint(centre).astype(int)
    for y_front, expect in ((-0.5, SHIRT), (0.5, SKIN)):  # front capsule before / behind
        image, mask = render_body(view, _two_capsules(y_front), palette, 0, bg, depth)
        assert mask[v, u]
        colour = image[v, u]
        # the pixel is shaded in the colour of the nearer capsule only
        ratio = colour / palette[expect]
        np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)
        other = SKIN if expect == SHIRT else SHIRT
        assert not np.allclose(colour / palette[other], (colour / palette[other])[0])
    # far from both capsules the background stays untouched
    assert not mask[5, 5] and np.all(image[5, 5] == 0.5)


def test_floor_depth_hides_body_below_it_and_shading_is_lambert():
    cam = _scene_camera()
    view = CameraRays.of(cam)
    palette = BodyShape.nominal().palette
    body = _two_capsules(-0.5)
    bg = np.zeros((120, 160, 3))
    near = np.full((120, 160), 1.0)  # a wall 1 m from the camera hides everything
    _, mask = render_body(view, body, palette, 0, bg, near)
    assert not mask.any()
    # seen from the lit side (+x, +y), the shade follows Lambert with the exact normal
    lit = Camera.look_at("C2", [3.0, 2.5, 1.2], [0.0, -0.5, 1.0], 160, 120, 200.0, 200.0,
                         79.5, 59.5)
    view = CameraRays.of(lit)
    single = dataclasses.replace(body, cap_names=("front",), cap_a=body.cap_a[:, :1],
                                 cap_b=body.cap_b[:, :1], cap_r=body.cap_r[:1],
                                 cap_material=body.cap_material[:1],
                                 cap_frame=body.cap_frame[:, :1])
    image, mask = render_body(view, single, palette, 0, bg, np.full((120, 160), 100.0))
    o = view.origin
    checked = 0
    for v in range(40, 80, 7):
        for u in range(60, 100, 3):
            d = view.rays[v, u]
            # independent hit with the infinite cylinder x^2 + (y + 0.5)^2 = 0.1^2
            q = o[:2] - [0.0, -0.5]
            a2, b2, c2 = d[:2] @ d[:2], 2 * q @ d[:2], q @ q - 0.01
            disc = b2 * b2 - 4 * a2 * c2
            if disc <= 0:
                assert not mask[v, u]
                continue
            t = (-b2 - np.sqrt(disc)) / (2 * a2)
            p = o + t * d
            if not 0.6 < p[2] < 1.4:
                continue
            n = np.array([p[0], p[1] + 0.5, 0.0]) / 0.1
            expect = palette[SHIRT] * (AMBIENT + DIFFUSE * max(n @ LIGHT_DIR, 0.0))
            np.testing.assert_allclose(image[v, u], expect, atol=1e-9)
            checked += 1
    assert checked >= 10


def test_sensor_noise_is_seeded_gaussian():
    img = np.full((200, 200, 3), 0.5)
    a = add_sensor_noise(img, 2.0, np.random.default_rng(3))
    b = add_sensor_noise(img, 2.0, np.random.default_rng(3))
    c = add_sensor_noise(img, 2.0, np.random.default_rng(4))
    assert a.dtype == np.uint8 and np.array_equal(a, b) and not np.array_equal(a, c)
    diff = a.astype(float) - 127.5
    assert abs(diff.mean()) < 0.05
    assert 1.9 < diff.std() < 2.15
