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

"""Fabricate a tiny, faithful HumanEva-II tree (humaneva.md 7.1-7.5) for reader tests.

Geometry is the section 3.8 example skeleton (facing +x, mm); the dynamic trial walks it
along an ellipse with a small arm swing. Files are written with the project's own writers
(``write_cal``, ``write_ofs``, ``write_mocap_mat``, ``write_mp``), PNGs with OpenCV. Pixel
(0, 0) of every frame encodes (camera number, file counter) so tests can check which file
a frame id was read from.
"""

from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
from humaneva_pig import pig_markers

from hppf_ros.camera import Camera, write_cal
from hppf_ros.data.humaneva.sync import OffsetFile, write_ofs
from hppf_ros.data.humaneva.write import write_mocap_mat, write_mp

#: humaneva.md 3.8 joint centres (mm), subject facing world +x.
EXAMPLE_CENTRES: dict[str, tuple[float, float, float]] = {
    "PELO": (0, 0, 950), "TRXO": (30, 0, 1400), "HEDO": (60, 0, 1600),
    "LFEP": (-60, 85, 880), "RFEP": (-60, -85, 880),
    "LFEO": (-50, 90, 480), "RFEO": (-50, -90, 480),
    "LTIO": (-60, 95, 80), "RTIO": (-60, -95, 80),
    "LCLO": (-10, 180, 1420), "RCLO": (-10, -180, 1420),
    "LHUO": (-20, 200, 1120), "RHUO": (-20, -200, 1120),
    "LRAO": (50, 210, 880), "RRAO": (50, -210, 880),
}

#: humaneva.md 7.4 subject file, plus entries the toolbox never reads.
MP_VALUES: dict[str, float] = {
    "Bodymass": 72.5, "Height": 1780,
    "LKneeWidth": 105, "RKneeWidth": 105, "LAnkleWidth": 75, "RAnkleWidth": 75,
    "LShoulderOffset": 45, "RShoulderOffset": 45, "LElbowWidth": 75, "RElbowWidth": 75,
    "LWristWidth": 55, "RWristWidth": 55, "HeadOffset": 0, "InterAsisDistance": 250,
}

CAMERAS = ("C1", "C2", "C3", "C4")
WIDTH, HEIGHT = 656, 490


def example_centres() -> dict[str, np.ndarray]:
    return {k: np.array(v, dtype=float) for k, v in EXAMPLE_CENTRES.items()}


def example_markers(order: str = "PAL") -> tuple[np.ndarray, list[str]]:
    """Two mocap rows of the 3.8 example: row 2 = row 1 + (5, 0, 0) mm."""
    m, labels = pig_markers(example_centres(), np.array([1.0, 0.0, 0.0]), order=order)
    return np.concatenate([m, m + np.array([5.0, 0.0, 0.0])]), labels


def walking_centres(n_rows: int, rate_hz: float = 120.0) -> tuple[dict[str, np.ndarray],
                                                                     np.ndarray]:
    """Joint centres (T, 3) mm and heading (T, 3) of the example walking an ellipse."""
    t = np.arange(n_rows) / rate_hz
    w = 2 * math.pi / 8.0  # one lap in 8 s
    root = np.stack([1500 * np.cos(w * t), 800 * np.sin(w * t), np.zeros_like(t)], axis=1)
    tangent = np.stack([-1500 * np.sin(w * t), 800 * np.cos(w * t), np.zeros_like(t)], axis=1)
    heading = tangent / np.linalg.norm(tangent, axis=1, keepdims=True)
    yaw = np.arctan2(heading[:, 1], heading[:, 0])
    swing = math.radians(10) * np.sin(2 * math.pi * t)
    out: dict[str, np.ndarray] = {}
    base = example_centres()
    for name, p in base.items():
        local = np.broadcast_to(p, (n_rows, 3)).copy()
        if name[1:] in ("HUO", "RAO"):  # elbow and wrist swing about the shoulder (y axis)
            sh = base[name[0] + "CLO"]
            d = local - sh
            c, s = np.cos(swing), np.sin(swing)
            local = sh + np.stack([c * d[:, 0] + s * d[:, 2], d[:, 1],
                                   -s * d[:, 0] + c * d[:, 2]], axis=1)
        c, s = np.cos(yaw), np.sin(yaw)
        out[name] = root + np.stack([c * local[:, 0] - s * local[:, 1],
                                     s * local[:, 0] + c * local[:, 1], local[:, 2]], axis=1)
    return out, heading


