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

"""``BodyLikelihood``: part, partition and global likelihoods of particles, batched.

Built once per tracker (body shape, cameras, configuration); ``set_observations`` once per
frame; then the filter asks for partition likelihoods level by level and for the global
likelihood of whole particles. Everything is batched over particles x parts x points x
cameras; the only Python loops are over the (four) cameras.

Shared work. The partitions of one level are evaluated on the same particles, so the
forward kinematics and the part footprints of the last particle array are cached (keyed by
its contents) and reused by the next call.

Camera subsets. ``set_observations`` may leave cameras out (a camera that stopped or lags):
until they return, every likelihood sums over the observed cameras only (their geometry,
maps and reference colours are selected, nothing is rebuilt), so ``log_global / C``
stays a per-camera quantity whatever ``C`` is.

Likelihoods are combined in log space (products over parts and cameras become sums) and
returned as float64; ``log_partition`` / ``log_parts`` / ``log_global`` give the logs,
which a filter should prefer for normalising weights.
"""

from __future__ import annotations

import dataclasses
import time
from collections import defaultdict
from collections.abc import Iterator, Sequence
from contextlib import contextmanager

import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.camera.model import project_all
from hppf_ros.config import LikelihoodConfig, ModelConfig
from hppf_ros.errors import HppfError
from hppf_ros.likelihood import alignment, interior, placement
from hppf_ros.likelihood.footprint import Footprints, footprints
from hppf_ros.likelihood.occlusion import covered_points_last
from hppf_ros.likelihood.parts import (
    colour_match,
    contour_weights,
    edge_terms,
    part_ids,
    silhouette_terms,
)
from hppf_ros.model.kinematics import BodyPose, forward_kinematics
from hppf_ros.model.params import check_params
from hppf_ros.model.points import PartPoints
from hppf_ros.model.shape import N_PARTS, PARTITION_PARTS, BodyShape
from hppf_ros.observe import NO_LABEL, Observation, histograms, pixel_index, take

#: A part needs at least this share of its interior points visible in a camera at
#: initialisation for its reference colour histogram there to be trusted.
MIN_REFERENCE_VISIBILITY = 0.25


class LikelihoodError(ValueError, HppfError):
    """Bad input to the likelihood (observations, particles, configuration)."""


@dataclasses.dataclass
class EvaluationCounters:
    """Work done, counted per particle evaluated.

    ``part``: particle x part evaluations (a part in all cameras), ``partition``:
    particle x partition evaluations, ``body``: whole-body (global) evaluations.
    """

    part: int = 0
    partition: int = 0
    body: int = 0

    def reset(self) -> None:
        """Zero all counters."""
        self.part = self.partition = self.body = 0


class StageTimer:
    """Accumulated wall time (s) and call counts per named stage."""

    def __init__(self) -> None:
        """Start with no stages."""
        self.seconds: dict[str, float] = defaultdict(float)
        self.calls: dict[str, int] = defaultdict(int)

    @contextmanager
    def __call__(self, stage: str) -> Iterator[None]:
        """Time the ``with`` block under ``stage``."""
        t0 = time.perf_counter()
        try:
            yield
        finally:
            self.seconds[stage] += time.perf_counter() - t0
            self.calls[stage] += 1

    def reset(self) -> None:
        """Forget all stages."""
        self.seconds.clear()
        self.calls.clear()


@dataclasses.dataclass(frozen=True)
class CueTerms:
    """Per-cue relevance ``r`` and match ``m`` (NaN where ``r == 0``), each ``(C, P, K)``.

    Keys are the enabled cues among ``silhouette``, ``edge``, ``colour``.
    """

    relevance: dict[str, np.ndarray]
    match: dict[str, np.ndarray]

    def combined(self) -> tuple[np.ndarray, np.ndarray]:
        """``(M, R)`` of the part (see ``hppf_ros.likelihood.parts``), ``(C, P, K)``."""
        r = np.stack(list(self.relevance.values()))
        m = np.nan_to_num(np.stack(list(self.match.values())))
        total = r.sum(0)
        with np.errstate(divide="ignore", invalid="ignore"):
            M = np.where(total > 0, (r * m).sum(0) / np.where(total > 0, total, 1), np.nan)
        return M, r.mean(0)


