"""Projected part footprints: one convex quadrilateral per part, camera and particle.

Occlusion (which points of a part a nearer part hides) and the global likelihood (which
pixels the projected model covers) both need "is this image point inside the image of
part j?" for many points. Testing against the exact projected frustum (the convex hull of
two projected ellipses) is too costly for 10^5-10^6 points per frame, so each part's image
is approximated, per camera, by the quadrilateral that circumscribes it:

* the projected axis ``a' -> b'`` (pixels, with the camera's full distortion model);
* at each end, the apparent half-width of the elliptical cross-section across the axis,
  ``sqrt((r x.w)^2 + (k r y.w)^2) * f / depth`` with ``w = unit(axis x ray)`` the 3D direction
  that is perpendicular to both the axis and the viewing ray (``x``, ``y`` the part's local
  axes, ``r``, ``k r`` the semi-axes at that end);
* at each end, the cap extension along the projected axis, the same formula with
  ``e = ray x w``: an end disc seen at an angle projects to an ellipse reaching that far
  beyond the end point, which keeps foreshortened parts (a forearm pointing at the
  camera) covered.

The quad's corners are ``a' - cap_a u -/+ hw_a n`` and ``b' + cap_b u -/+ hw_b n`` (``u`` the
unit projected axis, ``n`` its normal); for a slim limb it is within a pixel of the exact
outline, for a foreshortened one it errs on the large side (the corners beyond the end
ellipses). ``test/test_likelihood_footprint.py`` measures it against
:func:`rasterise_parts`, the exact reference.

Point-in-quad tests use four half-plane lines per quad, ``l . (u, v, 1) > 0`` inside, which
turn into a few multiply-adds per point and quad.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import cv2
import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.camera.model import MIN_DEPTH_M
from hppf_ros.model.kinematics import BodyPose
from hppf_ros.model.shape import N_PARTS, BodyShape

_TINY = 1e-30

#: Below this projected axis length (pixels) the axis direction is taken as image +u.
_MIN_AXIS_PX = 1e-3


@dataclasses.dataclass(frozen=True)
class Footprints:
    """Part footprints of ``P`` particles in ``C`` cameras (pixels).

    Component-first layout (each component a contiguous ``(C, P, 10)`` array: cheap to
    build and to gather from):

    * ``depth (C, P, 10)``: optical-frame depth (m) of each part's centre (the z-buffer key
      of the paper's depth ordering), ``inf`` for parts not in front of the camera;
    * ``corners (2, 4, C, P, 10)``: ``[u or v][corner]``, corners a-, b-, b+, a+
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


