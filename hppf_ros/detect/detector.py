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


"""Detection: people in the calibrated views, each with a stature, heading and pose.

``Detector(cameras).detect(observations)`` (or :func:`detect` once):

1. **where**: the blobs of the coarse visual hull (:mod:`hppf_ros.detect.hull`) whose
   volume and top fit a standing adult;
2. **shape**: the blob's top is the stature, turned into a body shape by the adult
   proportion model (:mod:`hppf_ros.detect.proportions`);
3. **pose**: every pose of the library (the whole-body action primitive clusters' poses
   of the motion model, plus standing upright) at every one of ``headings`` body yaws,
   at the blob's centre with the ankles at their height above the floor, scored in one
   batched call of the whole-body likelihood (silhouette and global terms: no reference
   colours exist before a track);
4. **limb search**: the best ``refine_top`` hypotheses of headings ``heading_gap`` steps
   apart (and, without a heading hint, each turned round) take, limb by limb, the
   library pose's angles that score best with the rest of the body fixed
   (:meth:`Detector._limb_search`);
5. **refine**: then the batched coordinate search of
   :func:`hppf_ros.filters.refine.refine` over every parameter; the best scored is the
   candidate.

A candidate's ``confidence`` is the tracker's own (``Estimate.confidence``: the global
likelihood per camera times the share of the skeleton on the foreground), so
the detection threshold and the track-loss threshold speak the same scale; candidates
below ``min_confidence`` are dropped. An empty room has no hull blob, hence no candidate.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence

import numpy as np

from hppf_ros.camera import Camera
from hppf_ros.config import FilterConfig, TrackerConfig
from hppf_ros.detect.hull import Blob, VoxelGrid
from hppf_ros.detect.proportions import (
    ANKLE_HEIGHT_FRACTION,
    STATURE_RANGE_M,
    shape_from_stature,
    stature_from_hull_top,
)
from hppf_ros.filters.refine import refine, whole_body
from hppf_ros.joints import BONES, JOINT_INDEX
from hppf_ros.likelihood import BodyLikelihood
from hppf_ros.model.kinematics import joint_positions
from hppf_ros.model.params import N_PARAMS, PARAM_INDEX, PARAM_NAMES
from hppf_ros.model.shape import BodyShape
from hppf_ros.motion import ActionPrimitiveModel
from hppf_ros.observe import Observation, pixel_index, take

#: Occupied volume (m^3) a blob needs to be a person (the synthetic subject's hull: 0.05-0.10).
MIN_VOLUME_M3 = 0.03
_ANKLES = [JOINT_INDEX["left_ankle"], JOINT_INDEX["right_ankle"]]
_BONES = np.array(BONES)
#: The limbs (and the head) whose angles the limb search takes from the library one at a time.
_LIMB_COLUMNS = [np.array([PARAM_INDEX[n] for n in PARAM_NAMES if n.startswith(prefixes)])
                 for prefixes in (("neck_",), ("left_shoulder", "left_elbow"),
                                  ("right_shoulder", "right_elbow"), ("left_hip", "left_knee"),
                                  ("right_hip", "right_knee"))]


@dataclasses.dataclass(frozen=True)
class DetectSettings:
    """How hard the detector looks (defaults measured in ``docs/detection.md``).

    ``headings`` body yaws tried per pose (evenly spaced); ``refine_top`` hypotheses
    refined; ``refine_rounds`` / ``refine_steps`` / ``refine_position_m`` /
    ``refine_angle_rad`` the search of :func:`~hppf_ros.filters.refine.refine` over all 24
    parameters; ``min_confidence`` the threshold a candidate must reach;
    ``cell_m`` the hull's voxel edge (m).

    Heading from motion (:class:`MotionHeading`, used by the session): a silhouette barely
    tells front from back, but a walker moves the way they face. The hull's centre must
    move ``motion_heading_m`` (m) from where it was first seen, within ``motion_wait_sets``
    further frame sets (else the person is taken as standing and detected without it; one
    who moved less than ``standing_m`` (m) in the first further set is taken as standing
    at once: a walker moves 4-12 cm a set at 20 fps); then only headings within
    ``heading_window_rad`` of the motion are tried. 0 sets turn it off.
    The refined hypotheses' headings are at least ``heading_gap`` heading steps apart
    (circularly), so the runners-up are other headings rather than the best one's
    neighbours. ``limb_search_rounds``: rounds of :meth:`Detector._limb_search` on each
    hypothesis before it is refined (0 turns it off).
    """

    headings: int = 16
    refine_top: int = 4
    refine_rounds: int = 3
    refine_steps: int = 5
    refine_position_m: float = 0.1
    refine_angle_rad: float = 0.5
    limb_search_rounds: int = 2
    min_confidence: float = 0.2
    cell_m: float = 0.1
    motion_heading_m: float = 0.05
    motion_wait_sets: int = 2
    standing_m: float = 0.02
    heading_gap: int = 2
    heading_window_rad: float = float(np.radians(60.0))


@dataclasses.dataclass(frozen=True)
class Candidate:
    """One detected person.

    * ``position_m (3,)``: the pelvis (m, world); ``heading_rad``: body yaw (rad, 0 = facing
      world +x); ``stature_m``: the body's length (m, ``detect.proportions``) from the hull's top;
    * ``params (24,)``: the refined pose; ``joints15 (15, 3)``: its joints (m);
      ``shape``: the body shape from the stature;
    * ``confidence`` in [0, 1] (module docstring); ``log_likelihood``: the whole-body score
      of ``params`` (prior + parts + global, nats);
    * ``volume_m3``: the hull blob's occupied volume;
    * ``hypotheses (K, 24)``: every refined start pose, best score first (``params`` is the
      first), with their whole-body scores ``hypothesis_scores (K,)`` (nats): the runners-up
      (other headings, often a turned-round twin within a few nats) for diagnostics.
    """

    position_m: np.ndarray
    heading_rad: float
    stature_m: float
    params: np.ndarray
    joints15: np.ndarray
    shape: BodyShape
    confidence: float
    log_likelihood: float
    volume_m3: float
    hypotheses: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros((0, N_PARAMS)))
    hypothesis_scores: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0))


@dataclasses.dataclass(frozen=True)
class Detection:
    """What one attempt found (``candidates``, best first) and its wall time (s)."""

    candidates: list[Candidate]
    seconds: float
    blobs: list[Blob]


def pose_library(apm: ActionPrimitiveModel | None) -> np.ndarray:
    """``(M, 24)`` pose hypotheses at the origin facing +x: upright, then the AP clusters'.

    The whole-body kind's next-BFV means are the 18 joint angles of the model's typical
    poses (every trained activity); root, yaw and spine are zero.
    """
    upright = np.zeros((1, N_PARAMS))
    if apm is None:
        return upright
    kind = apm.kinds_["whole_body"]
    poses = np.zeros((len(kind.nbfv_mean), N_PARAMS))
    poses[:, kind.columns] = kind.nbfv_mean
    return np.concatenate([upright, poses])


def _confidence(log_global: np.ndarray, support: np.ndarray, n_cameras: int) -> np.ndarray:
    return np.exp(np.asarray(log_global) / n_cameras) * np.clip(support, 0.0, 1.0)


class Detector:
    """Detection for one fixed camera set (the hull's pixels are precomputed once).

    ``apm`` supplies the pose library (:func:`pose_library`); ``config`` the likelihood's
    and model's settings (its colour cue is turned off: no reference colours yet).
    """

    def __init__(self, cameras: Sequence[Camera], apm: ActionPrimitiveModel | None = None,
                 config: TrackerConfig | None = None,
                 settings: DetectSettings | None = None) -> None:
        self.cameras = tuple(cameras)
        self.config = TrackerConfig() if config is None else config
        self.settings = DetectSettings() if settings is None else settings
        self.grid = VoxelGrid(self.cameras, self.settings.cell_m)
        self.library = pose_library(apm)
        s = self.settings
        self._likelihood_config = dataclasses.replace(self.config.likelihood, colour=False)
        self._refine_config = dataclasses.replace(
            FilterConfig(), refine_columns=list(PARAM_NAMES), refine_rounds=s.refine_rounds,
            refine_steps=s.refine_steps, refine_position_m=s.refine_position_m,
            refine_angle_rad=s.refine_angle_rad)
        yaws = np.arange(s.headings) * (2 * np.pi / s.headings)
        hyp = np.repeat(self.library, len(yaws), axis=0)
        hyp[:, PARAM_INDEX["body_yaw"]] = np.tile(yaws, len(self.library))
        self._hypotheses = hyp

    def blobs(self, observations: Sequence[Observation]) -> tuple[list[Blob], list[Blob]]:
        """``(all hull blobs, the person-sized ones)`` of one frame set (milliseconds)."""
        if not all(o.foreground_ready for o in observations):
            return [], []
        blobs = self.grid.blobs(observations)
        low, high = STATURE_RANGE_M
        people = [b for b in blobs if b.volume_m3 >= MIN_VOLUME_M3
                  and low <= stature_from_hull_top(b.top_m) <= high]
        return blobs, people

    def detect(self, observations: Sequence[Observation],
               heading_hint_rad: float | None = None) -> Detection:
        """Candidates in one frame set's ``observations`` (camera order), best first.

        ``heading_hint_rad``: the body yaw the person is known to face roughly (rad, e.g.
        :class:`MotionHeading`): only headings within ``settings.heading_window_rad`` of it
        are tried, and no turned-round twins.
        """
        start = time.perf_counter()
        blobs, people = self.blobs(observations)
        found = [self._candidate(b, observations, heading_hint_rad) for b in people]
        found = sorted((c for c in found if c.confidence >= self.settings.min_confidence),
                       key=lambda c: -c.confidence)
        return Detection(found, time.perf_counter() - start, blobs)

    def likelihood(self, shape: BodyShape, observations: Sequence[Observation]
                   ) -> BodyLikelihood:
        """The colour-free body likelihood detection scores with, on ``observations``.

        No reference colours exist before a track; ``detect.settle`` searches with it too.
        """
        likelihood = BodyLikelihood(shape, self.cameras, self._likelihood_config,
                                    self.config.model)
        likelihood.set_observations(observations)
        return likelihood

    def _candidate(self, blob: Blob, observations: Sequence[Observation],
                   heading_hint_rad: float | None = None) -> Candidate:
        stature = stature_from_hull_top(blob.top_m)
        shape = shape_from_stature(stature)
        likelihood = self.likelihood(shape, observations)
        hyp = self._hypotheses
        if heading_hint_rad is not None:
            off = np.angle(np.exp(1j * (hyp[:, PARAM_INDEX["body_yaw"]] - heading_hint_rad)))
            window = max(self.settings.heading_window_rad, np.pi / self.settings.headings)
            hyp = hyp[np.abs(off) <= window]
        hyp = hyp.copy()
        hyp[:, 0:2] = blob.centre_m
        ankles = joint_positions(hyp, shape)[:, _ANKLES, 2].min(axis=1)
        hyp[:, 2] = ANKLE_HEIGHT_FRACTION * blob.top_m - ankles
        score = whole_body(likelihood, hyp)[0]
        best = []
        yaw_index = np.round(hyp[:, PARAM_INDEX["body_yaw"]] / (2 * np.pi)
                             * self.settings.headings).astype(int) % self.settings.headings
        n = self.settings.headings
        gap = min(max(1, self.settings.heading_gap), n // (2 * self.settings.refine_top) or 1)
        for i in np.argsort(-score):
            if all(min((yaw_index[i] - yaw_index[j]) % n, (yaw_index[j] - yaw_index[i]) % n)
                   >= gap for j in best):
                best.append(int(i))
            if len(best) == self.settings.refine_top:
                break
        # A silhouette barely tells front from back: without a heading, each pick is also
        # tried turned round.
        starts = hyp[best]
        if heading_hint_rad is None:
            starts = np.concatenate([starts, starts])
            starts[len(best):, PARAM_INDEX["body_yaw"]] += np.pi
        starts = np.array([self._limb_search(x, likelihood) for x in starts])
        refined = np.array([refine(x, likelihood, self._refine_config).params for x in starts])
        scores = whole_body(likelihood, refined)[0]
        order = np.argsort(-scores, kind="stable")
        params, top_score = refined[order[0]], float(scores[order[0]])
        joints = joint_positions(params[None], shape)[0]
        log_global = float(likelihood.log_global(params[None])[0])
        support = foreground_support(joints, self.cameras, observations)
        return Candidate(
            position_m=params[0:3].copy(), heading_rad=float(params[PARAM_INDEX["body_yaw"]]),
            stature_m=stature, params=params, joints15=joints, shape=shape,
            confidence=float(_confidence(log_global, support, len(self.cameras))),
            log_likelihood=top_score, volume_m3=blob.volume_m3,
            hypotheses=refined[order], hypothesis_scores=scores[order])

    def _limb_search(self, params: np.ndarray, likelihood: BodyLikelihood) -> np.ndarray:
        """``params`` with each limb's angles the library pose's that scores best there.

        The hypotheses place whole library poses, so a pose whose legs fit and whose arms
        do not competes with one the other way round; the coordinate search of
        :func:`refine` then climbs from whichever won and stays on the wrong side of an
        elbow or knee (the true pose scored 6-35 nats above the refined detection on
        every start measured, docs/detection.md). Here every limb (and the head) tries
        every library pose's angles with the rest of the body fixed, all in one batched
        call per round, and takes the best if it beats the pose as it is.
        """
        x = np.asarray(params, float).copy()
        lib = self.library
        for _ in range(self.settings.limb_search_rounds):
            cands = [x[None]]
            for cols in _LIMB_COLUMNS:
                c = np.repeat(x[None], len(lib), axis=0)
                c[:, cols] = lib[:, cols]
                cands.append(c)
            score = whole_body(likelihood, np.concatenate(cands))[0]
            blocks = score[1:].reshape(len(_LIMB_COLUMNS), len(lib))
            better = [i for i, block in enumerate(blocks) if block.max() > score[0]]
            for i in better:
                x[_LIMB_COLUMNS[i]] = lib[int(np.argmax(blocks[i])), _LIMB_COLUMNS[i]]
            if not better:
                break
        return x


class MotionHeading:
    """The heading a walker faces, from where their hull blob moves over a few frame sets.

    Feed each searched frame set's person blobs to :meth:`update`; it answers whether to
    detect now and with which heading hint (``DetectSettings`` says how far and how long).
    Assumes a moving person walks forwards: a silhouette cannot tell a walker from one
    walking backwards, and forwards is by far the common case.
    """

    def __init__(self, settings: DetectSettings) -> None:
        self.settings = settings
        self._first: np.ndarray | None = None
        self._waited = 0

    def reset(self) -> None:
        """Forget the sighting (nobody in view, or a track started)."""
        self._first, self._waited = None, 0

    def update(self, people: Sequence[Blob]) -> tuple[bool, float | None]:
        """``(detect now, heading hint rad or None)`` after this frame set's ``people``.

        Not yet when someone was just seen for the first time, or has moved less than
        ``motion_heading_m`` (but, after one set, at least ``standing_m``) and fewer
        than ``motion_wait_sets`` frame sets have passed.
        The blob followed is the one nearest the first sighting.
        """
        s = self.settings
        if not people:
            self.reset()
            return False, None
        if s.motion_wait_sets <= 0:
            return True, None
        if self._first is None:
            self._first = np.asarray(people[0].centre_m, float)
            return False, None
        centres = np.array([b.centre_m for b in people])
        move = centres[np.argmin(np.linalg.norm(centres - self._first, axis=1))] - self._first
        self._waited += 1
        if np.linalg.norm(move) >= s.motion_heading_m:
            self.reset()
            return True, float(np.arctan2(move[1], move[0]))
        if self._waited >= s.motion_wait_sets or (self._waited == 1
                                                  and np.linalg.norm(move) < s.standing_m):
            self.reset()
            return True, None
        return False, None


def _camera_supports(joints15: np.ndarray, cameras: Sequence[Camera],
                     observations: Sequence[Observation]) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per camera, the blurred foreground at the skeleton's points and which are in view.

    The points are the joints and the bones' midpoints; a point outside the image (or
    behind the camera) reads 0 and is not in view.
    """
    mids = 0.5 * (joints15[_BONES[:, 0]] + joints15[_BONES[:, 1]])
    points = np.concatenate([joints15, mids])
    out = []
    for cam, obs in zip(cameras, observations, strict=True):
        uv, ok = cam.project(points)
        flat, inside = pixel_index(uv, obs.foreground_map.shape, ok)
        out.append((take(np.ascontiguousarray(obs.foreground_map, dtype=np.float32), flat,
                         inside), inside))
    return out


def foreground_support(joints15: np.ndarray, cameras: Sequence[Camera],
                       observations: Sequence[Observation]) -> float:
    """Share of the skeleton's points (joints, bone midpoints) on foreground, all cameras.

    Read from the blurred foreground maps, so a point just off the silhouette counts
    partly; a point outside a camera's image counts 0. 0 when no camera sees any
    foreground under the skeleton. A candidate's confidence uses it.
    """
    values = [v for v, _ in _camera_supports(joints15, cameras, observations)]
    return float(np.clip(np.mean(values), 0.0, 1.0))


#: A camera whose image holds fewer of the skeleton's points than this share does not
#: judge :func:`weakest_camera_support` (a body walking out of one view is not lost).
SUPPORT_MIN_IN_VIEW = 0.5


def weakest_camera_support(joints15: np.ndarray, cameras: Sequence[Camera],
                           observations: Sequence[Observation]) -> float:
    """The least, over the cameras that see the skeleton, of its points' foreground share.

    The mean over cameras (:func:`foreground_support`) misses an estimate that has slid
    along one camera's ray: that camera still sees it on the subject while every other
    sees it on empty floor (a tracker starved to 3 frame sets per second drifted 1.5 m
    so, its mean support staying near 0.3). Each camera is judged on the points inside
    its image (``SUPPORT_MIN_IN_VIEW`` of them at least); 0 when no camera qualifies.
    """
    shares = [float(np.mean(values[inside]))
              for values, inside in _camera_supports(joints15, cameras, observations)
              if inside.mean() >= SUPPORT_MIN_IN_VIEW]
    return float(np.clip(min(shares, default=0.0), 0.0, 1.0))


def detect(cameras: Sequence[Camera], observations: Sequence[Observation],
           apm: ActionPrimitiveModel | None = None, config: TrackerConfig | None = None,
           settings: DetectSettings | None = None) -> list[Candidate]:
    """People in one frame set: :meth:`Detector.detect` of a one-off detector."""
    return Detector(cameras, apm, config, settings).detect(observations).candidates
