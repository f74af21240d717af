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


"""Where people stand: a coarse visual hull over a floor grid, from every camera's mask.

A voxel of the grid is *occupied* when every camera that sees it (its centre projects into
the image) has foreground there, and at least :data:`MIN_VIEWS` cameras see it. Columns of
occupied voxels are grouped into blobs on the floor (8-connected); a blob of an adult's
volume and height is a person. The voxel centres' pixels are projected once per camera
set (:class:`VoxelGrid`), so a frame costs one look-up per voxel and camera.

Why a hull rather than the occupancy of back-projected foreground: a point has to be on
every view's silhouette, so one camera's false foreground (a shadow, a reflection, a
flicker the background model lets through) adds nothing, where back-projected occupancy
adds it along the whole ray. The floor is the world plane ``z = 0`` (HumanEva and the
synthetic rooms), the volume the box of the cameras' ground positions.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import cv2
import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.observe import Observation, pixel_index

#: Cameras that must see a voxel for it to count, at most (fewer with fewer cameras): one
#: view constrains nothing in depth, and where only two views overlap, near the cameras,
#: their silhouette cones cross in a *ghost* blob as large as the person (measured on the
#: synthetic walk: two to four person-sized ghosts 2.1 m out from the centre while the
#: subject crossed it, with two views; none with three).
MIN_VIEWS = 3
#: Occupied voxels a floor column needs to be part of a blob (0.3 m of a 0.1 m grid).
MIN_COLUMN_VOXELS = 3


@dataclasses.dataclass(frozen=True)
class Blob:
    """One connected group of occupied floor columns.

    ``centre_m (2,)`` the occupancy-weighted centre on the floor (x, y, m); ``top_m`` the
    highest occupied point (m above the floor, refined to ``fine_step_m``);
    ``volume_m3`` the occupied volume; ``columns`` how many floor cells it covers.
    """

    centre_m: np.ndarray
    top_m: float
    volume_m3: float
    columns: int


class VoxelGrid:
    """The hull's voxels and their pixels in each camera (precomputed, fixed cameras).

    ``cell_m`` voxel edge (m), ``top_m`` the grid's height (m); the floor box is the
    cameras' ground positions' bounding box (the cameras ring the capture volume).
    """

    def __init__(self, cameras: Sequence[Camera], cell_m: float = 0.1,
                 top_m: float = 2.4) -> None:
        self.cameras = tuple(cameras)
        self.cell_m = float(cell_m)
        xy = np.array([c.centre[:2] for c in self.cameras])
        low, high = xy.min(0), xy.max(0)
        self.origin = low
        self.nx, self.ny = np.ceil((high - low) / cell_m).astype(int)
        self.nz = int(np.ceil(top_m / cell_m))
        xs = low[0] + (np.arange(self.nx) + 0.5) * cell_m
        ys = low[1] + (np.arange(self.ny) + 0.5) * cell_m
        zs = (np.arange(self.nz) + 0.5) * cell_m
        self.z_centres = zs
        grid = np.stack(np.meshgrid(xs, ys, zs, indexing="ij"), axis=-1).reshape(-1, 3)
        self._flat: list[np.ndarray] = []
        self._inside: list[np.ndarray] = []
        for cam in self.cameras:
            uv, ok = cam.project(grid.astype(np.float32))
            flat, inside = pixel_index(uv, (cam.height, cam.width), ok)
            self._flat.append(flat)
            self._inside.append(inside)
        self._seen = np.sum(self._inside, axis=0)
        self.min_views = min(MIN_VIEWS, len(self.cameras))

    @property
    def shape(self) -> tuple[int, int, int]:
        """``(nx, ny, nz)`` voxels."""
        return (int(self.nx), int(self.ny), self.nz)

    def occupied(self, masks: Sequence[np.ndarray]) -> np.ndarray:
        """``(nx, ny, nz)`` bool: voxels on every seeing camera's mask (``min_views`` +)."""
        hits = np.zeros(self._seen.shape, np.int16)
        for flat, inside, mask in zip(self._flat, self._inside, masks, strict=True):
            hits += inside & (np.ascontiguousarray(mask).ravel().take(flat) > 0)
        return ((self._seen >= self.min_views) & (hits == self._seen)).reshape(self.shape)

    def blobs(self, observations: Sequence[Observation], fine_step_m: float = 0.01
              ) -> list[Blob]:
        """Blobs of the hull of ``observations`` (camera order), largest volume first."""
        masks = [o.foreground for o in observations]
        occ = self.occupied(masks)
        counts = occ.sum(axis=2)
        n, labels = cv2.connectedComponents((counts >= MIN_COLUMN_VOXELS).astype(np.uint8),
                                            connectivity=8)
        out = []
        for label in range(1, n):
            cells = labels == label
            weight = counts * cells
            ix, iy = np.nonzero(cells)
            w = weight[ix, iy].astype(float)
            centre = self.origin + (np.array([ix @ w, iy @ w]) / w.sum() + 0.5) * self.cell_m
            top_voxel = int(np.max(np.nonzero(occ[cells].any(axis=0))[0]))
            top = self._fine_top(masks, ix, iy, occ[ix, iy, top_voxel], top_voxel,
                                 fine_step_m)
            out.append(Blob(centre, top, float(w.sum()) * self.cell_m ** 3, int(cells.sum())))
        return sorted(out, key=lambda b: -b.volume_m3)

    def _fine_top(self, masks: Sequence[np.ndarray], ix: np.ndarray, iy: np.ndarray,
                  at_top: np.ndarray, top_voxel: int, step_m: float) -> float:
        """Highest hull point (m) near the top voxel's columns, on a ``step_m`` lattice."""
        c = self.cell_m
        x0, y0 = self.origin + np.array([ix[at_top].min(), iy[at_top].min()]) * c - c
        x1, y1 = self.origin + np.array([ix[at_top].max(), iy[at_top].max()]) * c + 2 * c
        zs = np.arange((top_voxel - 1) * c, (top_voxel + 2) * c, step_m)
        pts = np.stack(np.meshgrid(np.arange(x0, x1, 2 * step_m), np.arange(y0, y1, 2 * step_m),
                                   zs, indexing="ij"), axis=-1)
        hits = np.zeros(pts.shape[:-1], np.int16)
        seen = np.zeros(pts.shape[:-1], np.int16)
        for cam, mask in zip(self.cameras, masks, strict=True):
            uv, ok = cam.project(pts.astype(np.float32))
            flat, inside = pixel_index(uv, mask.shape, ok)
            seen += inside
            hits += inside & (np.ascontiguousarray(mask).ravel().take(flat) > 0)
        inside_hull = ((seen >= self.min_views) & (hits == seen)).any(axis=(0, 1))
        if not inside_hull.any():
            return float((top_voxel + 1) * c)
        return float(zs[np.max(np.nonzero(inside_hull)[0])] + step_m / 2)
