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

"""Ray casting of the body primitives into a camera image over a pre-rendered background.

Casting each pixel's viewing ray (``Camera.pixel_rays``, distortion undone exactly) and
intersecting it analytically with capsules and ellipsoids gives exact silhouettes under
lens distortion and the nearest hit per pixel (correct self-occlusion) without a
rasteriser. The rays of a camera are computed once (``CameraRays``); per frame only the
pixels inside each primitive's projected bounding box are tested, which keeps a frame at a
few milliseconds. Shading is Lambert with an ambient term under one directional light.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.data.synth.body import HAIR, HEAD, SKIN, BodyGeometry

#: Direction toward the light (world, unit), ambient and diffuse weights.
LIGHT_DIR = np.array([0.35, 0.25, 1.0]) / np.linalg.norm([0.35, 0.25, 1.0])
AMBIENT = 0.38
DIFFUSE = 0.68
#: Pixels added around each projected bounding box (distortion bends box edges slightly).
BOX_PAD_PX = 3


@dataclasses.dataclass(frozen=True)
class CameraRays:
    """A camera with the unit world ray of every pixel centre ``(H, W, 3)``."""

    camera: Camera
    origin: np.ndarray   # (3,) optical centre, m
    rays: np.ndarray     # (H, W, 3) unit directions

    @classmethod
    def of(cls, camera: Camera) -> CameraRays:
        """Rays of every pixel of ``camera`` (pixel (u, v) = column u, row v, 0-based)."""
        v, u = np.mgrid[0:camera.height, 0:camera.width].astype(float)
        rays = camera.pixel_rays(np.stack([u, v], axis=-1))
        return cls(camera, np.asarray(camera.centre, dtype=float), rays)


def intersect_capsule(origin: np.ndarray, d: np.ndarray, a: np.ndarray, b: np.ndarray,
                      radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Nearest hit of rays ``origin + t d`` (d unit, ``(N, 3)``) with a capsule.

    Returns ``(t (N,), normal (N, 3))``; ``t = inf`` where the ray misses (or starts inside).
    Cylinder body first; where its hit falls beyond an end, the end's sphere cap.
    """
    ba = b - a
    oa = origin - a
    baba = float(ba @ ba)
    bard = d @ ba
    baoa = float(ba @ oa)
    rdoa = d @ oa
    oaoa = float(oa @ oa)
    qa = baba - bard * bard
    qb = baba * rdoa - baoa * bard
    qc = baba * oaoa - baoa * baoa - radius * radius * baba
    h = qb * qb - qa * qc
    t = np.full(d.shape[0], np.inf)
    hit = h >= 0.0
    with np.errstate(divide="ignore", invalid="ignore"):
        tc = (-qb - np.sqrt(np.where(hit, h, 0.0))) / qa
    y = baoa + tc * bard
    body = hit & (qa > 1e-12) & (y > 0.0) & (y < baba) & (tc > 0.0)
    t[body] = tc[body]
    # caps: the sphere at the end nearer to the cylinder hit
    capped = hit & ~body
    near_a = y <= 0.0
    centre_sel = np.where(near_a[:, None], a, b)
    oc = origin - centre_sel
    cb = np.sum(d * oc, axis=-1)
    cc = np.sum(oc * oc, axis=-1) - radius * radius
    ch = cb * cb - cc
    cap_hit = capped & (ch > 0.0)
    tcap = -cb - np.sqrt(np.where(cap_hit, ch, 0.0))
    cap_hit &= tcap > 0.0
    t[cap_hit] = tcap[cap_hit]
    p = origin + np.where(np.isfinite(t), t, 0.0)[:, None] * d
    axis_pt = a + np.clip((p - a) @ ba / baba, 0.0, 1.0)[:, None] * ba
    normal = (p - axis_pt) / radius
    return t, normal


