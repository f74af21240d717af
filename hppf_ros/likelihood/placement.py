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

"""Measurement points placed on the parts and projected into every camera, in one pass.

``BodyLikelihood._points`` turns each part's local points into world points (three
multiply-adds per component on ``(P, K, N)`` arrays) and projects them with
:func:`hppf_ros.camera.model.project_all` (~30 array operations on ``(C, P K N)``
arrays): several times a frame, with most of the time in the passes over memory and the
calls' fixed cost. :func:`place_and_project` computes the same ``uv`` and ``valid`` in one
compiled loop, threaded over particles, bit for bit (``test_likelihood_placement``): the
world point as the NumPy path rounds it, the rotation into each camera as the fma chain
BLAS computes for ``project_all``'s product, then its pinhole and plumb_bob steps in their
order and dtype. Cameras it does not cover (one camera, skew, other distortion models,
cameras that differ in kind) return None and the caller takes the NumPy path.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.camera.model import MIN_DEPTH_M, PLUMB_BOB
from hppf_ros.likelihood.jit import compile_parallel, fma, n_chunks, prange


def _placement_loops(rot: np.ndarray, org: np.ndarray, local: np.ndarray, ids: np.ndarray,
                     n_pts: int, cam_r: np.ndarray, cam_t: np.ndarray, cam_k: np.ndarray,
                     cam_f: np.ndarray, distort: bool, consts: np.ndarray, uv: np.ndarray,
                     valid: np.ndarray, chunks: int) -> None:
    """World points of parts ``ids`` and their pixels in every camera (see module doc).

    ``rot (P, 10, 3, 3)``, ``org (P, 10, 3)`` part frames; ``local (10, 3, N)`` the
    part-frame points, the first ``n_pts`` used; per camera ``cam_r`` the rows of R,
    ``cam_t`` t, ``cam_k`` (k1, k2, p1, p2, k3), ``cam_f`` (fx, fy, cx, cy); ``consts``:
    least depth, NaN, 1, 2 in the points' dtype. Writes ``uv (C, P, K, n_pts, 2)``,
    ``valid (C, P, K, n_pts)``.
    """
    n_part, n_k, n_cam = rot.shape[0], ids.shape[0], cam_r.shape[0]
    rows = n_part * n_k
    min_depth, nan, one, two = consts[0], consts[1], consts[2], consts[3]
    for chunk in prange(chunks):
        for row in range(chunk * rows // chunks, (chunk + 1) * rows // chunks):
            p = row // n_k
            k = row % n_k
            part = ids[k]
            for n in range(n_pts):
                l0, l1, l2 = local[part, 0, n], local[part, 1, n], local[part, 2, n]
                wx = rot[p, part, 0, 0] * l0
                wx += rot[p, part, 0, 1] * l1
                wx += rot[p, part, 0, 2] * l2
                wx += org[p, part, 0]
                wy = rot[p, part, 1, 0] * l0
                wy += rot[p, part, 1, 1] * l1
                wy += rot[p, part, 1, 2] * l2
                wy += org[p, part, 1]
                wz = rot[p, part, 2, 0] * l0
                wz += rot[p, part, 2, 1] * l1
                wz += rot[p, part, 2, 2] * l2
                wz += org[p, part, 2]
                for c in range(n_cam):
                    x = fma(cam_r[c, 0, 2], wz, fma(cam_r[c, 0, 1], wy, cam_r[c, 0, 0] * wx))
                    y = fma(cam_r[c, 1, 2], wz, fma(cam_r[c, 1, 1], wy, cam_r[c, 1, 0] * wx))
                    z = fma(cam_r[c, 2, 2], wz, fma(cam_r[c, 2, 1], wy, cam_r[c, 2, 0] * wx))
                    x += cam_t[c, 0]
                    y += cam_t[c, 1]
                    z += cam_t[c, 2]
                    ok = z > min_depth
                    if not ok:
                        z = nan
                    x /= z
                    y /= z
                    if distort:
                        a2 = x * x
                        b2 = y * y
                        ab = x * y
                        r2 = a2 + b2
                        radial = r2 * cam_k[c, 4]
                        radial += cam_k[c, 1]
                        radial *= r2
                        radial += cam_k[c, 0]
                        radial *= r2
                        radial += one
                        a2 *= two
                        a2 += r2
                        b2 *= two
                        b2 += r2
                        ab *= two
                        x *= radial
                        x += ab * cam_k[c, 2]
                        x += a2 * cam_k[c, 3]
                        y *= radial
                        y += b2 * cam_k[c, 2]
                        y += ab * cam_k[c, 3]
                    x *= cam_f[c, 0]
                    x += cam_f[c, 2]
                    y *= cam_f[c, 1]
                    y += cam_f[c, 3]
                    uv[c, p, k, n, 0] = x
                    uv[c, p, k, n, 1] = y
                    valid[c, p, k, n] = ok


_placement_kernel = compile_parallel(_placement_loops)


def covers(cameras: Sequence[Camera]) -> bool:
    """Whether :func:`place_and_project` projects as ``project_all`` does for ``cameras``.

    Its batched path only: two or more cameras, no skew, all plumb_bob or all undistorted.
    """
    cams = list(cameras)
    kinds = {(c.distorted and c.distortion_model, c.skew != 0.0) for c in cams}
    return (_placement_kernel is not None and len(cams) >= 2 and len(kinds) == 1
            and next(iter(kinds)) in ((False, False), (PLUMB_BOB, False)))


def place_and_project(rotations: np.ndarray, origins: np.ndarray, local: np.ndarray,
                      ids: np.ndarray, n_points: int, cameras: Sequence[Camera]
                      ) -> tuple[np.ndarray, np.ndarray] | None:
    """``(uv (C, P, K, n_points, 2), valid (C, P, K, n_points))`` of parts ``ids``, or None.

    ``rotations (P, 10, 3, 3)``, ``origins (P, 10, 3)`` the part frames (m), ``local (10, 3,
    N)`` the part-frame points (m), the first ``n_points`` of each part taken; all in one
    float dtype. None when :func:`covers` is False for ``cameras``.
    """
    if not covers(cameras):
        return None
    dt = rotations.dtype
    tp = dt.type
    cams = list(cameras)
    n_cam, n_part, n_k = len(cams), rotations.shape[0], len(ids)
    cam_r = np.stack([c._RT[tp].T for c in cams]).astype(dt)
    cam_t = np.stack([c._tt[tp] for c in cams]).astype(dt)
    distort = bool(cams[0].distorted)
    cam_k = np.array([c._k[:5] if distort else (0.0,) * 5 for c in cams], dtype=dt)
    cam_f = np.array([[c.fx, c.fy, c.cx, c.cy] for c in cams], dtype=dt)
    consts = np.array([MIN_DEPTH_M, np.nan, 1.0, 2.0], dtype=dt)
    uv = np.empty((n_cam, n_part, n_k, n_points, 2), dt)
    valid = np.empty((n_cam, n_part, n_k, n_points), bool)
    _placement_kernel(np.ascontiguousarray(rotations), np.ascontiguousarray(origins, dt),
                      np.ascontiguousarray(local, dt), np.asarray(ids, dtype=np.intp),
                      int(n_points), cam_r, cam_t, cam_k, cam_f, distort, consts, uv, valid,
                      n_chunks(n_part * n_k, n_part))
    return uv, valid