def with_distractors(markers: np.ndarray, labels: list[str], prefix: str = ""
                     ) -> tuple[np.ndarray, list[str]]:
    """Add what real label lists carry: a subject prefix, ``*n`` placeholders, PiG outputs.

    Distractors are inserted between the quartets and the raw markers, never inside a
    quartet, so positional axis access stays right.
    """
    n_quartet_labels = 13 * 4
    rng = np.random.default_rng(7)
    extra = rng.normal(0, 500, size=(markers.shape[0], 3, 3))
    extra_labels = ["*12", "LHipAngles", "*13"]
    m = np.concatenate([markers[:, :n_quartet_labels], extra, markers[:, n_quartet_labels:]],
                       axis=1)
    lab = labels[:n_quartet_labels] + extra_labels + labels[n_quartet_labels:]
    return m, [prefix + s if not s.startswith("*") else s for s in lab]


def _png(path: Path, cam: int, counter: int, width: int, height: int) -> None:
    yy, xx = np.mgrid[0:height, 0:width]
    img = np.empty((height, width, 3), dtype=np.uint8)  # RGB
    img[..., 0] = (xx * 255 // max(width - 1, 1)).astype(np.uint8)
    img[..., 1] = (yy * 255 // max(height - 1, 1)).astype(np.uint8)
    img[..., 2] = (40 * cam + 3 * counter) % 256
    img[0, 0] = (cam, counter % 256, 200)
    cv2.imwrite(str(path), img[..., ::-1])


def make_tree(
    root: Path,
    n_frames: int = 6,
    width: int = WIDTH,
    height: int = HEIGHT,
    prefix: str = "S2:",
    image_prefix: str = "img_",
    first_counter: int = 1,
    n_background: int = 3,
) -> Path:
    """Write ``root/S2`` (HE-II flavour, Combo trial 1) and return ``root``."""
    s2 = root / "S2"
    for d in ("Calibration_Data", "Sync_Data", "Image_Data", "Mocap_Data", "Background"):
        (s2 / d).mkdir(parents=True, exist_ok=True)
    for i, cam in enumerate(CAMERAS):
        az = math.radians(45 + 90 * i)
        camera = Camera.look_at(
            cam, np.array([4 * math.cos(az), 4 * math.sin(az), 1.5]), np.array([0, 0, 1.0]),
            width, height, fx=765, fy=764, cx=(width - 1) / 2, cy=(height - 1) / 2,
            dist=np.array([-0.02, 0.01, 0.0, 0.0, 0.0]),
        )
        write_cal(s2 / "Calibration_Data" / f"{cam}.cal", camera.to_cal())
        write_ofs(s2 / "Sync_Data" / f"Combo_1_({cam}).ofs", OffsetFile(1.0, 1.0, 2.0))
        img_dir = s2 / "Image_Data" / f"Combo_1_({cam})"
        img_dir.mkdir(exist_ok=True)
        for k in range(n_frames):
            c = first_counter + k
            _png(img_dir / f"{image_prefix}{c:04d}.png", i + 1, c, width, height)
        bg_dir = s2 / "Background" / f"Background_1_({cam})"
        bg_dir.mkdir(exist_ok=True)
        for k in range(n_background):
            _png(bg_dir / f"img_{k + 1:04d}.png", i + 1, 100 + k, width, height)
    n_rows = 2 * n_frames + 2
    centres, heading = walking_centres(n_rows)
    markers, labels = with_distractors(*pig_markers(centres, heading), prefix=prefix)
    write_mocap_mat(s2 / "Mocap_Data" / "Combo_1.mat", markers, labels)
    (s2 / "Mocap_Data" / "Combo_1.c3d").write_bytes(b"")
    static, static_labels = pig_markers(example_centres(), np.array([1.0, 0.0, 0.0]))
    static = np.repeat(static, 5, axis=0)
    write_mocap_mat(s2 / "Mocap_Data" / "Static.mat", static, [prefix + s for s in static_labels])
    (s2 / "Mocap_Data" / "Static.c3d").write_bytes(b"")
    write_mp(s2 / "Mocap_Data" / "S2.mp", MP_VALUES)
    return root