def footprints(pose: BodyPose, shape: BodyShape, cameras: Sequence[Camera]) -> Footprints:
    """Footprints of every part of ``pose`` (``(P, 10, ...)`` arrays) in every camera.

    Batched over cameras, particles and parts, on per-component ``(C, P, 10)`` arrays (a
    reduction over a trailing axis of 3 is several times slower in NumPy than three
    multiply-adds); only the projection of the axis ends loops over the cameras, through
    ``Camera.project`` and its distortion model. The dtype of ``pose`` is kept.
    """
    rot, org = pose.rotations, pose.origins
    dt = rot.dtype
    if not cameras:
        raise ValueError("footprints: no cameras")
    length = shape.lengths.astype(dt)
    ends = np.stack([org, org + length[:, None] * rot[..., :, 2]], axis=2)  # (P, 10, 2, 3)
    uv = np.stack([cam.project(ends)[0] for cam in cameras])   # (C, P, 10, 2, 2)
    # per-component views, camera axis first: (1, P, 10) or (C, 1, 1)
    z = tuple(rot[None, ..., i, 2] for i in range(3))
    lx = tuple(rot[None, ..., i, 0] for i in range(3))
    ly = tuple(rot[None, ..., i, 1] for i in range(3))
    half = length / 2
    centre = tuple(org[None, ..., i] + half * z[i] for i in range(3))
    cam_c = np.stack([cam.centre for cam in cameras]).astype(dt)
    cam_r = np.stack([cam.R[2] for cam in cameras]).astype(dt)    # optical axes (C, 3)
    cc = tuple(cam_c[:, i, None, None] for i in range(3))
    axis_c = tuple(cam_r[:, i, None, None] for i in range(3))
    fx = np.array([cam.fx for cam in cameras], dtype=dt)[:, None, None]
    rel = tuple(centre[i] - cc[i] for i in range(3))           # camera -> part centre
    depth = _dot(rel, axis_c)                                  # (C, P, 10)
    ray = _unit3(rel)
    across = _unit3(_cross(z, ray))     # w: perpendicular to the axis and the ray
    along = _cross(ray, across)          # e: the axis direction as seen in the image
    rx = shape.radii.astype(dt)                                # (10, 2) ends
    ry = rx * shape.aspect.astype(dt)[:, None]
    # depth of each end: centre depth -/+ half the axis' depth component
    dz = half * _dot(z, axis_c)
    scale = (fx / (depth - dz), fx / (depth + dz))             # px per metre at each end
    xw, yw = _dot(lx, across), _dot(ly, across)
    xe, ye = _dot(lx, along), _dot(ly, along)
    hw = [np.sqrt((rx[:, e] * xw) ** 2 + (ry[:, e] * yw) ** 2) * scale[e] for e in (0, 1)]
    cap = [np.sqrt((rx[:, e] * xe) ** 2 + (ry[:, e] * ye) ** 2) * scale[e] for e in (0, 1)]
    a_u, a_v, b_u, b_v = uv[..., 0, 0], uv[..., 0, 1], uv[..., 1, 0], uv[..., 1, 1]
    du, dv = b_u - a_u, b_v - a_v
    norm = np.sqrt(du * du + dv * dv)
    short = norm <= _MIN_AXIS_PX
    inv = 1 / np.where(short, 1, norm)
    uu = np.where(short, 1, du * inv)
    uvv = np.where(short, 0, dv * inv)
    # unit axis (uu, uvv), normal (-uvv, uu)
    au, av = a_u - cap[0] * uu, a_v - cap[0] * uvv
    bu, bv = b_u + cap[1] * uu, b_v + cap[1] * uvv
    corners_u = (au + hw[0] * uvv, bu + hw[1] * uvv, bu - hw[1] * uvv, au - hw[0] * uvv)
    corners_v = (av - hw[0] * uu, bv - hw[1] * uu, bv + hw[1] * uu, av + hw[0] * uu)
    front = (depth - np.abs(dz)) > MIN_DEPTH_M
    nan = dt.type(np.nan)
    corners_u = tuple(np.where(front, c, nan) for c in corners_u)
    corners_v = tuple(np.where(front, c, nan) for c in corners_v)
    # Half-planes: for the edge p -> q, cross(q - p, x - p) > 0 inside. With the normal
    # (-u_v, u_u) the corners a-, b-, b+, a+ always run counter-clockwise in (u, v)
    # numbers, so the sign is the same for every quad.
    lines = []
    for k in range(4):
        pu, pv = corners_u[k], corners_v[k]
        du, dv = corners_u[(k + 1) % 4] - pu, corners_v[(k + 1) % 4] - pv
        lines += [-dv, du, dv * pu - du * pv]
    box = [np.minimum(np.minimum(c[0], c[1]), np.minimum(c[2], c[3]))
           for c in (corners_u, corners_v)]
    box += [np.maximum(np.maximum(c[0], c[1]), np.maximum(c[2], c[3]))
            for c in (corners_u, corners_v)]
    grid = depth.shape
    return Footprints(
        depth=np.where(front, depth, dt.type(np.inf)),
        corners=np.stack(corners_u + corners_v).reshape((2, 4) + grid),
        lines=np.stack(lines).reshape((4, 3) + grid),
        box=np.stack(box),
        in_front=front,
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
                    parts: Sequence[int] | None = None, supersample: int = 4) -> np.ndarray:
    """Reference rasterisation: ``(P, H, W)`` uint8, part index + 1 per pixel, 0 = no part.

    Each part's exact outline (:func:`outline_polygons`, convex hull) is filled with
    ``cv2.fillConvexPoly``, nearest parts drawn last (painter's order by the depth of the
    part centres, the model's z-buffer). ``fillConvexPoly`` also fills every pixel its
    boundary touches, which at full resolution would grow a 15 px limb by a pixel; so the
    outlines are drawn on a canvas ``supersample`` times finer and each pixel takes the
    sub-pixel nearest its centre (1 / (2 supersample) px off): the result is a point
    sample at the pixel centres, the convention of ``hppf_ros.observe.sampling``. A loop
    over particles and parts: for tests and overlays, not for the tracker's hot path.
    """
    polys = outline_polygons(pose, shape, camera)
    centres = (pose.origins.astype(float)
               + 0.5 * shape.lengths[:, None] * pose.rotations.astype(float)[..., :, 2])
    depth = camera.world_to_camera(centres)[..., 2]
    parts = range(N_PARTS) if parts is None else parts
    s = int(supersample)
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