def intersect_ellipsoid(origin: np.ndarray, d: np.ndarray, centre: np.ndarray,
                        axes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nearest hit of rays with the ellipsoid ``centre + axes @ q``, ``|q| = 1``.

    Returns ``(t (N,), normal (N, 3), q (N, 3))``: q is the hit in the ellipsoid's unit
    sphere coordinates (used for hair on the head); ``t = inf`` on a miss.
    """
    inv = np.linalg.inv(axes)
    o = inv @ (origin - centre)
    dd = d @ inv.T
    qa = np.sum(dd * dd, axis=-1)
    qb = dd @ o
    qc = float(o @ o) - 1.0
    h = qb * qb - qa * qc
    hit = h >= 0.0
    t = (-qb - np.sqrt(np.where(hit, h, 0.0))) / qa
    hit &= t > 0.0
    t = np.where(hit, t, np.inf)
    q = o + np.where(hit, t, 0.0)[:, None] * dd
    normal = q @ inv
    normal /= np.linalg.norm(normal, axis=-1, keepdims=True)
    return t, normal, q


def _lambert(colour: np.ndarray, normal: np.ndarray) -> np.ndarray:
    shade = AMBIENT + DIFFUSE * np.clip(normal @ LIGHT_DIR, 0.0, None)
    return colour * shade[:, None]


def _pixel_box(camera: Camera, lo: np.ndarray, hi: np.ndarray) -> tuple[int, int, int, int] | None:
    """Pixel box ``(u0, u1, v0, v1)`` (half-open) covering the world box ``[lo, hi]``."""
    corners = np.stack(np.meshgrid(*zip(lo, hi, strict=True), indexing="ij"), -1).reshape(-1, 3)
    uv, valid = camera.project(corners)
    if not np.all(valid):
        raise ValueError(
            f"camera {camera.name!r}: part of the body is behind the camera (box {lo}..{hi})"
        )
    u0 = max(int(np.floor(uv[:, 0].min())) - BOX_PAD_PX, 0)
    v0 = max(int(np.floor(uv[:, 1].min())) - BOX_PAD_PX, 0)
    u1 = min(int(np.ceil(uv[:, 0].max())) + BOX_PAD_PX + 1, camera.width)
    v1 = min(int(np.ceil(uv[:, 1].max())) + BOX_PAD_PX + 1, camera.height)
    if u0 >= u1 or v0 >= v1:
        return None
    return u0, u1, v0, v1


def render_body(view: CameraRays, body: BodyGeometry, palette: np.ndarray, t: int,
                background: np.ndarray, background_depth: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """Frame ``t`` of ``body`` seen by ``view`` over ``background`` (float RGB in [0, 1]).

    Each primitive is cast only through the pixels of its projected bounding box and kept
    where it is nearer than everything so far (the background's depth included, so the
    floor hides what dips below it). Returns ``(image (H, W, 3) float, mask (H, W) bool)``.
    """
    image = background.copy()
    depth = background_depth.copy()
    mask = np.zeros(depth.shape, dtype=bool)
    cam, o = view.camera, view.origin

    def cast(lo, hi, hit_fn):
        box = _pixel_box(cam, lo, hi)
        if box is None:
            return
        u0, u1, v0, v1 = box
        d = view.rays[v0:v1, u0:u1].reshape(-1, 3)
        tt, colour = hit_fn(d)
        sub_depth = depth[v0:v1, u0:u1].reshape(-1)
        win = tt < sub_depth
        if not np.any(win):
            return
        sub_depth[win] = tt[win]
        depth[v0:v1, u0:u1] = sub_depth.reshape(v1 - v0, u1 - u0)
        sub_img = image[v0:v1, u0:u1].reshape(-1, 3)
        sub_img[win] = colour[win]
        image[v0:v1, u0:u1] = sub_img.reshape(v1 - v0, u1 - u0, 3)
        sub_mask = mask[v0:v1, u0:u1].reshape(-1)
        sub_mask[win] = True
        mask[v0:v1, u0:u1] = sub_mask.reshape(v1 - v0, u1 - u0)

    for k in range(len(body.cap_names)):
        a, b, r = body.cap_a[t, k], body.cap_b[t, k], float(body.cap_r[k])
        colour = palette[body.cap_material[k]]

        def capsule_hit(d, a=a, b=b, r=r, colour=colour):
            tt, n = intersect_capsule(o, d, a, b, r)
            return tt, _lambert(colour, n)

        cast(np.minimum(a, b) - r, np.maximum(a, b) + r, capsule_hit)

    for e in range(len(body.ell_names)):
        c, axes = body.ell_c[t, e], body.ell_axes[t, e]
        material = int(body.ell_material[e])
        ext = np.linalg.norm(axes, axis=1)  # half-extent of the ellipsoid along world axes

        def ellipsoid_hit(d, c=c, axes=axes, material=material):
            tt, n, q = intersect_ellipsoid(o, d, c, axes)
            if material == HEAD:
                # q = (left, posterior, up) on the unit sphere: hair on top and at the back
                hair = (q[:, 2] > 0.35) | ((q[:, 1] > 0.2) & (q[:, 2] > -0.45))
                base = np.where(hair[:, None], palette[HAIR], palette[SKIN])
            else:
                base = palette[material][None, :]
            return tt, _lambert(base, n)

        cast(c - ext, c + ext, ellipsoid_hit)
    return image, mask


def add_sensor_noise(image: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """8-bit image from float RGB in [0, 1] plus Gaussian sensor noise (``sigma`` in levels)."""
    noisy = image * 255.0 + rng.standard_normal(image.shape, dtype=np.float32) * sigma
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
