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

"""The calibrated pinhole camera with plumb_bob, rational_polynomial or equidistant distortion.

One ``Camera`` serves the tracker's hot loop (``project`` on 10^5-10^6 points per frame), the
synthetic renderer (``pixel_rays``) and the ROS layer (``K``, ``dist``, pose). The projection is
the HumanEva toolbox's ``project2d`` -> Bouguet ``project_points2`` (humaneva.md 2.2), which is
OpenCV's / ROS ``plumb_bob`` model plus the Bouguet skew ``alpha_c`` (``K[0, 1] = skew * fx``).
Cameras of real rigs may instead carry ROS's ``rational_polynomial`` (OpenCV's 8-coefficient
model, k1 k2 p1 p2 k3 k4 k5 k6) or ``equidistant`` (OpenCV's fisheye model, k1..k4 on the
angle of incidence) calibration; both are projected as OpenCV does (``cv2.projectPoints``,
``cv2.fisheye.projectPoints``), with the same skew. Lengths in metres.

Conventions: world frame right-handed, z up, metres. ``Xc = R @ X + t`` maps a world point to
the camera's optical frame (z forward, x right, y down). Pixel coordinates are 0-based with
(0, 0) the centre of the upper-left pixel (Bouguet's convention), so ``uv`` indexes a NumPy image
as ``image[round(v), round(u)]``.
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Sequence

import numpy as np

from hppf_ros.camera.cal import CalData, CalibrationError, read_cal

__all__ = [
    "DISTORTION_MODELS",
    "EQUIDISTANT",
    "MIN_DEPTH_M",
    "PLUMB_BOB",
    "RATIONAL_POLYNOMIAL",
    "Camera",
    "orthonormalise_rotation",
    "project_all",
    "rotation_matrix",
    "rotation_vector",
]

#: Points closer to the image plane than this (or behind it) are not projected (``valid`` False).
MIN_DEPTH_M = 1e-6

#: Fixed-point iterations of the toolbox's ``comp_distortion_oulu`` inverse.
UNDISTORT_ITERATIONS = 20

PLUMB_BOB = "plumb_bob"
RATIONAL_POLYNOMIAL = "rational_polynomial"
EQUIDISTANT = "equidistant"
#: Distortion model name (ROS ``CameraInfo.distortion_model``) -> number of coefficients.
DISTORTION_MODELS: dict[str, int] = {PLUMB_BOB: 5, RATIONAL_POLYNOMIAL: 8, EQUIDISTANT: 4}

_ORTHONORMAL_TOL = 1e-6


def rotation_vector(R: np.ndarray) -> np.ndarray:
    """Bouguet ``rodrigues(matrix)``: the rotation vector (rad) of the nearest rotation to ``R``.

    Like the toolbox, ``R`` is first replaced by ``U @ V.T`` of its SVD; near theta = pi the
    toolbox's sign rule ``[1, sgn(R12), sgn(R13)]`` is used (humaneva.md 2.2 step 1). That rule
    assumes the axis's x component is not ~0; where it is, the rule gives a wrong rotation, so
    there (only) the axis is taken from the largest diagonal entry of ``(R + I) / 2`` instead.
    """
    U, _, Vt = np.linalg.svd(np.asarray(R, dtype=np.float64))
    Rm = U @ Vt
    tr = (np.trace(Rm) - 1.0) / 2.0
    theta = math.acos(min(1.0, max(-1.0, tr)))
    s = math.sin(theta)
    if s >= 1e-5:
        om1 = np.array([Rm[2, 1] - Rm[1, 2], Rm[0, 2] - Rm[2, 0], Rm[1, 0] - Rm[0, 1]])
        return theta / (2.0 * s) * om1
    if tr > 0:
        return np.zeros(3)
    mag = np.sqrt(np.clip((np.diag(Rm) + 1.0) / 2.0, 0.0, None))
    sgn = np.array([1.0, 1.0 if Rm[0, 1] >= 0 else -1.0, 1.0 if Rm[0, 2] >= 0 else -1.0])
    om = theta * mag * sgn
    if np.max(np.abs(rotation_matrix(om) - Rm)) <= 1e-4:
        return om
    M = (Rm + np.eye(3)) / 2.0  # = w w^T at theta = pi
    i = int(np.argmax(np.diag(M)))
    w = M[i] / math.sqrt(M[i, i])
    return theta * w / np.linalg.norm(w)


def rotation_matrix(om: np.ndarray) -> np.ndarray:
    """Bouguet ``rodrigues(vector)``: the rotation matrix of rotation vector ``om`` (rad)."""
    om = np.asarray(om, dtype=np.float64).reshape(3)
    theta = float(np.linalg.norm(om))
    if theta < np.finfo(np.float64).eps:
        return np.eye(3)
    w = om / theta
    wx = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    c, s = math.cos(theta), math.sin(theta)
    return c * np.eye(3) + s * wx + (1.0 - c) * np.outer(w, w)


def orthonormalise_rotation(R: np.ndarray) -> np.ndarray:
    """The rotation the toolbox actually projects with: ``rodrigues(rodrigues(R))``.

    ``.cal`` files hold R rounded to 6 decimals; the toolbox never uses it directly (it keeps
    ``omc = rodrigues(R)``), so neither do we, for bit-level agreement with its projections.
    """
    return rotation_matrix(rotation_vector(R))


def _check_rotation(R: np.ndarray, where: str, tol: float) -> None:
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    det = float(np.linalg.det(R))
    if err > tol or det <= 0:
        raise CalibrationError(
            f"{where}: R is not a rotation (max |R^T R - I| = {err:.3g}, det = {det:.6g}; "
            f"expected orthonormal within {tol:g} with det +1)"
        )


def _as_float_points(points: object, last: int, where: str) -> np.ndarray:
    """``points`` as an array with trailing size ``last``: float32 kept, anything else float64."""
    p = np.asarray(points)
    if p.dtype != np.float32:
        p = p.astype(np.float64, copy=False)
    if p.ndim == 0 or p.shape[-1] != last:
        raise ValueError(f"{where}: expected an array of shape (..., {last}), got {p.shape}")
    return p


def _distort(a: np.ndarray, b: np.ndarray, k: tuple) -> tuple[np.ndarray, np.ndarray]:
    """plumb_bob distortion of normalised (a, b) in place; ``k`` = (k1, k2, p1, p2, k3).

    The coefficients are Python floats (one camera) or ``(C, 1)`` arrays of the points'
    dtype (:func:`project_all`): the same float32 (or float64) operations either way.
    """
    k1, k2, p1, p2, k3 = k
    a2 = a * a
    b2 = b * b
    ab = a * b
    r2 = a2 + b2
    radial = r2 * k3
    radial += k2
    radial *= r2
    radial += k1
    radial *= r2
    radial += 1.0
    # dx = 2 p1 a b + p2 (r2 + 2 a^2); dy = p1 (r2 + 2 b^2) + 2 p2 a b
    a2 *= 2.0
    a2 += r2
    b2 *= 2.0
    b2 += r2
    ab *= 2.0
    a *= radial
    a += ab * p1
    a += a2 * p2
    b *= radial
    b += b2 * p1
    b += ab * p2
    return a, b


def _distort_rational(a: np.ndarray, b: np.ndarray, k: tuple) -> tuple[np.ndarray, np.ndarray]:
    """Rational-polynomial distortion of normalised (a, b); ``k`` = (k1, k2, p1, p2, k3..k6).

    OpenCV's 8-coefficient model: the plumb_bob radial factor divided by
    ``1 + k4 r^2 + k5 r^4 + k6 r^6``. Coefficients as in :func:`_distort`.
    """
    k1, k2, p1, p2, k3, k4, k5, k6 = k
    r2 = a * a + b * b
    radial = (1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    ab2 = 2.0 * a * b
    xd = a * radial + p1 * ab2 + p2 * (r2 + 2.0 * a * a)
    yd = b * radial + p1 * (r2 + 2.0 * b * b) + p2 * ab2
    return xd, yd


def _distort_equidistant(a: np.ndarray, b: np.ndarray, k: tuple
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Equidistant (fisheye) distortion of normalised (a, b); ``k`` = (k1, k2, k3, k4).

    OpenCV's fisheye model: the angle of incidence ``theta = atan(r)`` becomes
    ``theta (1 + k1 theta^2 + k2 theta^4 + k3 theta^6 + k4 theta^8)`` at the same azimuth.
    On the axis (r = 0) the scale is its limit, 1.
    """
    k1, k2, k3, k4 = k
    r = np.sqrt(a * a + b * b)
    theta = np.arctan(r)
    t2 = theta * theta
    theta_d = theta * (1.0 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4))))
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(r > 0, theta_d / np.where(r > 0, r, 1.0), 1.0).astype(a.dtype, copy=False)
    return a * scale, b * scale


