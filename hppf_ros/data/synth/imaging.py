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

"""Realistic imaging: what a real camera adds to the clean ray-cast frame.

A likelihood tuned on clean frames (static light, Gaussian noise) can fail on real video,
so ``SynthParams.imaging`` (off by default) adds, in the order a camera makes them:

* a cast shadow of the body on the floor from the scene's directional light
  (``render.LIGHT_DIR``): floor points whose ray toward the light hits a primitive are
  darkened by ``shadow_strength`` (exact for capsules and ellipsoids, soft edge of
  ``shadow_penumbra_m``); walls are left unshadowed (the light is nearly overhead, a
  shadow reaches a wall only when the subject stands against it);
* motion blur: the frame is the mean of ``blur_subframes`` renders spread evenly over an
  exposure of ``exposure_s`` centred on the frame time (primitives interpolated linearly
  between the 120 Hz mocap rows), so fast limbs smear by their image motion;
* per-camera exposure and white-balance drift: a smooth, seeded gain per channel,
  ``1 + exposure_range s_e(t) + white_balance_range s_c(t)`` with each ``s`` a sum of three
  sinusoids below ``drift_max_hz`` (``|s| <= 1``, ``|ds/dt| <= 2 pi drift_max_hz``);
* sensor noise: shot + read noise, variance ``read_noise^2 + shot_noise_gain * level``
  (8-bit levels), replacing ``SynthParams.noise_sigma``;
* lossy compression: a JPEG round trip at ``jpeg_quality`` (the frames are still
  written as PNG, as the HumanEva layout has them).

The background frames get the same drift (at times before the sequence), noise and
compression, so a background model learned from them sees the same imaging.
"""

from __future__ import annotations

import dataclasses
import math

import cv2
import numpy as np

from hppf_ros.data.synth.body import BodyGeometry
from hppf_ros.data.synth.render import LIGHT_DIR, CameraRays, render_body

#: Floor pixels are those whose ray ends this close to z = 0, m.
_FLOOR_EPS_M = 1e-6
#: Sinusoids per drift curve.
_DRIFT_TERMS = 3


@dataclasses.dataclass(frozen=True)
class ImagingParams:
    """Sizes of the realistic-imaging effects (docs/synthetic-imaging.md gives the why)."""

    shadow_strength: float = 0.4        # fraction of floor brightness removed in the umbra
    shadow_penumbra_m: float = 0.03     # width of the soft shadow edge, m
    exposure_s: float = 1.0 / 60.0      # shutter time centred on the frame time, s
    blur_subframes: int = 5             # renders averaged over the exposure
    exposure_range: float = 0.10        # max relative gain excursion (all channels)
    white_balance_range: float = 0.04   # max relative gain excursion per channel
    drift_max_hz: float = 0.1           # highest drift frequency, Hz
    read_noise: float = 1.5             # read noise sigma, 8-bit levels
    shot_noise_gain: float = 0.05       # shot noise variance per level of signal
    jpeg_quality: int = 75              # OpenCV JPEG quality, 0..100

    def __post_init__(self) -> None:
        if self.blur_subframes < 1:
            raise ValueError(f"imaging.blur_subframes: need >= 1, got {self.blur_subframes}")
        if not 0 <= self.jpeg_quality <= 100:
            raise ValueError(f"imaging.jpeg_quality: need 0..100, got {self.jpeg_quality}")
        if not 0.0 <= self.shadow_strength <= 1.0:
            raise ValueError(f"imaging.shadow_strength: need 0..1, got {self.shadow_strength}")


@dataclasses.dataclass(frozen=True)
class Drift:
    """One camera's smooth exposure and white-balance gain curve."""

    freqs_hz: np.ndarray     # (4, TERMS): exposure, then R, G, B
    phases: np.ndarray       # (4, TERMS) rad
    weights: np.ndarray      # (4, TERMS), each row sums to 1
    exposure_range: float
    white_balance_range: float

    @classmethod
    def sample(cls, params: ImagingParams, rng: np.random.Generator) -> Drift:
        """Random frequencies in ``[drift_max_hz / 4, drift_max_hz]``, phases, weights."""
        f = rng.uniform(0.25, 1.0, (4, _DRIFT_TERMS)) * params.drift_max_hz
        w = rng.uniform(0.2, 1.0, (4, _DRIFT_TERMS))
        return cls(f, rng.uniform(0.0, 2 * math.pi, (4, _DRIFT_TERMS)),
                   w / w.sum(axis=1, keepdims=True),
                   params.exposure_range, params.white_balance_range)

    def gains(self, t_s: float) -> np.ndarray:
        """RGB gain ``(3,)`` at time ``t_s`` (s from the first video frame)."""
        s = np.sum(self.weights * np.sin(2 * math.pi * self.freqs_hz * t_s + self.phases),
                   axis=1)
        return 1.0 + self.exposure_range * s[0] + self.white_balance_range * s[1:]


def body_at(body: BodyGeometry, row: float) -> BodyGeometry:
    """The primitives at fractional mocap row ``row`` (linear between rows, clamped)."""
    row = min(max(row, 0.0), body.n_frames - 1.0)
    i0 = int(math.floor(row))
    i1 = min(i0 + 1, body.n_frames - 1)
    w = row - i0

    def lerp(x: np.ndarray) -> np.ndarray:
        return ((1.0 - w) * x[i0] + w * x[i1])[None]

    return dataclasses.replace(
        body, cap_a=lerp(body.cap_a), cap_b=lerp(body.cap_b),
        cap_frame=body.cap_frame[i0:i0 + 1], ell_c=lerp(body.ell_c),
        ell_axes=lerp(body.ell_axes))


