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

"""The one processing path: observe -> filter -> estimate, for the node, ``hppf track`` and benches.

``Tracker(config)`` builds everything from one :class:`~hppf_ros.config.TrackerConfig`:
a motion model (the shipped action primitive model unless ``motion.use_apm`` is false, or
the ``apm`` given), and at :meth:`Tracker.initialise` per-camera observers, the body
likelihood and the filter named by ``config.algorithm``. :meth:`Tracker.step` then turns
each frame set into an :class:`~hppf_ros.estimate.Estimate`.

Background models: a camera whose background frames were given with
:meth:`Tracker.set_background` (HumanEva's empty-room recordings) gets HumanEva's Gaussian
background model; any other camera an adaptive OpenCV model, which needs
``observe.adaptive_warmup_frames`` frames before its masks mean anything (during those the
silhouette cues are uninformative and the tracker leans on edges and colour).

Cameras come from each frame set's views (``CameraView.camera``); they must be the same
cameras, in the same order, as at initialisation.

Confidence and track loss: the paper's global likelihood ``G = exp(-(miss/on)/0.25)``
measures how much of the *foreground* the model fails to explain, so it is 1 when the
subject has left every view (nothing to miss), and the part likelihoods are not much
lower on an empty view either (the room's own edges and colours still "support" a pose:
measured 0.07-0.10 on empty views against 0.08-0.16 while tracking). The tracker's
confidence is therefore ``G`` of the estimate, per camera (its C-th root, G being a product
over the C cameras), times the *foreground support*: the share of points along the
estimate's bones (joints and bone midpoints) that land on the foreground mask, in the
camera where that share is least (of those that see the body). An empty view gives 0, and
so does an estimate that slid along one camera's ray off the subject. When it stays below
``filter.lost_confidence`` for ``filter.lost_frames`` consecutive frame sets the estimate
is flagged ``lost``; the caller decides how to :meth:`Tracker.reinitialise`.

Determinism: one ``numpy.random.Generator`` seeded from ``config.seed`` at construction
drives every draw, so the same configuration and input give identical estimates.

The tracker imports no ROS module and nothing from ``hppf_ros.data``.
"""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from threadpoolctl import threadpool_limits

from hppf_ros.config import TrackerConfig, check_config
from hppf_ros.detect.detector import weakest_camera_support
from hppf_ros.errors import HppfError
from hppf_ros.estimate import Estimate
from hppf_ros.filters import make_filter
from hppf_ros.filters.base import ParticleFilter
from hppf_ros.filters.counting import CountingLikelihood
from hppf_ros.filters.protocols import ALL_PARTS, FILTER_STAGES, Evaluations, Refined
from hppf_ros.frame import FrameSet
from hppf_ros.joints import N_JOINTS
from hppf_ros.likelihood.facing import make_body_likelihood
from hppf_ros.model.fit import fit_pose, fit_shape
from hppf_ros.model.kinematics import joint_positions
from hppf_ros.model.params import N_PARAMS, check_params
from hppf_ros.model.shape import BodyShape
from hppf_ros.motion import ActionPrimitiveModel, MotionModel
from hppf_ros.observe import Observation, Observer, Region, observe_frame_set, region_around

#: Previous estimates kept for the motion model (more than any useful AP length D).
HISTORY_LENGTH = 32

#: Fewest cameras a frame set needs to be tracked (of more initial cameras): one view
#: leaves the depth along its rays unobserved.
MIN_VIEWS = 2

#: The region a camera is observed in while tracking: the pixel extent of every pose the
#: last frame set's global likelihood weighed (``BodyLikelihood.body_extent``), grown by
#: this share of its size on each side and then by ``REGION_MARGIN_PX``. It has to hold
#: the next cloud's footprints and the boxes around them where the global likelihood
#: counts foreground (``likelihood.bbox_growth`` of a pose's size) after the body moved.
REGION_GROWTH = 0.3
REGION_MARGIN_PX = 16


class TrackerError(HppfError, RuntimeError):
    """The tracker was used out of order or given frame sets it cannot track."""