#: Distortion model name -> the function that applies it to normalised coordinates.
_DISTORT = {PLUMB_BOB: _distort, RATIONAL_POLYNOMIAL: _distort_rational,
            EQUIDISTANT: _distort_equidistant}


def _undistort_iterative(xd: np.ndarray, yd: np.ndarray, model: str, k: tuple
                         ) -> tuple[np.ndarray, np.ndarray]:
    """Undistorted normalised (x, y) of distorted (xd, yd) for ``model``.

    plumb_bob and rational_polynomial: the toolbox's (and ``cv2.undistortPoints``')
    fixed-point iteration ``x = (xd - delta(x)) / radial(x)`` from ``x = xd``; equidistant:
    Newton's method on ``theta_d(theta)`` (as ``cv2.fisheye.undistortPoints``), then
    ``r = tan(theta)``.
    """
    if model == EQUIDISTANT:
        k1, k2, k3, k4 = k
        rd = np.sqrt(xd * xd + yd * yd)
        theta = rd.copy()
        for _ in range(UNDISTORT_ITERATIONS):
            t2 = theta * theta
            f = theta * (1 + t2 * (k1 + t2 * (k2 + t2 * (k3 + t2 * k4)))) - rd
            df = 1 + t2 * (3 * k1 + t2 * (5 * k2 + t2 * (7 * k3 + t2 * 9 * k4)))
            theta = theta - f / df
        with np.errstate(divide="ignore", invalid="ignore"):
            scale = np.where(rd > 0, np.tan(theta) / np.where(rd > 0, rd, 1.0), 1.0)
        return xd * scale, yd * scale
    k1, k2, p1, p2, k3 = k[:5]
    k4, k5, k6 = k[5:] if model == RATIONAL_POLYNOMIAL else (0.0, 0.0, 0.0)
    x, y = xd.copy(), yd.copy()
    for _ in range(UNDISTORT_ITERATIONS):
        r2 = x * x + y * y
        radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
        if model == RATIONAL_POLYNOMIAL:
            radial = radial / (1.0 + r2 * (k4 + r2 * (k5 + r2 * k6)))
        dx = 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
        dy = p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        x = (xd - dx) / radial
        y = (yd - dy) / radial
    return x, y


