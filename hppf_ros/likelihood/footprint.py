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

"""Projected part footprints: one convex quadrilateral per part, camera and particle.

Occlusion (which points of a part a nearer part hides) and the global likelihood (which
pixels the projected model covers) both need "is this image point inside the image of
part j?" for many points. Testing against the exact projected frustum (the convex hull of
two projected ellipses) is too costly for 10^5-10^6 points per frame, so each part's image
is approximated, per camera, by the quadrilateral that circumscribes it:

* the projected axis ends ``a'``, ``b'`` (pixels, with the camera's full distortion model);
* at each end, the rim points across the axis, ``end +/- h(w) w`` with ``w = unit(axis x
  ray)`` the 3D direction perpendicular to both the axis and the viewing ray and
  ``h(d) = sqrt((r x.d)^2 + (k r y.d)^2)`` the extent of the elliptical cross-section along
  ``d`` (``x``, ``y`` the part's local axes, ``r``, ``k r`` the semi-axes at that end);
* beyond each end, the rim point ``end -/+ h(e) e`` with ``e = ray x w`` (the axis as seen
  in the image): an end disc seen at an angle projects to an ellipse reaching that far
  beyond the end point, which keeps foreshortened parts (a forearm pointing at the
  camera) covered.

The corners are ``a' -/+ s_a - c_a`` and ``b' +/- s_b + c_b`` with ``s`` and ``c`` the image
offsets of those rim points. For a slim limb the quad is within a pixel of the exact
outline (the sides are tangent at single rim points); for a foreshortened one it errs on
the large side (the corners beyond the end ellipses). ``test/test_likelihood_footprint.py``
measures it against :func:`rasterise_parts`, the exact reference.

Point-in-quad tests use four half-plane lines per quad, ``l . (u, v, 1) > 0`` inside, which
turn into a few multiply-adds per point and quad.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import cv2
import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.camera.model import MIN_DEPTH_M, project_all
from hppf_ros.likelihood.jit import compile_loops, compile_parallel, n_chunks, prange, use_compiled
from hppf_ros.likelihood.placement import place_and_project
from hppf_ros.model.kinematics import BodyPose
from hppf_ros.model.shape import N_PARTS, BodyShape

_TINY = 1e-30


@dataclasses.dataclass(frozen=True)
class Footprints:
    """Part footprints of ``P`` particles in ``C`` cameras (pixels).

    Component-first layout (each component a contiguous ``(C, P, 10)`` array: cheap to
    build and to gather from):

    * ``depth (C, P, 10)``: optical-frame depth (m) of each part's centre (the z-buffer key
      of the paper's depth ordering), ``inf`` for parts not in front of the camera;
    * ``corners (2, 4, C, P, 10)``: ``[u or v][corner]``, corners a-, a+, b+, b-
      (counter-clockwise in ``(u, v)`` numbers; NaN for parts not in front);
    * ``lines (4, 3, C, P, 10)``: ``[edge][coefficient]`` half-planes, a point is inside iff
      ``l0 u + l1 v + l2 > 0`` for all four edges;
    * ``box (4, C, P, 10)``: the corners' bounds ``u0, v0, u1, v1``;
    * ``in_front (C, P, 10)``: both axis ends in front of the camera.
    """

    depth: np.ndarray
    corners: np.ndarray
    lines: np.ndarray
    box: np.ndarray
    in_front: np.ndarray

    def quads(self) -> np.ndarray:
        """Corners as ``(C, P, 10, 4, 2)`` (a copy), e.g. for ``cv2`` drawing."""
        return np.ascontiguousarray(self.corners.transpose(2, 3, 4, 1, 0))


def _dot(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> np.ndarray:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _cross(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _unit3(a: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
    inv = 1 / np.maximum(np.sqrt(_dot(a, a)), _TINY)
    return (a[0] * inv, a[1] * inv, a[2] * inv)


def footprints(pose: BodyPose, shape: BodyShape, cameras: Sequence[Camera],
               use_numba: bool | None = None) -> Footprints:
    """Footprints of every part of ``pose`` (``(P, 10, ...)`` arrays) in every camera.

    ``use_numba`` (None: when installed): the compiled loop (:func:`_footprint_loops`),
    the same float operations per element as the NumPy path (:func:`_footprints_numpy`),
    bit-identical (``test_likelihood_footprint``) at a fraction of its ~100 array passes.
    """
    if not cameras:
        raise ValueError("footprints: no cameras")
    if not use_compiled(use_numba, "footprints"):
        return _footprints_numpy(pose, shape, cameras)
    rot, org = pose.rotations, pose.origins
    dt = rot.dtype
    n_part = rot.shape[0]
    n_cam = len(cameras)
    lengths = shape.lengths.astype(dt)
    uv = _axis_ends_uv(rot, org, lengths, cameras)
    radii = np.stack([shape.radii[:, end] for end in (0, 1)])              # (2, 10)
    rx = radii.astype(dt)
    ry = (radii * shape.aspect[None]).astype(dt)
    per_cam = np.array([[*cam.centre, cam.fx, cam.fy, cam.skew, *cam.t] for cam in cameras]
                       ).astype(dt)                                          # (C, 9)
    rc = np.stack([cam.R for cam in cameras]).astype(dt)                     # (C, 3, 3)
    consts = np.array([_TINY, 1e-12, MIN_DEPTH_M, np.nan, np.inf, 1, 0], dt)
    grid = (n_cam, n_part, N_PARTS)
    depth = np.empty(grid, dt)
    corners = np.empty((2, 4) + grid, dt)
    lines = np.empty((4, 3) + grid, dt)
    box = np.empty((4,) + grid, dt)
    front = np.empty(grid, bool)
    _footprint_kernel(np.ascontiguousarray(rot), np.ascontiguousarray(org), lengths,
                      lengths / 2, rx, ry, per_cam, rc, uv, consts, depth, corners, lines, box,
                      front, n_chunks(n_part, n_part))
    return Footprints(depth=depth, corners=corners, lines=lines, box=box, in_front=front)


def _axis_ends_uv(rot: np.ndarray, org: np.ndarray, lengths: np.ndarray,
                  cameras: Sequence[Camera]) -> np.ndarray:
    """Pixels ``(C, P, 10, 2, 2)`` of every part's axis ends (``org``, ``org + L z``).

    As the points of a part frame at local ``(0, 0, 0)`` and ``(0, 0, L)``, placed and
    projected in one compiled pass (:mod:`~hppf_ros.likelihood.placement`; the same
    numbers: the zero terms add nothing) when it covers the cameras. One difference: a
    NaN rotation makes the start NaN too (``NaN * 0``), where ``org`` alone was finite;
    such a part's footprint is NaN either way (``test_likelihood_footprint``).
    """
    local = np.zeros((N_PARTS, 3, 2), rot.dtype)
    local[:, 2, 1] = lengths
    placed = place_and_project(rot, org, local, np.arange(N_PARTS), 2, cameras)
    if placed is not None:
        return placed[0]
    ends = np.stack([org, org + lengths[:, None] * rot[..., :, 2]], axis=2)
    return project_all(cameras, ends)[0].reshape(len(cameras), rot.shape[0], N_PARTS, 2, 2)


def _unit(x: float, y: float, z: float, tiny: float, one: float
          ) -> tuple[float, float, float]:
    """:func:`_unit3` of one vector (NumPy's ``maximum`` keeps a NaN norm)."""
    norm = np.sqrt(x * x + y * y + z * z)
    inv = one / (norm if (norm != norm or norm > tiny) else tiny)
    return x * inv, y * inv, z * inv


def _nan_min(a: float, b: float) -> float:
    """``np.minimum`` of two numbers: NaN if either is."""
    if a != a or b != b:
        return a + b
    return a if a < b else b


def _nan_max(a: float, b: float) -> float:
    """``np.maximum`` of two numbers: NaN if either is."""
    if a != a or b != b:
        return a + b
    return a if a > b else b


def _extent(rx: float, ry: float, x: float, y: float) -> float:
    """``sqrt((rx x)^2 + (ry y)^2)``: the elliptical section's extent along a direction."""
    t = rx * x
    t2 = ry * y
    return np.sqrt(t * t + t2 * t2)


def _pinhole(rc: np.ndarray, per_cam: np.ndarray, c: int, q: tuple[float, float, float],
             one: float) -> tuple[float, float, float]:
    """``(1 / z, x / z, y / z)`` of the world point ``q`` (m) in camera ``c``'s frame."""
    xc0 = rc[c, 0, 0] * q[0] + rc[c, 0, 1] * q[1] + rc[c, 0, 2] * q[2] + per_cam[c, 6]
    xc1 = rc[c, 1, 0] * q[0] + rc[c, 1, 1] * q[1] + rc[c, 1, 2] * q[2] + per_cam[c, 7]
    xc2 = rc[c, 2, 0] * q[0] + rc[c, 2, 1] * q[1] + rc[c, 2, 2] * q[2] + per_cam[c, 8]
    inv_z = one / xc2
    return inv_z, xc0 * inv_z, xc1 * inv_z


def _rim(per_cam: np.ndarray, c: int, end: tuple[float, float, float],
         vec: tuple[float, float, float], size: float) -> tuple[float, float]:
    """Image offset ``(du, dv)`` of the rim point ``size`` (m) along camera-frame ``vec``.

    The pinhole Jacobian at an axis end (``end = _pinhole(...)`` of it) applied to the 3D
    offset, as in :func:`_footprints_numpy`.
    """
    inv_z, xn, yn = end
    k = size * inv_z
    dx = (vec[0] - xn * vec[2]) * k
    dy = (vec[1] - yn * vec[2]) * k
    return per_cam[c, 3] * (dx + per_cam[c, 5] * dy), per_cam[c, 4] * dy


def _footprint_loops(rot: np.ndarray, org: np.ndarray, length: np.ndarray, half: np.ndarray,
                     rx: np.ndarray, ry: np.ndarray, per_cam: np.ndarray, rc: np.ndarray,
                     uv: np.ndarray, consts: np.ndarray, depth_out: np.ndarray,
                     corners: np.ndarray, lines: np.ndarray, box: np.ndarray,
                     front_out: np.ndarray, chunks: int) -> None:
    """The compiled form of :func:`_footprints_numpy`, one (particle, part, camera) at a time.

    Every expression is the NumPy path's, in its order and dtype (constants in ``consts``:
    tiny, the end-on threshold, the least depth, NaN, inf, 1, 0; ``per_cam`` rows: centre
    x y z, fx, fy, skew, t x y z); ``uv (C, P, 10, 2, 2)`` the projected axis ends.
    """
    n_cam, n_part, n_k = depth_out.shape
    tiny, end_on_eps, min_depth, nan, inf = consts[0], consts[1], consts[2], consts[3], consts[4]
    one, zero = consts[5], consts[6]
    rows = n_part * n_k
    # camera-major, so that consecutive iterations write consecutive output slots
    for chunk in prange(chunks):
        for cam_row in range(chunk * n_cam * rows // chunks, (chunk + 1) * n_cam * rows // chunks):
            c = cam_row // rows
            p = (cam_row % rows) // n_k
            k = cam_row % n_k
            z0, z1, z2 = rot[p, k, 0, 2], rot[p, k, 1, 2], rot[p, k, 2, 2]
            lx0, lx1, lx2 = rot[p, k, 0, 0], rot[p, k, 1, 0], rot[p, k, 2, 0]
            ly0, ly1, ly2 = rot[p, k, 0, 1], rot[p, k, 1, 1], rot[p, k, 2, 1]
            a = (org[p, k, 0], org[p, k, 1], org[p, k, 2])
            h, ln = half[k], length[k]
            m0, m1, m2 = a[0] + h * z0, a[1] + h * z1, a[2] + h * z2          # centre
            b = (a[0] + ln * z0, a[1] + ln * z1, a[2] + ln * z2)
            rel0 = m0 - per_cam[c, 0]
            rel1 = m1 - per_cam[c, 1]
            rel2 = m2 - per_cam[c, 2]
            ax0, ax1, ax2 = rc[c, 2, 0], rc[c, 2, 1], rc[c, 2, 2]
            depth = rel0 * ax0 + rel1 * ax1 + rel2 * ax2
            ray0, ray1, ray2 = _unit(rel0, rel1, rel2, tiny, one)
            w0 = z1 * ray2 - z2 * ray1
            w1 = z2 * ray0 - z0 * ray2
            w2 = z0 * ray1 - z1 * ray0
            if w0 * w0 + w1 * w1 + w2 * w2 < end_on_eps:
                w0 = ray1 * zero - ray2 * zero
                w1 = ray2 * one - ray0 * zero
                w2 = ray0 * zero - ray1 * one
            w0, w1, w2 = _unit(w0, w1, w2, tiny, one)
            e0 = ray1 * w2 - ray2 * w1
            e1 = ray2 * w0 - ray0 * w2
            e2 = ray0 * w1 - ray1 * w0
            sign = -one if e0 * z0 + e1 * z1 + e2 * z2 < zero else one
            e0, e1, e2 = e0 * sign, e1 * sign, e2 * sign
            w0, w1, w2 = w0 * sign, w1 * sign, w2 * sign
            xw = lx0 * w0 + lx1 * w1 + lx2 * w2
            yw = ly0 * w0 + ly1 * w1 + ly2 * w2
            xe = lx0 * e0 + lx1 * e1 + lx2 * e2
            ye = ly0 * e0 + ly1 * e1 + ly2 * e2
            wc = (rc[c, 0, 0] * w0 + rc[c, 0, 1] * w1 + rc[c, 0, 2] * w2,
                  rc[c, 1, 0] * w0 + rc[c, 1, 1] * w1 + rc[c, 1, 2] * w2,
                  rc[c, 2, 0] * w0 + rc[c, 2, 1] * w1 + rc[c, 2, 2] * w2)
            ec = (rc[c, 0, 0] * e0 + rc[c, 0, 1] * e1 + rc[c, 0, 2] * e2,
                  rc[c, 1, 0] * e0 + rc[c, 1, 1] * e1 + rc[c, 1, 2] * e2,
                  rc[c, 2, 0] * e0 + rc[c, 2, 1] * e1 + rc[c, 2, 2] * e2)
            # the section's extents across (hw) and along (cap) at each end, metres
            at_a = _pinhole(rc, per_cam, c, a, one)
            at_b = _pinhole(rc, per_cam, c, b, one)
            sa_u, sa_v = _rim(per_cam, c, at_a, wc, _extent(rx[0, k], ry[0, k], xw, yw))
            ca_u, ca_v = _rim(per_cam, c, at_a, ec, _extent(rx[0, k], ry[0, k], xe, ye))
            sb_u, sb_v = _rim(per_cam, c, at_b, wc, _extent(rx[1, k], ry[1, k], xw, yw))
            cb_u, cb_v = _rim(per_cam, c, at_b, ec, _extent(rx[1, k], ry[1, k], xe, ye))
            au, av = uv[c, p, k, 0, 0], uv[c, p, k, 0, 1]
            bu, bv = uv[c, p, k, 1, 0], uv[c, p, k, 1, 1]
            cu0, cu1 = au - sa_u - ca_u, au + sa_u - ca_u
            cu2, cu3 = bu + sb_u + cb_u, bu - sb_u + cb_u
            cv0, cv1 = av - sa_v - ca_v, av + sa_v - ca_v
            cv2, cv3 = bv + sb_v + cb_v, bv - sb_v + cb_v
            dz = h * (z0 * ax0 + z1 * ax1 + z2 * ax2)
            front = (depth - abs(dz)) > min_depth
            if not front:
                cu0 = cu1 = cu2 = cu3 = cv0 = cv1 = cv2 = cv3 = nan
            cus = (cu0, cu1, cu2, cu3)
            cvs = (cv0, cv1, cv2, cv3)
            for q in range(4):
                corners[0, q, c, p, k] = cus[q]
                corners[1, q, c, p, k] = cvs[q]
                du = cus[(q + 1) % 4] - cus[q]
                dv = cvs[(q + 1) % 4] - cvs[q]
                lines[q, 0, c, p, k] = -dv
                lines[q, 1, c, p, k] = du
                lines[q, 2, c, p, k] = dv * cus[q] - du * cvs[q]
            box[0, c, p, k] = _nan_min(_nan_min(_nan_min(cu0, cu1), cu2), cu3)
            box[1, c, p, k] = _nan_min(_nan_min(_nan_min(cv0, cv1), cv2), cv3)
            box[2, c, p, k] = _nan_max(_nan_max(_nan_max(cu0, cu1), cu2), cu3)
            box[3, c, p, k] = _nan_max(_nan_max(_nan_max(cv0, cv1), cv2), cv3)
            depth_out[c, p, k] = depth if front else inf
            front_out[c, p, k] = front


_unit = compile_loops(_unit) or _unit   # called by the compiled loop below
_nan_min = compile_loops(_nan_min) or _nan_min
_nan_max = compile_loops(_nan_max) or _nan_max
_rim = compile_loops(_rim) or _rim
_pinhole = compile_loops(_pinhole) or _pinhole
_extent = compile_loops(_extent) or _extent
_footprint_kernel = compile_parallel(_footprint_loops)


def _footprints_numpy(pose: BodyPose, shape: BodyShape, cameras: Sequence[Camera]
                      ) -> Footprints:
    """:func:`footprints` as NumPy array passes (the reference of the compiled loop).

    Batched over cameras, particles and parts, on per-component arrays (a reduction over
    a trailing axis of 3 is several times slower in NumPy than three multiply-adds). The
    axis ends are projected with ``Camera.project`` (distortion included); the rim points
    across the axis and beyond the ends are placed from them by the pinhole Jacobian at
    each end, which keeps the off-axis magnification (5 % at the border of a HumanEva
    image) that scaling the radii by ``f / depth`` would miss. The dtype of ``pose`` is
    kept.
    """
    rot, org = pose.rotations, pose.origins
    dt = rot.dtype
    if not cameras:
        raise ValueError("footprints: no cameras")
    n_part = rot.shape[0]
    n = n_part * N_PARTS
    # Flat per-component arrays: particles x parts on one axis of P * 10 (row vectors),
    # cameras on the other (column vectors). Broadcasting (C, 1) against (1, P * 10) keeps
    # NumPy's inner loops long; a trailing axis of 10 would make them ~10x slower.

    def comp(arr: np.ndarray, i: int) -> np.ndarray:
        return np.ascontiguousarray(arr[..., i]).reshape(1, n)

    def per_part(values: np.ndarray) -> np.ndarray:
        return np.tile(values.astype(dt), n_part).reshape(1, n)

    def per_cam(values: list[float] | np.ndarray) -> np.ndarray:
        return np.asarray(values, dtype=dt).reshape(-1, 1)

    z = tuple(comp(rot[..., 2], i) for i in range(3))
    lx = tuple(comp(rot[..., 0], i) for i in range(3))
    ly = tuple(comp(rot[..., 1], i) for i in range(3))
    a = tuple(comp(org, i) for i in range(3))
    length = per_part(shape.lengths)
    half = length / 2
    centre = tuple(a[i] + half * z[i] for i in range(3))
    b = tuple(a[i] + length * z[i] for i in range(3))
    cam_c = np.stack([cam.centre for cam in cameras])
    rc = np.stack([cam.R for cam in cameras])                   # (C, 3, 3)
    tc = np.stack([cam.t for cam in cameras])
    row = [tuple(per_cam(rc[:, r, i]) for i in range(3)) for r in range(3)]
    axis_c = row[2]                                             # optical axes
    rel = tuple(centre[i] - per_cam(cam_c[:, i]) for i in range(3))   # camera -> centre
    depth = _dot(rel, axis_c)                                   # (C, n)
    ray = _unit3(rel)
    across = _cross(z, ray)             # w: perpendicular to the axis and the ray
    # seen end-on (axis along the ray) any w perpendicular to the ray will do
    end_on = _dot(across, across) < 1e-12
    if np.any(end_on):
        other = _cross(ray, (np.ones_like(ray[0]), np.zeros_like(ray[0]), np.zeros_like(ray[0])))
        across = tuple(np.where(end_on, other[i], across[i]) for i in range(3))
    across = _unit3(across)
    along = _cross(ray, across)         # e: the axis direction as seen in the image
    # e along the axis (a -> b); turning w with it keeps e = ray x w, so that every quad
    # has the same orientation in the image
    sign = np.where(_dot(along, z) < 0, -1, 1).astype(dt)
    along = tuple(along[i] * sign for i in range(3))
    across = tuple(across[i] * sign for i in range(3))
    xw, yw = _dot(lx, across), _dot(ly, across)
    xe, ye = _dot(lx, along), _dot(ly, along)
    hw, cap = [], []
    for end in (0, 1):
        rx = per_part(shape.radii[:, end])
        ry = per_part(shape.radii[:, end] * shape.aspect)
        hw.append(np.sqrt((rx * xw) ** 2 + (ry * yw) ** 2))    # metres
        cap.append(np.sqrt((rx * xe) ** 2 + (ry * ye) ** 2))
    ends = np.stack([org, org + shape.lengths.astype(dt)[:, None] * rot[..., :, 2]], axis=2)
    uv = project_all(cameras, ends)[0].reshape(len(cameras), n, 2, 2)
    # image offsets of the rim points: the pinhole Jacobian at each end applied to the 3D
    # offsets (first order; lens distortion changes them by well under 1 %)
    w_c = tuple(_dot(row[r], across) for r in range(3))
    e_c = tuple(_dot(row[r], along) for r in range(3))
    fx = per_cam([cam.fx for cam in cameras])
    fy = per_cam([cam.fy for cam in cameras])
    skew = per_cam([cam.skew for cam in cameras])
    offsets = []
    for end, point in ((0, a), (1, b)):
        xc = tuple(_dot(row[r], point) + per_cam(tc[:, r]) for r in range(3))
        inv_z = 1 / xc[2]
        xn, yn = xc[0] * inv_z, xc[1] * inv_z
        for vec, size in ((w_c, hw[end]), (e_c, cap[end])):
            k = size * inv_z
            dx = (vec[0] - xn * vec[2]) * k
            dy = (vec[1] - yn * vec[2]) * k
            offsets.append((fx * (dx + skew * dy), fy * dy))
    (sa_u, sa_v), (ca_u, ca_v), (sb_u, sb_v), (cb_u, cb_v) = offsets
    a_u, a_v, b_u, b_v = uv[..., 0, 0], uv[..., 0, 1], uv[..., 1, 0], uv[..., 1, 1]
    # (w, e, ray) is right-handed and the image's (u, v, optical axis) too, so going
    # a-w, a+w, b+w, b-w is counter-clockwise in (u, v) numbers for every part
    corners = np.stack([
        a_u - sa_u - ca_u, a_u + sa_u - ca_u, b_u + sb_u + cb_u, b_u - sb_u + cb_u,
        a_v - sa_v - ca_v, a_v + sa_v - ca_v, b_v + sb_v + cb_v, b_v - sb_v + cb_v,
    ])                                                          # (8, C, n)
    dz = half * _dot(z, axis_c)
    front = (depth - np.abs(dz)) > MIN_DEPTH_M
    corners[:, ~front] = np.nan
    cu, cv = corners[:4], corners[4:]
    # Half-planes: for the edge p -> q of a counter-clockwise quad, cross(q - p, x - p) > 0
    # inside.
    du = np.roll(cu, -1, axis=0) - cu
    dv = np.roll(cv, -1, axis=0) - cv
    lines = np.stack([-dv, du, dv * cu - du * cv], axis=1)     # (4, 3, C, n)
    box = np.stack([cu.min(0), cv.min(0), cu.max(0), cv.max(0)])
    grid = (len(cameras), n_part, N_PARTS)
    return Footprints(
        depth=np.where(front, depth, dt.type(np.inf)).reshape(grid),
        corners=corners.reshape((2, 4) + grid),
        lines=lines.reshape((4, 3) + grid),
        box=box.reshape((4,) + grid),
        in_front=front.reshape(grid),
    )


def outline_polygons(pose: BodyPose, shape: BodyShape, camera: Camera,
                     per_ring: int = 48) -> np.ndarray:
    """Exact projected outlines, ``(P, 10, M, 2)`` pixels: points of both end rims, dense.

    A frustum is convex, so its image is the convex hull of its projected end ellipses
    (up to lens distortion between the sampled points); take ``cv2.convexHull`` of these.
    Used by :func:`rasterise_parts`, the reference the footprints are tested against.
    """
    theta = np.linspace(0, 2 * np.pi, per_ring, endpoint=False)
    c, s = np.cos(theta), np.sin(theta)
    local = np.empty((N_PARTS, 2 * per_ring, 3))
    for end in (0, 1):
        r = shape.radii[:, end, None]
        sl = slice(end * per_ring, (end + 1) * per_ring)
        local[:, sl, 0] = r * c
        local[:, sl, 1] = r * shape.aspect[:, None] * s
        local[:, sl, 2] = end * shape.lengths[:, None]
    rot = pose.rotations.astype(float)
    world = np.einsum("pkij,knj->pkni", rot, local) + pose.origins.astype(float)[:, :, None]
    uv, _ = camera.project(world)
    return uv


def rasterise_parts(pose: BodyPose, shape: BodyShape, camera: Camera,
                    parts: Sequence[int] | None = None, supersample: int = 5) -> np.ndarray:
    """Reference rasterisation: ``(P, H, W)`` uint8, part index + 1 per pixel, 0 = no part.

    Each part's exact outline (:func:`outline_polygons`, convex hull) is filled with
    ``cv2.fillConvexPoly``, nearest parts drawn last (painter's order by the depth of the
    part centres, the model's z-buffer). ``fillConvexPoly`` also fills every pixel its
    boundary touches, which at full resolution would grow a 15 px limb by a pixel; so the
    outlines are drawn on a canvas ``supersample`` (odd) times finer and each pixel takes
    its centre sub-pixel: the result is a point sample at the pixel centres (the
    convention of ``hppf_ros.observe.sampling``), grown by at most half a sub-pixel. A loop
    over particles and parts: for tests and overlays, not for the tracker's hot path.
    """
    polys = outline_polygons(pose, shape, camera)
    centres = (pose.origins.astype(float)
               + 0.5 * shape.lengths[:, None] * pose.rotations.astype(float)[..., :, 2])
    depth = camera.world_to_camera(centres)[..., 2]
    parts = range(N_PARTS) if parts is None else parts
    s = int(supersample)
    if s < 1 or s % 2 == 0:
        raise ValueError(f"rasterise_parts: supersample must be odd and >= 1, got {s}")
    frac_bits = 2
    out = np.zeros((polys.shape[0], camera.height, camera.width), np.uint8)
    canvas = np.zeros((camera.height * s, camera.width * s), np.uint8)
    for p in range(polys.shape[0]):
        canvas[:] = 0
        for k in sorted(parts, key=lambda j: -depth[p, j]):
            if not np.all(np.isfinite(polys[p, k])):
                continue
            hull = cv2.convexHull(polys[p, k].astype(np.float32))
            # sub-pixel centres are integers on the canvas: u -> s u + (s - 1) / 2
            fixed = np.round((hull * s + (s - 1) / 2) * (1 << frac_bits)).astype(np.int32)
            cv2.fillConvexPoly(canvas, fixed, int(k) + 1, lineType=cv2.LINE_8,
                               shift=frac_bits)
        out[p] = canvas[s // 2::s, s // 2::s]
    return out