class Tracker:
    """Configure once, ``initialise`` on a pose, then ``step`` frame set by frame set."""

    def __init__(self, config: TrackerConfig | None = None,
                 apm: ActionPrimitiveModel | None = None) -> None:
        self.config = TrackerConfig() if config is None else config
        cfg = self.config
        # One BLAS thread, process-wide (BLAS pools are per process): a frame makes
        # thousands of small BLAS products (projections, the motion model) on which
        # OpenBLAS threads only wait for each other; on the shared 2-core machine they
        # made a 200k-point projection's median 5x slower (7.5 against 1.5 ms).
        threadpool_limits(limits=1, user_api="blas")
        # A config built in code (dataclasses.replace, attribute writes) skipped the
        # check that YAML, ROS parameters and flags get: one gate before any allocation.
        check_config(cfg)
        self.motion = (MotionModel(apm, cfg.motion) if apm is not None
                       else MotionModel.from_config(cfg.motion))
        self.apm = self.motion.apm
        self.rng = np.random.default_rng(cfg.seed)
        self._backgrounds: dict[str, object] = {}
        self.observers: dict[str, Observer] = {}
        self.camera_names: list[str] = []
        self.shape: BodyShape | None = None
        self.likelihood = None
        self.filter: ParticleFilter | None = None
        self.history: list[np.ndarray] = []
        self.low_confidence_frames = 0
        self._observations: list[Observation] = []
        #: the initial pose and its frame set's observations (for :meth:`set_shape`)
        self._start: tuple[np.ndarray, list[Observation]] | None = None
        #: Observe each camera in a region around the body while tracking (see
        #: :meth:`observation_regions`); False observes every image whole.
        self.observe_regions = True

    # -- set-up ------------------------------------------------------------------------

    def set_background(self, camera: str, frames: object) -> None:
        """Background frames of ``camera``: its Gaussian model from the next observation on.

        One set ``(N, H, W, 3)`` uint8 RGB (or a sequence of such frames), or a list of sets.
        Before ``camera`` was first observed this only records the frames (its observer is
        built with them). After, the camera's observer is replaced at once, so a running
        track uses the Gaussian model from its next :meth:`step` without a
        re-initialisation: background frames that reach a live node after tracking started
        refine its model instead of holding tracking back. The model is learnt here, in the
        caller's thread; the observer swap is one dict assignment, so a step running in
        another thread observes each camera with one model or the other, never a mix.
        ``ObserveError`` if the frames do not fit the camera's image size.
        """
        old = self.observers.get(camera)
        if old is not None:
            self.observers[camera] = Observer(camera, self.config.observe, background=frames,
                                              shape=old.shape)
        self._backgrounds[camera] = frames

    def _pose_params(self, pose: np.ndarray, shape: BodyShape | None
                     ) -> tuple[np.ndarray, BodyShape]:
        pose = np.asarray(pose, dtype=float)
        if pose.shape == (N_JOINTS, 3):
            shape = shape if shape is not None else fit_shape(pose[None])
            return fit_pose(pose, shape), shape
        if pose.shape == (N_PARAMS,):
            shape = shape if shape is not None else self.shape
            if shape is None:
                raise TrackerError("initialise: a (24,) parameter pose needs a body shape "
                                   "(pass shape=, or give 15 joints to fit one)")
            return check_params(pose, "pose"), shape
        raise TrackerError(f"initialise: pose must be ({N_JOINTS}, 3) joints in metres or "
                           f"({N_PARAMS},) parameters, got shape {pose.shape}")

    def _observers(self, frame_set: FrameSet) -> None:
        for view in frame_set.views:
            if view.name not in self.observers:
                self.observers[view.name] = Observer(
                    view.name, self.config.observe, background=self._backgrounds.get(view.name),
                    shape=(view.camera.height, view.camera.width))

    def observe(self, frame_set: FrameSet) -> list[Observation]:
        """Observations of ``frame_set`` (view order) without stepping: for a detector.

        Builds the cameras' observers on first use. Pass the result to :meth:`initialise`
        to start on the same frame set: an adaptive background model learns from every
        image it observes, so a frame set is observed once.
        """
        self._observers(frame_set)
        return observe_frame_set(frame_set, self.observers)

    def initialise(self, frame_set: FrameSet, pose: np.ndarray,
                   shape: BodyShape | None = None,
                   observations: list[Observation] | None = None) -> Estimate:
        """Start tracking at ``pose`` in ``frame_set`` (its estimate is the fitted pose).

        ``pose``: the 15 HumanEva joints ``(15, 3)`` in metres (the body shape and the 24
        parameters are fitted to them) or ``(24,)`` parameters with ``shape`` (or the shape
        of an earlier initialisation). The frame's images give the reference colours.
        ``observations``: :meth:`observe` of this frame set, if already made.
        """
        start = time.perf_counter()
        params, shape = self._pose_params(pose, shape)
        self.shape = shape
        self.camera_names = frame_set.camera_names
        if not self.camera_names:
            raise TrackerError(f"frame set {frame_set.stamp_ns}: no camera views")
        self._observers(frame_set)
        self.likelihood = make_body_likelihood(shape, [v.camera for v in frame_set.views],
                                               self.config.likelihood, self.config.model,
                                               self.config.observe)
        obs_start = time.perf_counter()
        self._observations = (observe_frame_set(frame_set, self.observers)
                              if observations is None else list(observations))
        self.likelihood.set_observations(self._observations)
        observation_ms = (time.perf_counter() - obs_start) * 1e3
        self.likelihood.set_reference_colours(params)
        self._start = (params.astype(float), list(self._observations))
        self.filter = make_filter(self.config.algorithm, self.config.filter, self.likelihood,
                                  self.motion, shape, self.config.particles)
        self.filter.initialise(params)
        self.history = [params.astype(float)]
        self.low_confidence_frames = 0
        timings = dict.fromkeys(FILTER_STAGES, 0.0)
        timings["observation"] = observation_ms
        return self._report(frame_set, params, timings, start, {"part": 0, "body": 0})

    def reinitialise(self, frame_set: FrameSet, pose: np.ndarray) -> Estimate:
        """Restart at ``pose`` (joints or parameters) with the same body shape and observers.

        Background models keep what they learnt; the history and the loss count restart.
        """
        if self.shape is None:
            raise TrackerError("reinitialise() before initialise()")
        return self.initialise(frame_set, pose, shape=self.shape)

    def set_shape(self, shape: BodyShape, root_height_scale: float = 1.0) -> None:
        """Track on with ``shape``: the particles (angles and root) are kept.

        The likelihood is rebuilt for ``shape``, its colour references taken again at the
        initial pose on the initial frame set's observations (the same pixels as at
        :meth:`initialise`, seen through the new shape); particles' and history's pelvis
        heights are scaled by ``root_height_scale`` (a body grown about the floor). For a
        shape refined while tracking (``detect.shape_refine``).
        """
        if self.filter is None or self._start is None:
            raise TrackerError("set_shape() before initialise()")
        lift = np.ones(N_PARAMS)
        lift[2] = root_height_scale
        params, observations = self._start
        self.likelihood = make_body_likelihood(shape, self.likelihood.cameras,
                                               self.config.likelihood, self.config.model,
                                               self.config.observe)
        self.likelihood.set_observations(observations)
        self.likelihood.set_reference_colours(params * lift)
        self.likelihood.set_observations(self._observations)
        self.filter.likelihood = self.likelihood
        self.shape = self.filter.shape = shape
        self.filter.particles = self.filter.particles * lift
        self.history = [h * lift for h in self.history]

    @property
    def observations(self) -> list[Observation]:
        """The last frame set's observations (view order)."""
        return list(self._observations)

    # -- tracking ----------------------------------------------------------------------

    def _check_views(self, frame_set: FrameSet) -> None:
        """A frame set may lack cameras that stopped or lag, down to ``MIN_VIEWS``.

        The cameras it has must be ones the tracker was initialised with, in that order:
        the likelihood then weighs those only (``BodyLikelihood.set_observations``).
        """
        names = frame_set.camera_names
        order = {n: i for i, n in enumerate(self.camera_names)}
        positions = [order.get(n, -1) for n in names]
        if -1 in positions or positions != sorted(set(positions)):
            raise TrackerError(f"frame set {frame_set.stamp_ns}: cameras {names}, the tracker "
                               f"was initialised with {self.camera_names} (a subset of them, "
                               f"in that order, is accepted)")
        if len(names) < min(MIN_VIEWS, len(self.camera_names)):
            raise TrackerError(f"frame set {frame_set.stamp_ns}: cameras {names}, at least "
                               f"{MIN_VIEWS} of {self.camera_names} are needed to track")

    def step(self, frame_set: FrameSet) -> Estimate:
        """Observe ``frame_set``, run the filter, return the estimate.

        ``frame_set`` may lack some of the initial cameras (see :meth:`_check_views`): the
        filter then weighs the cameras it has, and takes the others back when they return.
        """
        if self.filter is None:
            raise TrackerError("step() before initialise()")
        self._check_views(frame_set)
        start = time.perf_counter()
        observations = observe_frame_set(frame_set, self.observers,
                                         self.observation_regions(frame_set))
        self.likelihood.set_observations(observations)
        self._observations = observations
        observation_ms = (time.perf_counter() - start) * 1e3
        history = np.stack(self.history)
        result = self.filter.step(history, self.rng)
        self.history.append(result.params if result.filtered is None else result.filtered)
        del self.history[:-HISTORY_LENGTH]
        timings = dict(result.timings_ms)
        timings["observation"] = observation_ms
        return self._report(frame_set, result.params, timings, start,
                            result.evaluations.as_dict(), result.refined)

    def observation_regions(self, frame_set: FrameSet) -> dict[str, Region] | None:
        """Per camera, the pixel box to observe ``frame_set`` in; None: whole images.

        Around where the filter looked in the last frame set (``REGION_GROWTH``,
        ``REGION_MARGIN_PX``): the body covers a few percent of each image, and the maps
        are the full-frame ones inside (``Observer.observe``). Whole images right after
        (re-)initialisation, for a camera the last frame set lacked, while the confidence
        is below ``filter.lost_confidence`` (the filter may be searching away from its
        cloud) and with ``observe_regions`` False.
        """
        if not self.observe_regions or self.low_confidence_frames > 0 or self.likelihood is None:
            return None
        extents = self.likelihood.body_extent()
        return {view.name: region_around(extents[view.name], REGION_GROWTH, REGION_MARGIN_PX,
                                         (view.camera.height, view.camera.width))
                for view in frame_set.views if view.name in extents}

    def _report(self, frame_set: FrameSet, params: np.ndarray, timings: dict[str, float],
                start: float, evaluations: dict[str, int], known: Refined | None = None
                ) -> Estimate:
        """The estimate of ``params``; ``known`` carries its likelihood terms if evaluated."""
        est_start = time.perf_counter()
        single = params[None].astype(float)
        if known is not None and known.log_parts is not None:
            log_parts, log_glob = np.asarray(known.log_parts, float), float(known.log_global)
        else:
            counted = CountingLikelihood(self.likelihood)
            log_parts = np.asarray(counted.log_parts(single, ALL_PARTS), dtype=float)[0]
            log_glob = float(np.asarray(counted.log_global(single), dtype=float)[0])
            evaluations = (Evaluations(**evaluations) + counted.evaluations).as_dict()
        parts = np.exp(log_parts)
        joints = joint_positions(single, self.shape)[0]
        # Per camera (G is a product over the cameras weighed), so a frame set without a
        # camera is as confident as the cameras it has.
        confidence = (float(np.exp(log_glob / len(frame_set.views)))
                      * self.foreground_support(joints, frame_set))
        if confidence < self.config.filter.lost_confidence:
            self.low_confidence_frames += 1
        else:
            self.low_confidence_frames = 0
        timings["estimate"] = timings.get("estimate", 0.0) + (time.perf_counter() - est_start) * 1e3
        timings["total"] = (time.perf_counter() - start) * 1e3
        return Estimate(
            stamp_ns=int(frame_set.stamp_ns), frame=int(frame_set.frame),
            params=np.asarray(params, dtype=float).copy(),
            joints15=joints,
            part_confidence=parts, confidence=confidence,
            action_primitives=self.action_primitives(params),
            timings_ms=timings, evaluations=evaluations,
            lost=self.low_confidence_frames >= self.config.filter.lost_frames)

    def foreground_support(self, joints15: np.ndarray, frame_set: FrameSet) -> float:
        """The skeleton's foreground share, weakest camera (:func:`weakest_camera_support`)."""
        return weakest_camera_support(joints15, [v.camera for v in frame_set.views],
                                      self._observations)

    def action_primitives(self, params: np.ndarray) -> dict[str, int]:
        """Cluster id the estimate matches, per BFV (empty without a model or history)."""
        if self.apm is None or len(self.history) < self.apm.length:
            return {}
        # The estimate's AP: the D - 1 estimates before it, then the estimate itself.
        before = np.stack(self.history[-self.apm.length:-1])
        matches = self.apm.match(before, np.asarray(params, float)[None])
        return {name: int(ids[0]) for name, (ids, _sim) in matches.items()}

    @property
    def lost(self) -> bool:
        """Whether the last estimate was flagged lost."""
        return self.low_confidence_frames >= self.config.filter.lost_frames

    @property
    def cameras(self) -> Sequence[str]:
        """Camera names the tracker was initialised with, in view order."""
        return tuple(self.camera_names)