@dataclasses.dataclass(frozen=True)
class _Maps:
    """One camera's observation maps, contiguous, in the working dtype."""

    shape: tuple[int, int]
    foreground_map: np.ndarray
    foreground: np.ndarray
    integral: np.ndarray
    edge_map: np.ndarray | None
    colour: np.ndarray
    n_bins: int


@dataclasses.dataclass(frozen=True)
class _Points:
    """Measurement points of K parts in every camera.

    ``uv (C, P, K, N, 2)`` pixels and ``valid (C, P, K, N)`` (interior points first, then
    the outline ring); the ring's world points and unit normals as component tuples
    ``(x, y, z)`` of ``(P, K, No)`` arrays.
    """

    uv: np.ndarray
    valid: np.ndarray
    ring: tuple[np.ndarray, ...]
    ring_normals: tuple[np.ndarray, ...]


@dataclasses.dataclass(frozen=True)
class _Geometry:
    particles: np.ndarray
    pose: BodyPose
    fp: Footprints


def _covered_last(fp: Footprints, ids: np.ndarray, uv: np.ndarray) -> np.ndarray:
    """Visibility ``(C, P, K, N)`` of points ``uv (C, P, K, N, 2)`` (points-last layout)."""
    return ~covered_points_last(fp, ids, uv[..., 0], uv[..., 1])


def rigid_points(rot: np.ndarray, org: np.ndarray | None, local: np.ndarray,
                 dtype: np.dtype | type | None = None) -> np.ndarray:
    """``R x + o`` of every part's local points: ``(P, K, N, 3)``.

    ``rot (P, K, 3, 3)``, ``org (P, K, 3)`` (None: directions, no translation), ``local
    (K, 3, N)``. Three multiply-adds per component on ``(P, K, N)`` arrays rather than a
    stacked small-matrix product (which NumPy hands to BLAS one 3x3 at a time); the NumPy
    path of the measurement points and the reference of the compiled placement.
    """
    out = np.empty(rot.shape[:2] + local.shape[2:] + (3,), dtype or rot.dtype)
    for i in range(3):
        r0, r1, r2 = (rot[:, :, i, j, None] for j in range(3))
        comp = r0 * local[:, 0]
        comp += r1 * local[:, 1]
        comp += r2 * local[:, 2]
        if org is not None:
            comp += org[:, :, i, None]
        out[..., i] = comp
    return out