@dataclasses.dataclass(frozen=True, eq=False)
class Camera:
    """A calibrated camera: intrinsics, distortion and world->camera pose (metres).

    ``skew`` is Bouguet's ``alpha_c`` (dimensionless, ``K[0, 1] = skew * fx``); ``dist`` the
    coefficients of ``distortion_model`` in ROS / OpenCV order: plumb_bob (k1, k2, p1, p2,
    k3), rational_polynomial (k1, k2, p1, p2, k3, k4, k5, k6) or equidistant (k1, k2, k3,
    k4); ``R`` (3, 3) and ``t`` (3,) map world metres to the optical frame,
    ``Xc = R @ X + t``. ``width`` x ``height`` is the image size in pixels.
    Arrays are stored read-only float64; fx, fy, cx, cy, skew as Python floats (so float32
    inputs stay float32 under NumPy 2 promotion).
    """

    name: str
    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    skew: float
    dist: np.ndarray
    R: np.ndarray
    t: np.ndarray
    distortion_model: str = PLUMB_BOB

    def __post_init__(self) -> None:
        where = f"camera {self.name!r}"
        if self.distortion_model not in DISTORTION_MODELS:
            raise CalibrationError(
                f"{where}: distortion_model {self.distortion_model!r} is not one of "
                f"{', '.join(DISTORTION_MODELS)}")
        n_dist = DISTORTION_MODELS[self.distortion_model]
        for field in ("width", "height"):
            value = getattr(self, field)
            if int(value) != value or int(value) <= 0:
                raise CalibrationError(f"{where}: {field} must be a positive integer, got {value}")
            object.__setattr__(self, field, int(value))
        for field in ("fx", "fy", "cx", "cy", "skew"):
            value = float(getattr(self, field))
            if not math.isfinite(value):
                raise CalibrationError(f"{where}: {field} must be finite, got {value}")
            object.__setattr__(self, field, value)
        if self.fx <= 0 or self.fy <= 0:
            raise CalibrationError(
                f"{where}: focal lengths must be positive, got fx={self.fx}, fy={self.fy}"
            )
        dist = np.zeros(n_dist) if self.dist is None else self.dist
        arrays = (("dist", dist, (n_dist,)), ("R", self.R, (3, 3)), ("t", self.t, (3,)))
        for field, value, shape in arrays:
            arr = np.array(value, dtype=np.float64)
            if arr.shape != shape or not np.all(np.isfinite(arr)):
                raise CalibrationError(
                    f"{where}: {field} must be finite of shape {shape}, "
                    f"got {arr.shape} {arr.tolist()}"
                )
            arr.flags.writeable = False
            object.__setattr__(self, field, arr)
        _check_rotation(self.R, where, _ORTHONORMAL_TOL)
        # Hot-loop caches: float32 copies of the pose, and Python-float coefficients.
        r32 = self.R.astype(np.float32)
        r32.flags.writeable = False
        t32 = self.t.astype(np.float32)
        t32.flags.writeable = False
        object.__setattr__(self, "_RT", {np.float64: self.R.T, np.float32: r32.T})
        object.__setattr__(self, "_tt", {np.float64: self.t, np.float32: t32})
        object.__setattr__(self, "_k", tuple(float(k) for k in self.dist))
        object.__setattr__(self, "_distorted", bool(np.any(self.dist != 0)))

    # ---- construction -------------------------------------------------------------------

    @classmethod
    def from_cal(
        cls, cal_or_path: CalData | str | os.PathLike[str], name: str, width: int, height: int
    ) -> Camera:
        """The camera of a HumanEva ``.cal`` file (or its ``CalData``), as the toolbox sees it.

        R is orthonormalised exactly as the toolbox does (``rodrigues`` there and back) and
        T converted from mm to metres. ``.cal`` files carry no image size, hence width/height.
        """
        cal = cal_or_path if isinstance(cal_or_path, CalData) else read_cal(cal_or_path)
        _check_rotation(cal.R, cal.source or f"camera {name!r}", 1e-3)
        return cls(
            name=name, width=width, height=height,
            fx=float(cal.fc[0]), fy=float(cal.fc[1]), cx=float(cal.cc[0]), cy=float(cal.cc[1]),
            skew=cal.alpha_c, dist=cal.kc, R=orthonormalise_rotation(cal.R), t=cal.T / 1000.0,
        )

    def to_cal(self) -> CalData:
        """The ``.cal`` numbers of this camera (translation in mm); plumb_bob only."""
        if self.distortion_model != PLUMB_BOB:
            raise CalibrationError(f"camera {self.name!r}: a .cal file holds plumb_bob "
                                   f"distortion, not {self.distortion_model}")
        return CalData(
            fc=[self.fx, self.fy], cc=[self.cx, self.cy], alpha_c=self.skew, kc=self.dist,
            R=self.R, T=self.t * 1000.0, source=f"camera {self.name!r}",
        )

    @classmethod
    def look_at(
        cls, name: str, centre_m: np.ndarray, target_m: np.ndarray, width: int, height: int,
        fx: float, fy: float, cx: float, cy: float, skew: float = 0.0,
        dist: np.ndarray | None = None,
    ) -> Camera:
        """A camera at ``centre_m`` looking at ``target_m`` with the image's down axis towards -z.

        humaneva.md 7.2: ``z_c = unit(target - C)``, ``x_c = unit(z_c x (0, 0, 1))``,
        ``y_c = z_c x x_c``; R has rows x_c, y_c, z_c and ``t = -R C``.
        """
        c = np.asarray(centre_m, dtype=np.float64).reshape(3)
        d = np.asarray(target_m, dtype=np.float64).reshape(3) - c
        nd = float(np.linalg.norm(d))
        if nd == 0:
            raise CalibrationError(f"camera {name!r}: look_at target equals the centre {c}")
        z = d / nd
        x = np.cross(z, [0.0, 0.0, 1.0])
        nx = float(np.linalg.norm(x))
        if nx < 1e-9:
            raise CalibrationError(
                f"camera {name!r}: look_at direction {z} is vertical; the image x axis is undefined"
            )
        x /= nx
        y = np.cross(z, x)
        R = np.stack([x, y, z])
        return cls(
            name=name, width=width, height=height, fx=fx, fy=fy, cx=cx, cy=cy, skew=skew,
            dist=np.zeros(5) if dist is None else dist, R=R, t=-R @ c,
        )

    # ---- derived quantities -------------------------------------------------------------

    @property
    def centre(self) -> np.ndarray:
        """Optical centre in the world frame, metres (``-R^T t``)."""
        return -self.R.T @ self.t

    @property
    def K(self) -> np.ndarray:  # noqa: N802 - the standard name of the intrinsic matrix
        """Intrinsic matrix ``[[fx, skew*fx, cx], [0, fy, cy], [0, 0, 1]]``."""
        return np.array(
            [[self.fx, self.skew * self.fx, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]]
        )

    @property
    def distorted(self) -> bool:
        """Whether any distortion coefficient is non-zero."""
        return self._distorted

    # ---- projection ---------------------------------------------------------------------

    def world_to_camera(self, points_m: np.ndarray) -> np.ndarray:
        """World points ``(..., 3)`` (m) in the optical frame ``(..., 3)``: ``R X + t``.

        float32 input is computed and returned in float32, anything else in float64.
        """
        p = _as_float_points(points_m, 3, f"camera {self.name!r}: world_to_camera")
        dt = p.dtype.type
        xc = p @ self._RT[dt]
        xc += self._tt[dt]
        return xc

    def project(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Project world points ``(..., 3)`` (m) to pixels: ``(uv (..., 2), valid (...))``.

        humaneva.md 2.2 steps 2-7 (plumb_bob + Bouguet skew). ``valid`` is False for points
        not in front of the camera (depth <= ``MIN_DEPTH_M``, or NaN); their ``uv`` is NaN.
        Points outside the field of view are still projected (``valid`` says nothing about the
        image bounds). float32 input is computed in float32 end to end.
        """
        p = _as_float_points(points_m, 3, f"camera {self.name!r}: project")
        dt = p.dtype.type
        lead = p.shape[:-1]
        # (3, M) layout: each coordinate is one contiguous row, which keeps the elementwise
        # passes below ~3x faster than on the interleaved (M, 3) layout.
        xc = self._RT[dt].T @ p.reshape(-1, 3).T
        xc += self._tt[dt][:, None]
        x, y, z = xc
        valid = z > MIN_DEPTH_M
        z = np.where(valid, z, dt(np.nan))  # NaN depth: invalid points project to NaN quietly
        x /= z
        y /= z
        xd, yd = self._distort(x, y)
        if self.skew != 0.0:
            u = yd * self.skew
            u += xd
        else:
            u = xd
        u *= self.fx
        u += self.cx
        yd *= self.fy
        yd += self.cy
        uv = np.stack([u, yd], axis=-1)
        return uv.reshape(lead + (2,)), valid.reshape(lead)

    def _distort(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Normalised (a, b) -> distorted normalised (xd, yd) (plumb_bob: a and b in place)."""
        if not self._distorted:
            return a, b
        if self.distortion_model == PLUMB_BOB:
            return _distort(a, b, self._k)
        dt = a.dtype.type
        return _DISTORT[self.distortion_model](a, b, tuple(dt(k) for k in self._k))

    def undistort_pixels(self, uv: np.ndarray) -> np.ndarray:
        """Pixels ``(..., 2)`` to undistorted normalised coordinates ``(..., 2)`` (x/z, y/z).

        The toolbox's inverse (``normalize`` / ``comp_distortion_oulu``): remove K and skew,
        then 20 iterations of ``_undistort_iterative`` for the camera's distortion model.
        Accurate near the image centre; far out with strong distortion it may not converge.
        """
        q = _as_float_points(uv, 2, f"camera {self.name!r}: undistort_pixels")
        yd = (q[..., 1] - self.cy) / self.fy
        xd = (q[..., 0] - self.cx) / self.fx - self.skew * yd
        out = np.empty(q.shape, dtype=q.dtype)
        if not self._distorted:
            out[..., 0] = xd
            out[..., 1] = yd
            return out
        x, y = _undistort_iterative(xd, yd, self.distortion_model, self._k)
        out[..., 0] = x
        out[..., 1] = y
        return out

    def pixel_rays(self, uv: np.ndarray) -> np.ndarray:
        """Unit viewing-ray directions ``(..., 3)`` in the world frame through pixels ``(..., 2)``.

        The ray of pixel uv starts at ``centre`` and passes through every world point that
        projects to uv (distortion undone with ``undistort_pixels``).
        """
        xy = self.undistort_pixels(uv)
        d = np.empty(xy.shape[:-1] + (3,), dtype=xy.dtype)
        d[..., :2] = xy
        d[..., 2] = 1.0
        d /= np.linalg.norm(d, axis=-1, keepdims=True)
        return d @ self._RT[d.dtype.type].T

    # ---- value semantics ----------------------------------------------------------------

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Camera):
            return NotImplemented
        return (
            (self.name, self.width, self.height, self.fx, self.fy, self.cx, self.cy, self.skew,
             self.distortion_model)
            == (other.name, other.width, other.height, other.fx, other.fy, other.cx, other.cy,
                other.skew, other.distortion_model)
            and np.array_equal(self.dist, other.dist)
            and np.array_equal(self.R, other.R)
            and np.array_equal(self.t, other.t)
        )

    def __hash__(self) -> int:
        return hash((self.name, self.width, self.height, self.fx, self.fy, self.cx, self.cy))