def subframe_rows(row: int, params: ImagingParams, rows_per_s: float) -> np.ndarray:
    """Fractional mocap rows of the sub-frames: evenly over the exposure, centred on ``row``."""
    k = params.blur_subframes
    span = params.exposure_s * rows_per_s
    return row + span * ((np.arange(k) + 0.5) / k - 0.5)


@dataclasses.dataclass(frozen=True)
class Floor:
    """A camera's floor pixels and the world points they see (for the cast shadow)."""

    index: np.ndarray   # (N,) flat pixel indices
    points: np.ndarray  # (N, 3) world m, z = 0

    @classmethod
    def of(cls, view: CameraRays, depth: np.ndarray) -> Floor:
        """Floor pixels of ``view`` from its empty-room ``depth`` (distance along the ray)."""
        p = view.origin + depth.reshape(-1)[:, None] * view.rays.reshape(-1, 3)
        index = np.flatnonzero(np.abs(p[:, 2]) < _FLOOR_EPS_M)
        return cls(index, p[index])


def shadow_darkness(points: np.ndarray, body: BodyGeometry, t: int,
                    params: ImagingParams) -> np.ndarray:
    """Fraction ``(N,)`` in ``[0, shadow_strength]`` of light the body takes from ``points``.

    A floor point is in the umbra if its ray toward the light passes within a capsule's
    radius of its axis (the distance measured in the plane perpendicular to the light) or
    through an ellipsoid; the edge ramps linearly over ``shadow_penumbra_m``.
    """
    light = LIGHT_DIR
    perp = np.eye(3) - np.outer(light, light)
    q = points @ perp
    inside = np.full(points.shape[0], -np.inf)   # signed depth inside the shadow, m
    for k in range(len(body.cap_names)):
        a, b = body.cap_a[t, k] @ perp, body.cap_b[t, k] @ perp
        ab = b - a
        s = np.clip((q - a) @ ab / max(float(ab @ ab), 1e-12), 0.0, 1.0)
        dist = np.linalg.norm(q - (a + s[:, None] * ab), axis=1)
        inside = np.maximum(inside, float(body.cap_r[k]) - dist)
    for e in range(len(body.ell_names)):
        inv = np.linalg.inv(body.ell_axes[t, e])
        o = (points - body.ell_c[t, e]) @ inv.T
        d = inv @ light
        dist = np.sqrt(np.maximum(np.sum(o * o, axis=1) - (o @ d) ** 2 / float(d @ d), 0.0))
        scale = float(np.mean(np.linalg.norm(body.ell_axes[t, e], axis=0)))
        inside = np.maximum(inside, (1.0 - dist) * scale)
    ramp = np.clip(inside / params.shadow_penumbra_m + 0.5, 0.0, 1.0)
    return params.shadow_strength * ramp


def shadowed(background: np.ndarray, floor: Floor, body: BodyGeometry, t: int,
             params: ImagingParams) -> np.ndarray:
    """``background`` with the body's (frame ``t``) shadow on the floor."""
    out = background.reshape(-1, 3).copy()
    # only floor points under the body's light-projected footprint can be shadowed
    pts = np.concatenate([body.cap_a[t], body.cap_b[t], body.ell_c[t]])
    foot = pts[:, :2] - pts[:, 2:3] / LIGHT_DIR[2] * LIGHT_DIR[:2]
    pad = float(max(body.cap_r.max(), np.abs(body.ell_axes[t]).sum(axis=1).max())) \
        / LIGHT_DIR[2] + params.shadow_penumbra_m
    lo, hi = foot.min(axis=0) - pad, foot.max(axis=0) + pad
    sel = np.all((floor.points[:, :2] >= lo) & (floor.points[:, :2] <= hi), axis=1)
    idx = floor.index[sel]
    out[idx] *= (1.0 - shadow_darkness(floor.points[sel], body, t, params))[:, None]
    return out.reshape(background.shape)


def render_realistic(view: CameraRays, floor: Floor, body: BodyGeometry, palette: np.ndarray,
                     row: int, background: np.ndarray, depth: np.ndarray,
                     params: ImagingParams, rows_per_s: float) -> np.ndarray:
    """Float RGB of mocap row ``row``: shadow on the floor, then the blurred body over it."""
    lit = shadowed(background, floor, body, row, params)
    acc = np.zeros_like(background)
    for r in subframe_rows(row, params, rows_per_s):
        acc += render_body(view, body_at(body, float(r)), palette, 0, lit, depth)[0]
    return acc / params.blur_subframes


def sense(image: np.ndarray, gains: np.ndarray, params: ImagingParams,
          rng: np.random.Generator) -> np.ndarray:
    """8-bit sensor output from float RGB: drift gains, shot + read noise, quantisation."""
    level = np.clip(image * gains * 255.0, 0.0, 255.0)
    sigma = np.sqrt(params.read_noise ** 2 + params.shot_noise_gain * level)
    noisy = level + rng.standard_normal(image.shape, dtype=np.float32) * sigma
    return np.clip(np.rint(noisy), 0, 255).astype(np.uint8)


def expose(image: np.ndarray, gains: np.ndarray, params: ImagingParams,
           rng: np.random.Generator) -> np.ndarray:
    """The frame as delivered: :func:`sense`, then the JPEG round trip."""
    return jpeg_roundtrip(sense(image, gains, params, rng), params.jpeg_quality)


def jpeg_roundtrip(rgb: np.ndarray, quality: int) -> np.ndarray:
    """``rgb`` (uint8) encoded as JPEG at ``quality`` and decoded again."""
    ok, buf = cv2.imencode(".jpg", np.ascontiguousarray(rgb[..., ::-1]),
                           [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise RuntimeError("OpenCV could not encode a JPEG")
    return cv2.imdecode(buf, cv2.IMREAD_COLOR)[..., ::-1].copy()
