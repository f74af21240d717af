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

"""Placement of the synthetic HumanEva-II camera rig around the capture area.

HumanEva-II has four colour cameras (656 x 490, 60 Hz) around the capture volume
(humaneva.md 1.2, 7.2). The rig here puts them on a circle at a fixed height, at azimuths
45 deg + k 360 deg / n, aimed at the centre of the subject's path at about 1 m height, with
HumanEva-like intrinsics (fx ~ 765 px at 656 px width, principal point near the centre,
small plumb_bob distortion) jittered per camera from a seeded generator. The whole subject
must stay in every image for the whole sequence, so ``fit_rig`` grows the circle's radius
from the requested minimum until every point passes ``check_visibility``, and fails with a
clear message if no radius up to the limit does.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.errors import HppfError

#: Reference image width the focal length is quoted for (HumanEva-II).
REFERENCE_WIDTH = 656


class RigError(ValueError, HppfError):
    """No camera placement sees the whole subject."""


@dataclasses.dataclass(frozen=True)
class RigSpec:
    """Camera rig parameters; distances in metres, focal length in px at 656 px width."""

    n_cameras: int = 4
    min_radius_m: float = 4.0
    max_radius_m: float = 12.0
    radius_step_m: float = 0.25
    height_m: float = 1.5
    target_height_m: float = 1.0
    first_azimuth_deg: float = 45.0
    width: int = 656
    height: int = 490
    focal_px: float = 765.0
    margin_px: float = 15.0

    @property
    def azimuths_deg(self) -> tuple[float, ...]:
        """Camera azimuths, evenly spread from ``first_azimuth_deg``."""
        return tuple(self.first_azimuth_deg + 360.0 * k / self.n_cameras
                     for k in range(self.n_cameras))


@dataclasses.dataclass(frozen=True)
class _Intrinsics:
    fx: float
    fy: float
    cx: float
    cy: float
    dist: np.ndarray


def _sample_intrinsics(spec: RigSpec, rng: np.random.Generator) -> list[_Intrinsics]:
    scale = spec.width / REFERENCE_WIDTH
    out = []
    for _ in range(spec.n_cameras):
        fx = spec.focal_px * scale * rng.uniform(0.985, 1.015)
        dist = np.array([rng.uniform(-0.14, -0.08), rng.uniform(0.02, 0.08),
                         rng.normal(0.0, 3e-4), rng.normal(0.0, 3e-4), 0.0])
        out.append(_Intrinsics(
            fx=fx, fy=fx * rng.uniform(0.998, 1.002),
            cx=(spec.width - 1) / 2.0 + rng.normal(0.0, 2.0) * scale,
            cy=(spec.height - 1) / 2.0 + rng.normal(0.0, 2.0) * scale,
            dist=dist,
        ))
    return out


def place_cameras(spec: RigSpec, radius_m: float, intrinsics: list[_Intrinsics]
                  ) -> list[Camera]:
    """Cameras ``C1..Cn`` on a circle of ``radius_m`` aimed at (0, 0, target height)."""
    target = np.array([0.0, 0.0, spec.target_height_m])
    cams = []
    for k, (az, intr) in enumerate(zip(spec.azimuths_deg, intrinsics, strict=True)):
        a = math.radians(az)
        centre = np.array([radius_m * math.cos(a), radius_m * math.sin(a), spec.height_m])
        cams.append(Camera.look_at(
            f"C{k + 1}", centre, target, spec.width, spec.height,
            intr.fx, intr.fy, intr.cx, intr.cy, dist=intr.dist,
        ))
    return cams


def visibility_problems(cameras: list[Camera], points_m: np.ndarray, margin_px: float
                        ) -> list[str]:
    """Descriptions of cameras in which some point is not inside the image by ``margin_px``."""
    pts = np.asarray(points_m, dtype=float).reshape(-1, 3)
    problems = []
    for cam in cameras:
        uv, valid = cam.project(pts)
        inside = valid & (uv[:, 0] >= margin_px) & (uv[:, 0] <= cam.width - 1 - margin_px) \
            & (uv[:, 1] >= margin_px) & (uv[:, 1] <= cam.height - 1 - margin_px)
        if not np.all(inside):
            bad = int(np.argmin(inside))
            problems.append(
                f"{cam.name}: {int(np.sum(~inside))} of {len(pts)} points outside the image "
                f"(margin {margin_px} px), e.g. {np.round(pts[bad], 3).tolist()} m -> "
                f"{np.round(uv[bad], 1).tolist()} px"
            )
    return problems


def check_visibility(cameras: list[Camera], points_m: np.ndarray, margin_px: float) -> None:
    """Raise :class:`RigError` unless every point is inside every image by ``margin_px``."""
    problems = visibility_problems(cameras, points_m, margin_px)
    if problems:
        raise RigError("subject not fully visible: " + "; ".join(problems))


def fit_rig(spec: RigSpec, points_m: np.ndarray, rng: np.random.Generator
            ) -> tuple[list[Camera], float]:
    """The smallest rig (radius from ``min_radius_m`` in steps) that sees all ``points_m``.

    Returns the cameras and the radius used. Intrinsics are drawn once from ``rng``, so the
    result does not depend on how many radii were tried.
    """
    if spec.n_cameras < 1:
        raise RigError(f"need at least one camera, got n_cameras={spec.n_cameras}")
    intrinsics = _sample_intrinsics(spec, rng)
    n_steps = int(math.floor((spec.max_radius_m - spec.min_radius_m) / spec.radius_step_m)) + 1
    problems: list[str] = []
    for i in range(max(n_steps, 1)):
        radius = spec.min_radius_m + i * spec.radius_step_m
        cams = place_cameras(spec, radius, intrinsics)
        problems = visibility_problems(cams, points_m, spec.margin_px)
        if not problems:
            return cams, radius
    raise RigError(
        f"no camera radius in {spec.min_radius_m}..{spec.max_radius_m} m sees the whole subject "
        f"(path too long for the capture area?); at {radius} m: " + "; ".join(problems)
    )