def project_all(cameras: Sequence[Camera], points_m: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """The same points in every camera: ``(uv (C, ..., 2), valid (C, ...))``.

    Equal, bit for bit, to stacking ``camera.project(points_m)`` over ``cameras``, but
    each step runs once on ``(C, M)`` arrays instead of once per camera: the likelihood
    projects a few thousand points per camera many times a frame, where the per-call
    overhead of NumPy's ~30 operations is most of the cost. Cameras that differ in whether
    they distort (and with which model) or have skew are projected one by one.
    """
    cams = list(cameras)
    if not cams:
        raise ValueError("project_all: no cameras")
    p = _as_float_points(points_m, 3, "project_all")
    kinds = {(c.distorted and c.distortion_model, c.skew != 0.0) for c in cams}
    if len(cams) == 1 or len(kinds) > 1:
        proj = [c.project(p) for c in cams]
        return np.stack([q[0] for q in proj]), np.stack([q[1] for q in proj])
    dt = p.dtype.type
    lead = p.shape[:-1]

    def per_cam(values: list[float]) -> np.ndarray:
        return np.array(values, dtype=dt).reshape(-1, 1)

    rot = np.stack([c._RT[dt].T for c in cams])              # (C, 3, 3), rows of R
    xc = rot @ p.reshape(-1, 3).T                             # (C, 3, M)
    xc += np.stack([c._tt[dt] for c in cams])[:, :, None]
    x, y, z = xc[:, 0], xc[:, 1], xc[:, 2]
    valid = z > MIN_DEPTH_M
    z = np.where(valid, z, dt(np.nan))
    x /= z
    y /= z
    if cams[0].distorted:
        model = cams[0].distortion_model
        coeffs = tuple(per_cam([c._k[i] for c in cams]) for i in range(DISTORTION_MODELS[model]))
        x, y = _DISTORT[model](x, y, coeffs)
    if cams[0].skew != 0.0:
        u = y * per_cam([c.skew for c in cams])
        u += x
    else:
        u = x
    u *= per_cam([c.fx for c in cams])
    u += per_cam([c.cx for c in cams])
    y *= per_cam([c.fy for c in cams])
    y += per_cam([c.cy for c in cams])
    uv = np.stack([u, y], axis=-1)
    return uv.reshape((len(cams),) + lead + (2,)), valid.reshape((len(cams),) + lead)
