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

"""A rendered multi-camera view of the tracker's own body model, for the likelihood tests.

The model is posed, projected into HumanEva-II-like cameras (656 x 490, fx ~ 765 px, mild
plumb_bob distortion) and rasterised exactly (``rasterise_parts``: convex hulls of the
projected frustums, painter's order); every part gets its own shaded colour over a
textured background with sensor noise, and the observations come from the real observe
pipeline (Gaussian background model learnt from noisy background frames).
"""

from __future__ import annotations

import dataclasses

import cv2
import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.config import ObserveConfig
from hppf_ros.likelihood import rasterise_parts
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.model.params import PARAM_INDEX
from hppf_ros.model.shape import BodyShape
from hppf_ros.observe import Observation, Observer

H, W = 490, 656
NOISE = 3.0
SHAPE = BodyShape.default()

#: RGB per part (PART_NAMES order): torso, head, l/r upper arm, l/r lower arm, l/r thigh,
#: l/r shin.
PART_COLOURS = np.array([
    (200, 40, 40), (225, 185, 150),
    (40, 150, 60), (60, 90, 200), (230, 200, 60), (200, 110, 40),
    (30, 40, 120), (120, 40, 120), (40, 120, 120), (235, 120, 180),
], dtype=float)


def true_pose() -> np.ndarray:
    """A mid-stride pose with bent arms, facing roughly world +x."""
    p = np.zeros(24)
    values = {
        "root_x": 0.1, "root_y": -0.05, "root_z": 0.95, "body_yaw": 0.3,
        "spine_tilt": 0.1, "spine_azimuth": 0.2, "neck_flexion": 0.15, "neck_lateral": 0.05,
        "left_shoulder_flexion": 0.4, "left_shoulder_abduction": 0.35,
        "left_shoulder_twist": 0.1, "left_elbow_flexion": 0.9,
        "right_shoulder_flexion": -0.3, "right_shoulder_abduction": 0.3,
        "right_shoulder_twist": -0.1, "right_elbow_flexion": 0.5,
        "left_hip_flexion": 0.4, "left_hip_abduction": 0.08, "left_hip_twist": 0.05,
        "left_knee_flexion": 0.3,
        "right_hip_flexion": -0.25, "right_hip_abduction": 0.06, "right_hip_twist": -0.05,
        "right_knee_flexion": 0.6,
    }
    for name, v in values.items():
        p[PARAM_INDEX[name]] = v
    return p


def ring_cameras(n: int = 4, radius: float = 4.5, first_deg: float = 45.0,
                 names: tuple[str, ...] = ("C1", "C2", "C3", "C4")) -> list[Camera]:
    """``n`` cameras on a circle around the subject, aimed at 1 m height."""
    cams = []
    for k in range(n):
        a = np.deg2rad(first_deg + 360.0 * k / n)
        centre = np.array([radius * np.cos(a), radius * np.sin(a), 1.6])
        cams.append(Camera.look_at(
            names[k] if k < len(names) else f"cam{k}", centre, np.array([0.0, 0.0, 1.0]),
            W, H, 765.0 + 5 * k, 765.0 + 5 * k, 328.0 - 3 * k, 245.0 + 2 * k,
            dist=np.array([-0.04, 0.01, 0.0005, -0.0003, 0.0])))
    return cams


def background(rng: np.random.Generator) -> np.ndarray:
    """Textured float RGB background: smooth colour blobs plus a checkerboard floor/wall."""
    low = cv2.resize(rng.random((12, 16, 3)), (W, H), interpolation=cv2.INTER_CUBIC)
    yy, xx = np.mgrid[0:H, 0:W]
    checker = (((xx // 24) + (yy // 24)) % 2)[..., None] * np.array([30.0, 25.0, 20.0])
    return 60.0 + 90.0 * np.clip(low, 0, 1) + checker


def _noisy(rng: np.random.Generator, img: np.ndarray) -> np.ndarray:
    return np.clip(img + rng.normal(0, NOISE, img.shape), 0, 255).round().astype(np.uint8)


def compose(bg: np.ndarray, labels: np.ndarray) -> np.ndarray:
    """Background with each part's colour, shaded darker toward the part's image border."""
    img = bg.copy()
    for k in range(len(PART_COLOURS)):
        mask = (labels == k + 1).astype(np.uint8)
        if not mask.any():
            continue
        depth = cv2.distanceTransform(mask, cv2.DIST_L2, 3)
        shade = 0.75 + 0.25 * np.clip(depth / 6.0, 0, 1)
        img[mask > 0] = PART_COLOURS[k] * shade[mask > 0, None]
    return img


@dataclasses.dataclass
class Scene:
    """Cameras, true pose, per-camera label images and observations of one frame."""

    cameras: list[Camera]
    pose: np.ndarray
    labels: list[np.ndarray]
    images: list[np.ndarray]
    observations: list[Observation]


def render_scene(pose: np.ndarray, cameras: list[Camera], seed: int = 0) -> Scene:
    """Render ``pose`` in every camera and observe it (see the module docstring)."""
    rng = np.random.default_rng(seed)
    body = forward_kinematics(pose[None], SHAPE)
    labels, images, observations = [], [], []
    for cam in cameras:
        bg = background(rng)
        lab = rasterise_parts(body, SHAPE, cam)[0]
        frames = [_noisy(rng, bg) for _ in range(6)]
        image = _noisy(rng, compose(bg, lab))
        obs = Observer(cam.name, ObserveConfig(), frames).observe(image)
        labels.append(lab)
        images.append(image)
        observations.append(obs)
    return Scene(list(cameras), pose, labels, images, observations)
