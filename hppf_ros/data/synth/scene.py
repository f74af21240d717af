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

"""The static capture room behind the subject: textured floor, walls and ceiling.

A flat background would make foreground segmentation trivial; HumanEva's lab has a
patterned floor, cluttered walls and equipment. Here the floor is a noisy checkerboard and
the walls carry value-noise texture and a few coloured panels, all drawn from a seeded
generator, and each camera's view of the empty room is ray cast once and reused as the
background of every frame and as the ``Background/`` frames.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hppf_ros.data.synth.render import CameraRays

ROOM_HEIGHT_M = 3.2
TILE_M = 0.5
_NOISE_GRID = 64


def value_noise(coords: np.ndarray, cell_m: float, table: np.ndarray) -> np.ndarray:
    """Smooth noise in [0, 1] at 2-D ``coords`` ``(N, 2)``: a random lattice, bilinear blend."""
    g = table.shape[0]
    s = coords / cell_m
    i0 = np.floor(s).astype(np.int64)
    f = s - i0
    f = f * f * (3.0 - 2.0 * f)          # smoothstep: no visible lattice creases
    x0, y0 = i0[:, 0] % g, i0[:, 1] % g
    x1, y1 = (x0 + 1) % g, (y0 + 1) % g
    fx, fy = f[:, 0], f[:, 1]
    top = table[x0, y0] * (1 - fx) + table[x1, y0] * fx
    bot = table[x0, y1] * (1 - fx) + table[x1, y1] * fx
    return top * (1 - fy) + bot * fy


@dataclasses.dataclass(frozen=True)
class Scene:
    """A square room ``[-half, half]^2 x [0, ROOM_HEIGHT_M]`` (m) with random textures."""

    half_size_m: float
    floor_colours: np.ndarray   # (2, 3) checker colours
    wall_colours: np.ndarray    # (4, 3) walls at +x, -x, +y, -y
    ceiling_colour: np.ndarray  # (3,)
    noise: np.ndarray           # (3, G, G) fine, coarse and wall noise lattices
    panels: np.ndarray          # (P, 6): wall id, centre along wall, centre z, half w, half h, hue
    panel_colours: np.ndarray   # (P, 3)

    @classmethod
    def sample(cls, half_size_m: float, rng: np.random.Generator) -> Scene:
        """A room of the given half size with textures drawn from ``rng``."""
        grey = rng.uniform(0.35, 0.55)
        floor = np.array([[grey, grey, grey * 0.95], [grey * 0.62, grey * 0.6, grey * 0.58]])
        floor += rng.normal(0.0, 0.02, floor.shape)
        walls = np.clip(rng.uniform(0.45, 0.8, (4, 1)) * rng.uniform(0.85, 1.0, (4, 3)), 0, 1)
        n_panels = 12
        panels = np.column_stack([
            rng.integers(0, 4, n_panels),
            rng.uniform(-0.8, 0.8, n_panels) * half_size_m,
            rng.uniform(0.9, 2.2, n_panels),
            rng.uniform(0.2, 0.7, n_panels),
            rng.uniform(0.15, 0.6, n_panels),
            rng.uniform(0.0, 1.0, n_panels),
        ])
        colours = rng.uniform(0.1, 0.9, (n_panels, 3))
        return cls(
            half_size_m=float(half_size_m),
            floor_colours=np.clip(floor, 0.0, 1.0),
            wall_colours=walls,
            ceiling_colour=np.array([0.8, 0.8, 0.78]),
            noise=rng.uniform(0.0, 1.0, (3, _NOISE_GRID, _NOISE_GRID)),
            panels=panels,
            panel_colours=colours,
        )

    def render(self, view: CameraRays) -> tuple[np.ndarray, np.ndarray]:
        """The empty room seen by ``view``: ``(rgb (H, W, 3) float in [0, 1], depth (H, W) m)``.

        ``depth`` is the distance along each pixel's unit ray, comparable with the body's.
        """
        o = view.origin
        if not (np.all(np.abs(o[:2]) < self.half_size_m) and 0.0 < o[2] < ROOM_HEIGHT_M):
            raise ValueError(
                f"camera {view.camera.name!r} at {o} is outside the room "
                f"(half size {self.half_size_m} m, height {ROOM_HEIGHT_M} m)"
            )
        d = view.rays.reshape(-1, 3)
        n = d.shape[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            cand = np.stack([
                np.where(d[:, 2] < 0, -o[2] / d[:, 2], np.inf),                       # floor
                np.where(d[:, 2] > 0, (ROOM_HEIGHT_M - o[2]) / d[:, 2], np.inf),      # ceiling
                np.where(d[:, 0] > 0, (self.half_size_m - o[0]) / d[:, 0], np.inf),   # +x
                np.where(d[:, 0] < 0, (-self.half_size_m - o[0]) / d[:, 0], np.inf),  # -x
                np.where(d[:, 1] > 0, (self.half_size_m - o[1]) / d[:, 1], np.inf),   # +y
                np.where(d[:, 1] < 0, (-self.half_size_m - o[1]) / d[:, 1], np.inf),  # -y
            ])
        surface = np.argmin(cand, axis=0)
        depth = cand[surface, np.arange(n)]
        p = o + depth[:, None] * d
        rgb = np.empty((n, 3))

        fl = surface == 0
        xy = p[fl, :2]
        checker = (np.floor(xy[:, 0] / TILE_M) + np.floor(xy[:, 1] / TILE_M)).astype(int) % 2
        tex = 0.8 + 0.25 * value_noise(xy, 0.06, self.noise[0]) \
            + 0.15 * value_noise(xy, 0.9, self.noise[1]) - 0.2
        rgb[fl] = self.floor_colours[checker] * tex[:, None]

        ce = surface == 1
        rgb[ce] = self.ceiling_colour * (0.9 + 0.1 * value_noise(p[ce, :2], 0.5, self.noise[1])
                                         )[:, None]

        for w in range(4):
            sel = surface == 2 + w
            along = p[sel, 1] if w < 2 else p[sel, 0]
            uv = np.column_stack([along, p[sel, 2]])
            tex = 0.75 + 0.3 * value_noise(uv, 0.08, self.noise[2]) \
                + 0.1 * value_noise(uv, 0.7, self.noise[1])
            col = self.wall_colours[w] * tex[:, None] * (0.92 if w % 2 else 1.0)
            for panel, pc in zip(self.panels, self.panel_colours, strict=True):
                if int(panel[0]) != w:
                    continue
                inside = (np.abs(along - panel[1]) < panel[3]) & (np.abs(p[sel, 2] - panel[2])
                                                                  < panel[4])
                col[inside] = pc * tex[inside, None]
            # a dark skirting board where the wall meets the floor
            col[p[sel, 2] < 0.12] *= 0.45
            rgb[sel] = col
        shape = view.rays.shape[:2]
        return np.clip(rgb, 0.0, 1.0).reshape(shape + (3,)), depth.reshape(shape)
