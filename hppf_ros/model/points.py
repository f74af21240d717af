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

"""Measurement points on the 10 frustums (hppf.md section 5), in part frames and in world.

* **Interior points** (silhouette term): ``n`` points strictly inside each frustum, equally
  spaced along the axis (``z = (i + 0.5) / n * length``) and spread evenly over the
  elliptical cross-section by the golden-ratio sequence mapped to the disc with equal
  area (radius ``sqrt(u)``), so every part is covered the same way whatever ``n``.
* **Surface rings** (edge term): ``n`` points on the frustum surface, on ``R`` rings at
  equally spaced heights ``(k + 0.5) / R * length`` with ``n / R`` equally spaced angles
  each (alternate rings staggered by half a step), with their outward unit normals.
  ``R`` is the largest divisor of ``n`` not above ``sqrt(n / 2)`` (16 -> 2 rings of 8).
  The useful edges of a part in a camera are its contour generators, where the surface
  normal is perpendicular to the viewing ray: a likelihood that uses these fixed points
  should weight each by how close ``|normal . ray|`` is to 0 for that camera.
* **Contour points** (:func:`contour_points`): the exact contour generators of every
  part, per camera: on each of ``n / 2`` rings the two points whose normal is
  perpendicular to the ray from the camera centre, in closed form (the frustum's normal
  has a constant tilt around a ring because the aspect is constant). These project onto
  the outline of the part's image, which is what an edge map shows.

All point sets are deterministic functions of the shape and the counts.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from hppf_ros.config import ModelConfig
from hppf_ros.model.shape import N_PARTS, BodyShape

_GOLDEN = (math.sqrt(5) - 1) / 2          # 1 / phi
_R2 = 1.32471795724474602596              # plastic number: the 2-D golden sequence


def _profile(shape: BodyShape, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local-x semi-axis ``(10, n)`` at fractional heights ``t (n,)``; slope dr/dz ``(10,)``."""
    r0, r1 = shape.radii[:, :1], shape.radii[:, 1:]
    return r0 + (r1 - r0) * t[None, :], (shape.radii[:, 1] - shape.radii[:, 0]) / shape.lengths


def interior_points(shape: BodyShape, n: int) -> np.ndarray:
    """``(10, n, 3)`` points strictly inside each frustum, in part frames (m)."""
    if n < 1:
        raise ValueError(f"interior point count must be >= 1, got {n}")
    i = np.arange(n)
    t = (i + 0.5) / n
    u = (0.5 + i / _R2) % 1.0
    v = (0.5 + i / _R2**2) % 1.0
    rho, theta = np.sqrt(u), 2 * np.pi * v
    r, _ = _profile(shape, t)
    x = rho * np.cos(theta) * r
    y = rho * np.sin(theta) * r * shape.aspect[:, None]
    z = t[None, :] * shape.lengths[:, None]
    return np.stack([x, y, np.broadcast_to(z, x.shape)], axis=-1)


def ring_layout(n: int) -> tuple[int, int]:
    """``(rings, per_ring)`` used for ``n`` surface points (see module docstring)."""
    if n < 1:
        raise ValueError(f"outline point count must be >= 1, got {n}")
    rings = max(d for d in range(1, n + 1) if n % d == 0 and d <= max(1.0, math.sqrt(n / 2)))
    return rings, n // rings


def _surface(shape: BodyShape, t: np.ndarray, theta: np.ndarray
             ) -> tuple[np.ndarray, np.ndarray]:
    """Surface points and outward unit normals at heights ``t`` and angles ``theta``.

    ``t`` and ``theta`` broadcast to ``(..., 10, n)``; the surface is
    ``(r cos th, k r sin th, z)`` with normal ``(k cos th, sin th, -k dr/dz)``.
    """
    k = shape.aspect[:, None]
    r0, r1 = shape.radii[:, :1], shape.radii[:, 1:]
    slope = ((shape.radii[:, 1] - shape.radii[:, 0]) / shape.lengths)[:, None]
    r = r0 + (r1 - r0) * t
    c, s = np.cos(theta), np.sin(theta)
    points = np.stack(np.broadcast_arrays(r * c, k * r * s, t * shape.lengths[:, None]), -1)
    normals = np.stack(np.broadcast_arrays(k * c, s, -k * slope + 0 * c), -1)
    return points, normals / np.linalg.norm(normals, axis=-1, keepdims=True)


def surface_rings(shape: BodyShape, n: int) -> tuple[np.ndarray, np.ndarray]:
    """``(points, normals)``, each ``(10, n, 3)`` in part frames: the outline points."""
    rings, per = ring_layout(n)
    k, j = np.divmod(np.arange(n), per)
    t = ((k + 0.5) / rings)[None, :]
    theta = (2 * np.pi * (j + 0.5 * (k % 2)) / per)[None, :]
    return _surface(shape, t, theta)