class BodyLikelihood:
    """Likelihoods of ``(P, 24)`` particles given one frame's observations.

    ``shape``: the subject's body; ``cameras``: the calibrated views, in the order of the
    observations; ``config``: ``likelihood.*``; ``model``: ``model.*`` (measurement point
    counts). ``active`` names the cameras of the last observations (all of them until a
    frame arrives without some).
    """

    def __init__(self, shape: BodyShape, cameras: Sequence[Camera],
                 config: LikelihoodConfig | None = None,
                 model: ModelConfig | None = None) -> None:
        """Precompute the part-frame measurement points; no observation yet."""
        cfg = LikelihoodConfig() if config is None else config
        if cfg.dtype not in ("float32", "float64"):
            raise LikelihoodError(f"likelihood.dtype must be float32 or float64, got {cfg.dtype!r}")
        for name in ("sharpness", "global_scale", "contour_tolerance"):
            if not getattr(cfg, name) > 0:
                raise LikelihoodError(f"likelihood.{name} must be > 0, got {getattr(cfg, name)}")
        if cfg.bbox_growth < 0:
            raise LikelihoodError(f"likelihood.bbox_growth must be >= 0, got {cfg.bbox_growth}")
        if not (cfg.silhouette or cfg.edges or cfg.colour):
            raise LikelihoodError("likelihood: silhouette, edges and colour are all off")
        if not cameras:
            raise LikelihoodError("likelihood: no cameras")
        self.shape = shape
        self.cameras = tuple(cameras)
        self.config = cfg
        self.dtype = np.dtype(cfg.dtype)
        pts = PartPoints.build(shape, model)
        self.n_interior = pts.interior.shape[1]
        self.n_outline = pts.outline.shape[1]
        dt = self.dtype
        # (10, 3, N) so that rotations (P, K, 3, 3) @ local (K, 3, N) is one matmul.
        self._local = np.concatenate([pts.interior, pts.outline], axis=1
                                     ).transpose(0, 2, 1).astype(dt).copy()
        self._normals = pts.outline_normals.transpose(0, 2, 1).astype(dt).copy()
        self._all_centres = [cam.centre.astype(dt) for cam in self.cameras]
        self._index = {cam.name: i for i, cam in enumerate(self.cameras)}
        self._select(tuple(range(len(self.cameras))))
        self._maps: list[_Maps] | None = None
        self._reference: np.ndarray | None = None     # (C, 10, bins)
        self._reference_ok: np.ndarray | None = None  # (C, 10)
        self._geometry: _Geometry | None = None
        self._extent: np.ndarray | None = None        # (4, C) u0, v0, u1, v1 px
        self.counters = EvaluationCounters()
        self.timing = StageTimer()

    # -- per frame ------------------------------------------------------------------------
    @property
    def active(self) -> tuple[str, ...]:
        """Names of the cameras the likelihood currently weighs, in camera order."""
        return tuple(cam.name for cam in self._cams)

    def _select(self, indices: tuple[int, ...]) -> None:
        """Weigh only the cameras ``indices`` (of ``cameras``) from now on."""
        self._active = indices
        self._cams = tuple(self.cameras[i] for i in indices)
        self._centres = [self._all_centres[i] for i in indices]
        self._geometry = None  # footprints are per camera

    def _active_indices(self, observations: Sequence[Observation]) -> tuple[int, ...]:
        """Indices of the observed cameras; a camera out of order or unknown is an error."""
        names = [c.name for c in self.cameras]
        if not observations:
            raise LikelihoodError(f"no observations (cameras {names})")
        indices = []
        for obs in observations:
            i = self._index.get(obs.camera)
            if i is None:
                raise LikelihoodError(f"observation of camera {obs.camera!r}, which is not one "
                                      f"of the likelihood's cameras {names}")
            if indices and i <= indices[-1]:
                raise LikelihoodError(f"observation of camera {obs.camera!r} out of order "
                                      f"(observations must follow the camera order {names})")
            indices.append(i)
        return tuple(indices)

    def set_observations(self, observations: Sequence[Observation]) -> None:
        """Use this frame's observations: one per camera, in camera order, some may be absent.

        A camera without an observation (it stopped or lags) is left out of every
        likelihood until an observation of it comes again.
        """
        indices = self._active_indices(observations)
        if indices != self._active:
            self._select(indices)
        maps = []
        for cam, obs in zip(self._cams, observations, strict=True):
            if obs.shape != (cam.height, cam.width):
                raise LikelihoodError(f"camera {cam.name}: observation is {obs.shape} (H, W), "
                                      f"the camera is {(cam.height, cam.width)}")
            maps.append(_Maps(
                shape=obs.shape,
                foreground_map=np.ascontiguousarray(obs.foreground_map, dtype=self.dtype),
                foreground=np.ascontiguousarray(obs.foreground, dtype=np.uint8),
                integral=obs.foreground_integral,
                # only when the edge cue is on: the edge maps are computed on demand
                edge_map=(np.ascontiguousarray(obs.edge_map, dtype=self.dtype)
                          if self.config.edges else None),
                colour=np.ascontiguousarray(obs.colour),
                n_bins=int(obs.colour_bins),
            ))
        if self._reference is not None and self._reference.shape[-1] != maps[0].n_bins:
            raise LikelihoodError(f"observations have {maps[0].n_bins} colour bins, the "
                                  f"reference histograms {self._reference.shape[-1]}")
        self._maps = maps
        self._extent = None

    def set_reference_colours(self, params: np.ndarray) -> None:
        """Take each part's reference colour histogram, per camera, at pose ``params (24,)``.

        Uses the current observations (call at initialisation, with the initial pose). A
        part with less than ``MIN_REFERENCE_VISIBILITY`` of its interior points visible in
        a camera gets no reference there, and its colour cue is off in that camera.
        """
        p = check_params(params, "reference pose")
        if p.ndim != 1:
            raise LikelihoodError(f"reference pose: expected shape (24,), got {p.shape}")
        maps = self._require_maps()
        geo = self._geometry_of(p[None])
        parts = np.arange(N_PARTS)
        pts = self._points(geo, parts)
        uv, valid = pts.uv[..., : self.n_interior, :], pts.valid[..., : self.n_interior]
        visible = _covered_last(geo.fp, parts, uv)
        refs, ok = [], []
        for c, m in enumerate(maps):
            flat, inside = pixel_index(uv[c], m.shape, valid[c])
            labels = take(m.colour, flat, inside, fill=NO_LABEL)
            counted = visible[c] & inside
            refs.append(histograms(labels, m.n_bins, counted)[0])
            ok.append(counted[0].mean(-1) >= MIN_REFERENCE_VISIBILITY)
        if len(self._cams) == len(self.cameras):
            self._reference = np.stack(refs)
            self._reference_ok = np.stack(ok)
            return
        # Cameras not observed now get no reference: their colour cue stays off.
        self._reference = np.zeros((len(self.cameras),) + refs[0].shape, refs[0].dtype)
        self._reference_ok = np.zeros((len(self.cameras), N_PARTS), bool)
        self._reference[list(self._active)] = refs
        self._reference_ok[list(self._active)] = ok

    def _references(self) -> tuple[np.ndarray, np.ndarray]:
        """Reference histograms ``(C, 10, bins)`` and flags ``(C, 10)`` of the active cameras."""
        assert self._reference is not None and self._reference_ok is not None
        if len(self._active) == len(self.cameras):
            return self._reference, self._reference_ok
        idx = list(self._active)
        return self._reference[idx], self._reference_ok[idx]

    @property
    def has_reference_colours(self) -> bool:
        """Whether ``set_reference_colours`` has been called."""
        return self._reference is not None

    # -- likelihoods ----------------------------------------------------------------------
    def log_parts(self, particles: np.ndarray, parts: object) -> np.ndarray:
        """``log lambda`` of each part over all cameras: ``(P, K)`` float64.

        ``parts``: part names or indices (``hppf_ros.model.shape.PART_NAMES``).
        """
        ids = part_ids(parts)
        penalty = self._penalties(self._check_particles(particles), ids)   # (C, P, K)
        self.counters.part += penalty.shape[1] * len(ids)
        return -(penalty.sum(axis=0, dtype=np.float64) / self.config.sharpness)

    def parts(self, particles: np.ndarray, parts: object) -> np.ndarray:
        """Per-part likelihoods ``(P, K)``: ``prod_cameras exp(-(1 - M) R / s)``."""
        return np.exp(self.log_parts(particles, parts))

    def log_partition(self, particles: np.ndarray, partition: str) -> np.ndarray:
        """``log lambda_x`` of partition ``partition`` (its parts, all cameras): ``(P,)``."""
        if partition not in PARTITION_PARTS:
            raise KeyError(f"unknown partition {partition!r}; known: {tuple(PARTITION_PARTS)}")
        out = self.log_parts(particles, PARTITION_PARTS[partition]).sum(axis=1)
        self.counters.partition += out.shape[0]
        return out

    def partition(self, particles: np.ndarray, partition: str) -> np.ndarray:
        """Partition likelihood ``lambda_x (P,)``: product over its parts and all cameras."""
        return np.exp(self.log_partition(particles, partition))

    def cue_terms(self, particles: np.ndarray, parts: object) -> CueTerms:
        """Per-cue relevances and matches of ``parts`` in every camera (for confidence).

        Not counted as evaluations (a diagnostic of the same numbers the likelihood uses).
        """
        terms = self._terms(self._check_particles(particles), part_ids(parts))
        relevance, match = {}, {}
        for cue, (r, miss) in terms.items():
            relevance[cue] = r.astype(np.float64)
            with np.errstate(divide="ignore", invalid="ignore"):
                match[cue] = np.where(r > 0, 1 - miss / np.where(r > 0, r, 1), np.nan)
        return CueTerms(relevance, match)

    def log_global(self, particles: np.ndarray) -> np.ndarray:
        """``log G`` of whole particles ``(P,)``: ``-sum_cameras (miss / on) / scale``.

        The sum runs over the active cameras: divide by ``len(active)`` for a per-camera
        value that does not change when a camera drops out.
        """
        ratio = self.miss_ratios(particles)
        return -(ratio.sum(axis=0) / self.config.global_scale)

    def global_(self, particles: np.ndarray) -> np.ndarray:
        """Global likelihood ``G (P,)`` (hppf.md section 5), product over the cameras."""
        return np.exp(self.log_global(particles))

    def body_extent(self) -> dict[str, tuple[float, float, float, float]]:
        """Pixel bounds ``(u0, v0, u1, v1)`` of the poses the global likelihood weighed.

        Per active camera, the union of the part footprints of every particle asked for
        :meth:`log_global` (or :meth:`miss_ratios`) since the last observations: where the
        filter looked in this frame, from which the tracker grows the region it observes
        in the next. Cameras where no part was in front are left out; empty before any
        global evaluation.
        """
        if self._extent is None:
            return {}
        return {cam.name: tuple(float(x) for x in self._extent[:, c])
                for c, cam in enumerate(self._cams) if np.isfinite(self._extent[:, c]).all()}

    def _grow_extent(self, fp: Footprints) -> None:
        """Add the bounds of ``fp``'s parts to :meth:`body_extent`."""
        with np.errstate(invalid="ignore"):
            lo = np.fmin.reduce(fp.box[:2].reshape(2, fp.box.shape[1], -1), axis=-1)
            hi = np.fmax.reduce(fp.box[2:].reshape(2, fp.box.shape[1], -1), axis=-1)
        extent = np.concatenate([lo, hi]).astype(np.float64)    # (4, C), NaN: none in front
        if self._extent is not None:
            extent[:2] = np.fmin(self._extent[:2], extent[:2])
            extent[2:] = np.fmax(self._extent[2:], extent[2:])
        self._extent = extent

    def miss_ratios(self, particles: np.ndarray) -> np.ndarray:
        """``count_miss / count_on`` per active camera and particle, ``(C, P)`` float64."""
        cfg = self.config
        maps = self._require_maps()
        geo = self._geometry_of(self._check_particles(particles))
        self._grow_extent(geo.fp)
        with self.timing("global"):
            F, A, I = alignment.counts(  # noqa: E741
                geo.fp, [m.foreground for m in maps], [m.integral for m in maps],
                cfg.global_samples_along, cfg.global_samples_across, cfg.bbox_growth)
            ratio = alignment.miss_ratio(F, A, I)
        self.counters.body += ratio.shape[1]
        return ratio

    # -- internals ------------------------------------------------------------------------
    def _require_maps(self) -> list[_Maps]:
        if self._maps is None:
            raise LikelihoodError("no observations: call set_observations(...) first")
        return self._maps

    def _check_particles(self, particles: np.ndarray) -> np.ndarray:
        p = check_params(particles, "particles")
        if p.ndim != 2:
            raise LikelihoodError(f"particles: expected shape (P, 24), got {p.shape}")
        return p

    def _geometry_of(self, particles: np.ndarray) -> _Geometry:
        """Forward kinematics and footprints, cached for the last particle array."""
        geo = self._geometry
        if (geo is not None and geo.particles.shape == particles.shape
                and np.array_equal(geo.particles, particles)):
            return geo
        with self.timing("geometry"):
            pose = forward_kinematics(particles.astype(self.dtype), self.shape)
            fp = footprints(pose, self.shape, self._cams)
        self._geometry = _Geometry(np.array(particles, copy=True), pose, fp)
        return self._geometry

    def _points(self, geo: _Geometry, ids: np.ndarray, ring: bool = True) -> _Points:
        """World and image measurement points of parts ``ids`` in every camera.

        ``ring`` False: the interior points only (``uv``, ``valid`` of ``n_interior``
        points, no ring), all that the silhouette and colour cues read; placed and
        projected in one compiled pass (:mod:`~hppf_ros.likelihood.placement`) when it
        covers the cameras.
        """
        if not ring:
            placed = placement.place_and_project(geo.pose.rotations, geo.pose.origins,
                                                 self._local, ids, self.n_interior, self._cams)
            if placed is not None:
                return _Points(uv=placed[0], valid=placed[1], ring=(), ring_normals=())
        rot = geo.pose.rotations[:, ids]                    # (P, K, 3, 3)
        org = geo.pose.origins[:, ids]                      # (P, K, 3)
        local = self._local[ids]                            # (K, 3, N)
        if not ring:
            local = local[..., : self.n_interior]
        world = rigid_points(rot, org, local, self.dtype)   # (P, K, N, 3)
        rings: list[np.ndarray] = []
        if ring:
            normals = rigid_points(rot, None, self._normals[ids], self.dtype)
            for i in range(3):
                rings += [world[..., self.n_interior:, i], normals[..., i]]
        uv, valid = project_all(self._cams, world)
        return _Points(
            uv=uv,
            valid=valid,
            ring=tuple(rings[0::2]),
            ring_normals=tuple(rings[1::2]),
        )

    def _terms(self, particles: np.ndarray, ids: np.ndarray
               ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """``{cue: (r, r (1 - m))}`` of the enabled cues, each ``(C, P, K)``."""
        cfg = self.config
        maps = self._require_maps()
        if cfg.colour and self._reference is None:
            raise LikelihoodError("likelihood.colour is on but no reference colours were taken: "
                                  "call set_reference_colours(initial_pose) first")
        geo = self._geometry_of(particles)
        ni = self.n_interior
        fused = not cfg.edges and interior.fits(ni)
        with self.timing("points"):
            pts = self._points(geo, ids, ring=not fused)
        if fused:
            return self._interior_terms(geo, ids, pts, maps)
        with self.timing("occlusion"):
            visible = _covered_last(geo.fp, ids, pts.uv)
        with self.timing("sample"):
            fg, edge, labels = [], [], []
            for c, m in enumerate(maps):
                flat, inside = pixel_index(pts.uv[c], m.shape, pts.valid[c])
                if cfg.silhouette or cfg.colour:
                    fg.append(take(m.foreground_map, flat[..., :ni], inside[..., :ni]))
                if cfg.edges:
                    edge.append(take(m.edge_map, flat[..., ni:], inside[..., ni:]))
                if cfg.colour:
                    labels.append(take(m.colour, flat[..., :ni], inside[..., :ni], fill=NO_LABEL))
        terms = {}
        vis_in = visible[..., :ni]
        with self.timing("cues"):
            if cfg.silhouette or cfg.colour:
                r_s, miss_s = silhouette_terms(np.stack(fg), vis_in)
                if cfg.silhouette:
                    terms["silhouette"] = (r_s, miss_s)
            if cfg.edges:
                weight = contour_weights(pts.ring_normals, pts.ring, self._centres,
                                         cfg.contour_tolerance)
                terms["edge"] = edge_terms(np.stack(edge), visible[..., ni:], weight)
            if cfg.colour:
                reference, reference_ok = self._references()
                match = colour_match(np.stack(labels), vis_in, reference[:, None, ids],
                                     maps[0].n_bins).astype(self.dtype)
                r_c = r_s * reference_ok[:, None, ids]
                terms["colour"] = (r_c, r_c * (1 - match))
        return terms

    def _interior_terms(self, geo: _Geometry, ids: np.ndarray, pts: _Points,
                        maps: list[_Maps]) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """:meth:`_terms` without the edge cue, in one compiled pass (same numbers).

        :func:`hppf_ros.likelihood.interior.interior_terms` does the occlusion test, the
        look-ups and the silhouette and colour sums that the NumPy path does in a dozen
        array passes.
        """
        cfg = self.config
        reference = reference_ok = None
        if cfg.colour:
            reference, reference_ok = self._references()
            reference = reference[:, ids]
        with self.timing("interior"):
            r_s, miss_s, match = interior.interior_terms(
                geo.fp, ids, pts.uv, pts.valid, self.n_interior,
                [m.foreground_map for m in maps], [m.colour for m in maps], reference,
                maps[0].n_bins)
        terms = {}
        if cfg.silhouette:
            terms["silhouette"] = (r_s, miss_s)
        if cfg.colour:
            r_c = r_s * reference_ok[:, None, ids]
            terms["colour"] = (r_c, r_c * (1 - match.astype(self.dtype)))
        return terms

    def _penalties(self, particles: np.ndarray, ids: np.ndarray) -> np.ndarray:
        """``mean_cues [r (1 - m) + q (a - r)]`` per camera, particle and part: ``(C, P, K)``.

        ``r (1 - m)`` is the paper's ``(1 - M) R``. ``q = likelihood.occluded_penalty``
        charges the share ``a - r`` of a cue's points that a nearer part hides (``a`` = 1,
        or for colour whether the part has a reference in that camera): with ``q = 0``
        (the paper's reading) a hidden part costs nothing, so a limb that slides behind
        the torso in most views scores better than the same limb where it really is, and
        the filter learns to hide limbs (the case measured: docs/likelihood.md).
        """
        terms = self._terms(particles, ids)
        q = self.dtype.type(self.config.occluded_penalty)
        total = None
        for cue, (r, miss) in terms.items():
            pen = miss
            if q > 0:
                avail = (self._references()[1][:, None, ids].astype(self.dtype)
                         if cue == "colour" else self.dtype.type(1))
                pen = miss + q * np.maximum(avail - r, 0)
            total = pen if total is None else total + pen
        return total / len(terms)
