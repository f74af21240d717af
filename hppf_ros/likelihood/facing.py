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

"""Front/back cue: which way the head faces, from the colours of its front and back.

Silhouettes and edges of the capsule-and-frustum body are nearly the same whether the
subject faces one way or the opposite way (a walk seen from the front or from behind), so
after a fast turn the tracker can keep facing the old way and walk the new clip
backwards (docs/synthetic-imaging.md). The part colour cue does not help: it compares
each part's colour histogram as a whole, and a head's histogram (face and hair) is the
same from every side. What does differ is *where* on the head each colour is: the face
(skin) in front, hair at the back and on top.

:class:`FacingCue` keeps two colour histograms taken at the initial pose, one of the
head's front surface and one of its back, over every camera that sees them. A particle is
scored by the colour labels under its own front and back surface points, in the cameras
whose view of each point is not turned away (a surface point whose outward normal points
away from the camera is behind the head's own silhouette and shows the other side). Each
label adds ``log((h_front(l) + s) / (h_back(l) + s))`` for a front point and the opposite
for a back point (``s`` a small count that keeps unseen bins finite); the term is the
mean over the counted points of a camera, summed over cameras, times ``weight``. A
particle turned 180 degrees about the vertical gets the opposite sign of the true pose's
term; a head seen in profile or with one colour all round scores about 0, so the cue only
ever speaks when the two sides differ.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.config import LikelihoodConfig, ModelConfig, ObserveConfig
from hppf_ros.likelihood.body import BodyLikelihood
from hppf_ros.model.kinematics import forward_kinematics
from hppf_ros.model.params import check_params
from hppf_ros.model.shape import PART_INDEX, BodyShape
from hppf_ros.observe import NO_LABEL, Observation, histograms, pixel_index, take

#: Heights of the sample rings along the head frustum (fractions of its length): the
#: face's middle, where hair covers only the back.
RING_FRACTIONS = (0.3, 0.5)
#: Angles of the samples about the head's forward (front) or backward (back) axis, rad.
SPREAD_RAD = (-0.6, -0.3, 0.0, 0.3, 0.6)
#: Pseudo-count (fraction of a histogram's mass) added to every bin of the log ratio.
SMOOTHING = 0.05


def head_surface_points(particles: np.ndarray, shape: BodyShape
                        ) -> tuple[np.ndarray, np.ndarray]:
    """World points and outward normals on the head's front and back, ``(P, 2, K, 3)`` each.

    Axis 1 is (front, back); ``K = len(RING_FRACTIONS) x len(SPREAD_RAD)``. The points lie
    on the head frustum's elliptical surface (semi-axis ``r`` forward, ``aspect r``
    sideways), in metres.
    """
    p = check_params(particles, "particles").reshape(-1, particles.shape[-1]).astype(float)
    pose = forward_kinematics(p, shape)
    h = PART_INDEX["head"]
    rot, origin = pose.rotations[:, h], pose.origins[:, h]          # (P, 3, 3), (P, 3)
    length = float(shape.lengths[h])
    r0, r1 = (float(x) for x in shape.radii[h])
    aspect = float(shape.aspect[h])
    local, normal = [], []
    for side in (1.0, -1.0):
        pts, nrm = [], []
        for f in RING_FRACTIONS:
            r = r0 + f * (r1 - r0)
            for a in SPREAD_RAD:
                c, s = side * np.cos(a), np.sin(a)
                pts.append((r * c, aspect * r * s, f * length))
                n = np.array([c / r, s / (aspect * r), 0.0])
                nrm.append(n / np.linalg.norm(n))
        local.append(pts)
        normal.append(nrm)
    local_a, normal_a = np.array(local), np.array(normal)           # (2, K, 3)
    world = origin[:, None, None, :] + np.einsum("pij,skj->pski", rot, local_a)
    normals = np.einsum("pij,skj->pski", rot, normal_a)
    return world, normals


class FacingCue:
    """Front-versus-back colour term of whole particles (see the module docstring).

    ``weight`` scales the log term (nats per camera at full contrast). ``value_bins``: the
    colour labels' last channel's bin count to merge (``observe.colour_bins[2]``, the HSV
    value): a face turned from the light changes its brightness, not its hue, so with
    the value bins merged the histograms compare hue and saturation only; 1 keeps every
    bin. Call :meth:`set_reference` once with the initial pose and that frame's
    observations, then :meth:`log_facing` per frame.
    """

    def __init__(self, shape: BodyShape, cameras: Sequence[Camera], weight: float = 1.0,
                 value_bins: int = 1) -> None:
        if not weight >= 0:
            raise ValueError(f"facing weight: expected >= 0, got {weight!r}")
        if value_bins < 1:
            raise ValueError(f"facing value_bins: expected >= 1, got {value_bins!r}")
        self.shape = shape
        self.cameras = {c.name: c for c in cameras}
        self.weight = float(weight)
        self.value_bins = int(value_bins)
        self.log_ratio: np.ndarray | None = None

    def _labels(self, particles: np.ndarray, observations: Sequence[Observation]
                ) -> list[tuple[np.ndarray, np.ndarray]]:
        """Per camera: labels ``(P, 2, K)`` (NO_LABEL where unseen) and counted ``(P, 2, K)``."""
        world, normals = head_surface_points(particles, self.shape)
        out = []
        for obs in observations:
            cam = self.cameras[obs.camera]
            facing = np.einsum("pski,pski->psk", normals, cam.centre - world) > 0
            uv, ok = cam.project(world.reshape(-1, 3))
            flat, inside = pixel_index(uv.reshape(world.shape[:-1] + (2,)), obs.shape,
                                       ok.reshape(world.shape[:-1]) & facing)
            labels = take(obs.colour, flat, inside, fill=NO_LABEL)
            counted = inside & (labels != NO_LABEL)
            out.append((np.where(counted, labels // self.value_bins, NO_LABEL), counted))
        return out

    def set_reference(self, params: np.ndarray, observations: Sequence[Observation]) -> None:
        """The front and back colour histograms at pose ``params (24,)`` over all cameras."""
        p = check_params(params, "reference pose")
        if p.ndim != 1:
            raise ValueError(f"reference pose: expected shape (24,), got {p.shape}")
        n_bins = -(-int(observations[0].colour_bins) // self.value_bins)
        counts = np.zeros((2, n_bins))
        for labels, counted in self._labels(p[None], observations):
            for side in range(2):
                hist = histograms(labels[0, side], n_bins, counted[0, side])
                counts[side] += hist * counted[0, side].sum()
        total = counts.sum(axis=1, keepdims=True)
        if np.any(total == 0):
            self.log_ratio = None           # a side seen by no camera: the cue stays off
            return
        freq = counts / total
        self.log_ratio = np.log((freq[0] + SMOOTHING) / (freq[1] + SMOOTHING))

    def log_facing(self, particles: np.ndarray, observations: Sequence[Observation]
                   ) -> np.ndarray:
        """``(P,)`` float64: the weighted front/back term (0 before a reference is taken)."""
        p = check_params(particles, "particles")
        out = np.zeros(p.shape[0])
        if self.log_ratio is None or self.weight == 0:
            return out
        sign = np.array([1.0, -1.0])[None, :, None]
        for labels, counted in self._labels(p, observations):
            value = np.where(counted, self.log_ratio[np.maximum(labels, 0)], 0.0) * sign
            n = counted.sum(axis=(1, 2))
            out += np.where(n > 0, value.sum(axis=(1, 2)) / np.maximum(n, 1), 0.0)
        return self.weight * out


class FacingBodyLikelihood(BodyLikelihood):
    """:class:`BodyLikelihood` whose global term also carries the :class:`FacingCue`.

    The global term is what chooses whole particles (and scores the refinement), so the
    heading is judged there; the part and partition terms are the parent's, unchanged.
    ``facing_weight`` and ``value_bins`` are the cue's ``weight`` and ``value_bins``.
    """

    def __init__(self, shape: BodyShape, cameras: Sequence[Camera],
                 config: LikelihoodConfig | None = None, model: ModelConfig | None = None,
                 facing_weight: float = 1.0, value_bins: int = 1) -> None:
        super().__init__(shape, cameras, config, model)
        self.facing = FacingCue(shape, cameras, facing_weight, value_bins)
        self._facing_observations: list[Observation] = []

    def set_observations(self, observations: Sequence[Observation]) -> None:
        """The parent's, keeping the observations for the cue."""
        super().set_observations(observations)
        self._facing_observations = list(observations)

    def set_reference_colours(self, params: np.ndarray) -> None:
        """The parent's part references, then the cue's front and back histograms."""
        super().set_reference_colours(params)
        self.facing.set_reference(params, self._facing_observations)

    def log_global(self, particles: np.ndarray) -> np.ndarray:
        """``log G`` plus the front/back term, ``(P,)``."""
        return super().log_global(particles) + self.facing.log_facing(
            particles, self._facing_observations)


def make_body_likelihood(shape: BodyShape, cameras: Sequence[Camera],
                         config: LikelihoodConfig, model: ModelConfig,
                         observe: ObserveConfig) -> BodyLikelihood:
    """The tracker's likelihood: with the front/back cue when ``likelihood.facing_weight > 0``.

    The cue merges the HSV value bins (``observe.colour_bins[2]``) when the colour space
    is HSV; with RGB labels it keeps every bin.
    """
    if config.facing_weight <= 0:
        return BodyLikelihood(shape, cameras, config, model)
    value_bins = int(observe.colour_bins[2]) if observe.colour_space == "hsv" else 1
    return FacingBodyLikelihood(shape, cameras, config, model, config.facing_weight,
                                value_bins)