@dataclasses.dataclass(frozen=True)
class PartPoints:
    """The measurement points of one body shape, in part frames (metres).

    ``interior (10, Ni, 3)``, ``outline (10, No, 3)`` and ``outline_normals (10, No, 3)``
    (outward unit normals of the outline points).
    """

    interior: np.ndarray
    outline: np.ndarray
    outline_normals: np.ndarray

    @classmethod
    def build(cls, shape: BodyShape, config: ModelConfig | None = None) -> PartPoints:
        """Points with the counts of ``config`` (``model.interior_points``/``outline_points``)."""
        config = ModelConfig() if config is None else config
        outline, normals = surface_rings(shape, config.outline_points)
        return cls(interior_points(shape, config.interior_points), outline, normals)


def to_world(local: np.ndarray, rotations: np.ndarray, origins: np.ndarray) -> np.ndarray:
    """Part-frame points ``(10, N, 3)`` to world for a batch: ``(P, 10, N, 3)``.

    ``rotations (P, 10, 3, 3)`` and ``origins (P, 10, 3)`` come from
    :func:`hppf_ros.model.kinematics.forward_kinematics`; the dtype of ``rotations`` is
    kept (float32 stays float32).
    """
    local = np.asarray(local, dtype=rotations.dtype)
    if local.ndim != 3 or local.shape[0] != N_PARTS or local.shape[2] != 3:
        raise ValueError(f"expected part-frame points (10, N, 3), got {local.shape}")
    return np.einsum("pkij,knj->pkni", rotations, local) + origins[:, :, None, :]


def directions_to_world(local: np.ndarray, rotations: np.ndarray) -> np.ndarray:
    """Part-frame directions (normals) ``(10, N, 3)`` to world: ``(P, 10, N, 3)``."""
    local = np.asarray(local, dtype=rotations.dtype)
    return np.einsum("pkij,knj->pkni", rotations, local)


def contour_points(shape: BodyShape, rotations: np.ndarray, origins: np.ndarray,
                   camera_centres: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """Contour-generator points of every part seen from each camera centre.

    ``rotations (P, 10, 3, 3)``, ``origins (P, 10, 3)`` (forward kinematics),
    ``camera_centres (C, 3)`` in world (m). Returns ``points (P, C, 10, n, 3)`` in world
    and ``valid (P, C, 10, n)``: on ring ``k`` (height ``(k + 0.5) / (n / 2)`` of the
    length) points ``2k`` and ``2k + 1`` are the two surface points whose outward normal
    is perpendicular to the ray from the camera; ``valid`` is False where the ring has no
    contour (the camera inside the cone's extension), and such points are set to the ring
    centre. ``n`` must be even.
    """
    if n < 2 or n % 2:
        raise ValueError(f"contour point count must be even and >= 2, got {n}")
    dt = rotations.dtype
    cams = np.asarray(camera_centres, dtype=dt).reshape(-1, 3)
    rings = n // 2
    t = ((np.arange(rings) + 0.5) / rings).astype(dt)
    # camera centres in every part frame: (P, C, 10, 3)
    rel = cams[None, :, None, :] - origins[:, None, :, :]
    c_loc = np.einsum("pkji,pckj->pcki", rotations, rel)
    k = shape.aspect.astype(dt)[:, None]                       # (10, 1)
    r, slope = _profile(shape, t.astype(float))
    r, slope = r.astype(dt), slope.astype(dt)[:, None]         # (10, R), (10, 1)
    z = t[None, :] * shape.lengths.astype(dt)[:, None]         # (10, R)
    cx, cy, cz = (c_loc[..., i, None] for i in range(3))      # (P, C, 10, 1)
    a_coef, b_coef = k * cx, cy
    d = k * r - k * slope * (z - cz)
    norm = np.hypot(a_coef, b_coef)
    valid = np.abs(d) <= norm
    ratio = d / np.where(norm > 0, norm, 1)
    half = np.arccos(np.clip(ratio, -1, 1))
    phi = np.arctan2(b_coef, a_coef)
    theta = np.stack([phi - half, phi + half], axis=-1)        # (P, C, 10, R, 2)
    theta = theta.reshape(theta.shape[:-2] + (n,))
    tt = np.repeat(t, 2)
    local, _ = _surface(shape, tt.astype(float), theta)
    local = local.astype(dt)
    centre = np.stack([np.zeros_like(z), np.zeros_like(z), z], -1).repeat(2, axis=1)
    valid = np.repeat(valid, 2, axis=-1)
    local = np.where(valid[..., None], local, centre)
    world = np.einsum("pkij,pcknj->pckni", rotations, local)
    return world + origins[:, None, :, None, :], valid
