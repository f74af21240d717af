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

"""One configuration object for every tunable, filled from YAML, ROS parameters or CLI flags.

The tree of dataclasses below is the single source of truth. ``flatten`` gives the dotted
names (``observe.edge_threshold``) that the node declares as ROS parameters and that
``config/tracker.yaml`` nests; ``from_flat`` and ``from_mapping`` fill the same object back.
Every leaf is a bool, int, float, str or a list of those, so it maps onto a ROS parameter.

Every leaf also carries its :class:`Constraint` (field metadata ``"constraint"``): a
one-sentence description and the values the code that consumes it can run with (a range,
choices, list lengths). :func:`check_config` checks all of them, and every way in
(``from_mapping``, ``from_flat``, ``with_overrides``, ``load_yaml``) calls it, so a bad
value from YAML, a ROS parameter or a CLI flag is refused, naming the dotted key, before
anything is allocated. The ROS parameter descriptors (``hppf_ros.ros.params``) and
``docs/configuration.md`` are built from the same metadata.
"""

from __future__ import annotations

import dataclasses
import difflib
import fnmatch
import math
import types
import typing
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import Any, TypeVar

from hppf_ros import limits
from hppf_ros.errors import HppfError
from hppf_ros.model.params import PARAM_NAMES, PARTITIONS
from hppf_ros.model.shape import PART_NAMES
from hppf_ros.node_params import NODE_ONLY_PATTERNS, NODE_PARAMETERS

T = TypeVar("T")

#: Choices of the string-valued keys (the consumers dispatch on these names).
ALGORITHMS: tuple[str, ...] = ("hppf", "apf", "sir")
ADAPTIVE_METHODS: tuple[str, ...] = ("mog2", "knn")
COLOUR_SPACES: tuple[str, ...] = ("hsv", "rgb")
NUDGE_BY: tuple[str, ...] = ("last", "level")
GLOBAL_WEIGHTS: tuple[str, ...] = ("global", "global_parts")
DTYPES: tuple[str, ...] = ("float32", "float64")
#: Level 1 always weighs the torso; ``filter.level1_parts`` names the parts added to it.
LEVEL1_EXTRA_PARTS: tuple[str, ...] = tuple(p for p in PART_NAMES if p != "torso")
#: The colour label image is int16, so the bins' product must stay below 2**15.
MAX_COLOUR_BINS = 32767


class ConfigError(HppfError, ValueError):
    """A configuration value or key is wrong; the message names the dotted key."""


def _number(v: float) -> str:
    """``2``, ``0.5``, ``100000`` rather than ``2.0`` or ``1e+05`` in messages and docs."""
    if float(v).is_integer() and abs(v) < 1e15:
        return str(int(v))
    return repr(float(v))


@dataclasses.dataclass(frozen=True)
class Constraint:
    """What one configuration leaf may hold; for a list, ``low``..``choices`` apply per item.

    ``low_open`` / ``high_open`` make an end exclusive (``survival`` in (0, 1]).
    ``length``: the exact list length; ``same_length_as``: a sibling leaf (same section)
    whose list must be as long; ``distinct``: no repeated items.
    """

    description: str
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    choices: tuple[str, ...] = ()
    length: int | None = None
    same_length_as: str | None = None
    distinct: bool = False

    @property
    def ranged(self) -> bool:
        """Whether a numeric range is set (either end)."""
        return self.low is not None or self.high is not None

    def range_text(self) -> str:
        """The range in interval notation, ``(0, 1]``; '' without one."""
        if not self.ranged:
            return ""
        lo = "-inf" if self.low is None else _number(self.low)
        hi = "inf" if self.high is None else _number(self.high)
        return (f"{'(' if self.low_open or self.low is None else '['}{lo}, "
                f"{hi}{')' if self.high_open or self.high is None else ']'}")

    def allowed(self) -> str:
        """Every rule in words: ``in (0, 1]``, ``one of hppf, apf, sir``, ``3 items``."""
        rules = []
        if self.ranged:
            rules.append(f"in {self.range_text()}")
        if self.choices:
            rules.append(f"one of {', '.join(self.choices)}")
        if self.length is not None:
            rules.append(f"exactly {self.length} items")
        if self.same_length_as:
            rules.append(f"as many items as {self.same_length_as}")
        if self.distinct:
            rules.append("no repeats")
        return "; ".join(rules)

    def item_ok(self, value: Any) -> bool:
        """Whether one scalar (or one list item) satisfies the range and choices."""
        if self.choices and value not in self.choices:
            return False
        if self.ranged and not isinstance(value, str):
            if not math.isfinite(value):
                return False
            if self.low is not None and (value <= self.low if self.low_open
                                         else value < self.low):
                return False
            if self.high is not None and (value >= self.high if self.high_open
                                          else value > self.high):
                return False
        return True

    def check(self, key: str, value: Any) -> None:
        """``ConfigError`` naming ``key``, the value and the rule it breaks (no type check)."""
        if not isinstance(value, list | tuple):
            if not self.item_ok(value):
                what = f"a value {self.allowed()}" if self.ranged else self.allowed()
                raise ConfigError(f"{key}: got {value!r}, expected {what}")
            return
        if self.length is not None and len(value) != self.length:
            raise ConfigError(f"{key}: got {len(value)} items {list(value)!r}, expected "
                              f"exactly {self.length}")
        if self.distinct and len(set(value)) != len(value):
            raise ConfigError(f"{key}: got {list(value)!r}, expected no repeated items")
        for i, item in enumerate(value):
            if not self.item_ok(item):
                what = "one of " + ", ".join(self.choices) if self.choices else \
                    f"a value in {self.range_text()}"
                raise ConfigError(f"{key}[{i}]: got {item!r}, expected {what}")


def _leaf(default: Any, description: str, **rules: Any) -> Any:
    """A dataclass field with its constraint as metadata (lists get a default factory)."""
    meta = {"constraint": Constraint(description, **rules)}
    if isinstance(default, list):
        return dataclasses.field(default_factory=lambda: list(default), metadata=meta)
    return dataclasses.field(default=default, metadata=meta)


#: Measurement points per part: the particle budget below scales with their sum.
_POINTS = (1, 1000)
_PROBABILITY = {"low": 0.0, "high": 1.0}
_FRACTION = {"low": 0.0, "high": 1.0, "low_open": True}
_SIGMA = {"low": 0.0, "high": 10.0}

# Memory budgets (derivation and measurement in docs/configuration.md). The likelihood's
# working arrays grow with particles x points x cameras: bytes per particle, per
# measurement point of a part, per part (10, one batched call) and per camera at
# likelihood.dtype float64; and, for the global term, per particle, per area sample of a
# part and per camera. Both must fit MEMORY_BUDGET_BYTES, two thirds of a 24 GiB machine,
# with BUDGET_CAMERAS cameras.
LIKELIHOOD_BYTES_PER_POINT = 102
GLOBAL_BYTES_PER_SAMPLE = 25
MEMORY_BUDGET_BYTES = 16 * 2**30
BUDGET_CAMERAS = 4
_PARTS = len(PART_NAMES)
#: ``particles x (model.interior_points + model.outline_points)`` at most this.
MAX_PARTICLE_POINTS = MEMORY_BUDGET_BYTES // (LIKELIHOOD_BYTES_PER_POINT * _PARTS
                                              * BUDGET_CAMERAS)
#: ``particles x global_samples_along x global_samples_across`` at most this.
MAX_PARTICLE_SAMPLES = MEMORY_BUDGET_BYTES // (GLOBAL_BYTES_PER_SAMPLE * _PARTS
                                               * BUDGET_CAMERAS)
#: The particles bound: the point budget at the default 24 + 16 points per part.
MAX_PARTICLES = 100_000


@dataclasses.dataclass
class ModelConfig:
    """Body model sampling (measurement points per part)."""

    interior_points: int = _leaf(
        24, "Measurement points inside each part's frustum (silhouette and colour cues).",
        low=_POINTS[0], high=_POINTS[1])
    outline_points: int = _leaf(
        16, "Measurement points on each part's surface rings (edge cue).",
        low=_POINTS[0], high=_POINTS[1])


@dataclasses.dataclass
class ObserveConfig:
    """Per-camera observation: foreground, edges, colour (see ``hppf_ros.observe``).

    Risks are given as log10 because YAML 1.1 reads ``1e80`` as a string and the values
    span 80 decades; a pixel is foreground when its background likelihood is below
    ``1 / (256**3 * 10**log10_risk)`` (HumanEva ``BackgroundSubtraction.m``). The defaults
    are HumanEva-II's C1..C4 risks; other cameras get ``bg_default_log10_risk`` (risk 1,
    the HumanEva-I default).
    """

    edge_threshold: float = _leaf(
        0.02, "Sobel magnitude (normalised to [0, 1]) above which a pixel is an edge.",
        **_PROBABILITY)
    min_blob_px: int = _leaf(
        10, "Foreground blobs smaller than this many pixels are removed.",
        low=0, high=limits.MAX_IMAGE_PIXELS)
    keep_largest_blob: bool = _leaf(
        False, "Keep only the largest foreground blob of each camera.")
    bg_risk_cameras: list[str] = _leaf(
        ["C1", "C2", "C3", "C4"], "Camera names whose background risk bg_log10_risk gives.",
        same_length_as="bg_log10_risk", distinct=True)
    bg_log10_risk: list[float] = _leaf(
        [80.0, 60.0, 30.0, 80.0], "log10 of the background risk of each bg_risk_cameras entry.",
        low=-300.0, high=300.0, same_length_as="bg_risk_cameras")
    bg_default_log10_risk: float = _leaf(
        0.0, "log10 of the background risk of cameras not in bg_risk_cameras.",
        low=-300.0, high=300.0)
    adaptive_method: str = _leaf(
        "mog2", "OpenCV background subtractor when no background frames are given.",
        choices=ADAPTIVE_METHODS)
    adaptive_history: int = _leaf(
        100, "Frames the adaptive background model remembers.", low=1, high=100_000)
    adaptive_threshold: float = _leaf(
        16.0, "MOG2 varThreshold or KNN dist2Threshold (squared distance).",
        low=0.0, high=1e6)
    adaptive_learning_rate: float = _leaf(
        -1.0, "Adaptive model learning rate per frame; -1 lets OpenCV choose.",
        low=-1.0, high=1.0)
    adaptive_warmup_frames: int = _leaf(
        10, "Frames the adaptive model learns before its foreground is used.",
        low=1, high=100_000)
    foreground_blur_sigma_px: float = _leaf(
        2.0, "Gaussian blur of the foreground mask into the foreground map [px]; 0 = none.",
        low=0.0, high=1000.0)
    edge_distance_scale_px: float = _leaf(
        3.0, "Distance [px] over which the edge map falls off from an edge.",
        low=0.0, high=1000.0, low_open=True)
    colour_space: str = _leaf(
        "hsv", "Colour space of the colour histograms.", choices=COLOUR_SPACES)
    colour_bins: list[int] = _leaf(
        [8, 4, 4], f"Histogram bins per channel; their product at most {MAX_COLOUR_BINS}.",
        low=1, high=256, length=3)


@dataclasses.dataclass
class MotionConfig:
    """Motion update (see ``hppf_ros.motion``): action primitive model and Gaussian diffusion.

    ``clusters`` C and ``length`` D are the APM's training settings (``hppf train-apm``
    defaults; a loaded model must have this D). ``apm_path`` '' uses the shipped model;
    ``use_apm`` false gives plain diffusion. Per particle and step the AP prediction is used
    with ``switching_probability`` (the paper: equal probability), else diffusion; an AP
    prediction uses the difference form (7) with ``difference_probability``, else the NBFV
    form (6); a limb partition uses its two segment BFVs instead of the limb BFV with
    ``segment_probability``. ``heating`` H scales the cluster spread. Diffusion standard
    deviations per 20 fps frame, by parameter kind (m or rad). A diffused particle of a
    partition in ``velocity_partitions`` also moves its angles by the estimates' mean
    change over the last ``velocity_frames`` frames with ``velocity_probability`` (fast
    turns and punches outrun the diffusion; ``hppf_ros.motion.switching``).
    ``velocity_reference`` r0 > 0 scales that share by the partition's speed: the full
    ``velocity_probability`` once a column moves by r0 diffusion sds per frame, less in
    proportion below (a slow limb keeps still particles); 0 = the fixed share.
    ``velocity_torso_cap`` caps the torso's share in its heading, ``velocity_spine_cap``
    in its spine lean (1 = no cap). The defaults (0.75 from one sd per frame, the torso at
    most 0.5 in both) are measured in docs/accuracy.md.
    """

    clusters: int = _leaf(
        80, "Action primitive clusters C per BFV kind (training).", low=1, high=10_000)
    length: int = _leaf(
        3, "Action primitive length D; at most the 32 estimates the tracker keeps.",
        low=1, high=32)
    apm_path: str = _leaf(
        "", "Action primitive model file (.npz); '' = the shipped model.")
    use_apm: bool = _leaf(True, "Use the action primitive model; false = plain diffusion.")
    heating: float = _leaf(
        1.0, "Heating H: scale of the AP clusters' spread.", low=0.0, high=1000.0)
    switching_probability: float = _leaf(
        0.5, "Probability per particle and step of the AP prediction instead of diffusion.",
        **_PROBABILITY)
    difference_probability: float = _leaf(
        0.5, "Probability of the difference form (7) of an AP prediction, else NBFV (6).",
        **_PROBABILITY)
    segment_probability: float = _leaf(
        0.5, "Probability that a limb uses its two segment BFVs instead of the limb BFV.",
        **_PROBABILITY)
    diffusion_position_m: float = _leaf(
        0.05, "Diffusion standard deviation of the root position per frame [m].", **_SIGMA)
    diffusion_yaw_rad: float = _leaf(
        0.05, "Diffusion standard deviation of the body yaw per frame [rad].", **_SIGMA)
    diffusion_spine_rad: float = _leaf(
        0.05, "Diffusion standard deviation of the spine angles per frame [rad].", **_SIGMA)
    diffusion_head_rad: float = _leaf(
        0.03, "Diffusion standard deviation of the neck angles per frame [rad].", **_SIGMA)
    diffusion_arm_rad: float = _leaf(
        0.1, "Diffusion standard deviation of the arm angles per frame [rad].", **_SIGMA)
    diffusion_leg_rad: float = _leaf(
        0.1, "Diffusion standard deviation of the leg angles per frame [rad].", **_SIGMA)
    velocity_probability: float = _leaf(
        0.75, "Probability per diffused particle of also moving its angles by the recent "
        "angular velocity of the estimates.", **_PROBABILITY)
    velocity_frames: int = _leaf(
        2, "Estimates the angular velocity is averaged over; the tracker keeps 32.",
        low=1, high=31)
    velocity_partitions: list[str] = _leaf(
        list(PARTITIONS),
        "Partitions whose diffused particles may move by the angular velocity.",
        choices=PARTITIONS, distinct=True)
    velocity_reference: float = _leaf(
        1.0, "Speed r0 [diffusion sds per frame] at which a partition's velocity share "
        "reaches velocity_probability (less in proportion below); 0 = a fixed share.",
        low=0.0, high=100.0)
    velocity_torso_cap: float = _leaf(
        0.5, "Highest velocity share of the torso's heading (body_yaw), whatever its "
        "speed; 1 = no cap, the heading's share as any partition's.", **_PROBABILITY)
    velocity_spine_cap: float = _leaf(
        0.5, "Highest velocity share of the torso's spine lean (spine_tilt, spine_azimuth), "
        "whatever its speed; 1 = no cap, the spine's share as any partition's.",
        **_PROBABILITY)


@dataclasses.dataclass
class FilterConfig:
    """The filters' schedule and estimate (see ``hppf_ros.filters``).

    ``survival``: fraction of particles (best by weight) allowed to survive a resampling,
    the paper's 80 %. ``velocity_gain``: every particle's root x and y first move by
    this fraction of the estimated velocity, the mean frame-to-frame change over the last
    ``velocity_frames`` estimates (constant velocity; 0 = the paper's pure diffusion).
    ``level1_global``: level 1 (torso/global) is also weighed by the
    global likelihood G (the torso alone says little about where the body is; costs P more
    body evaluations). ``level1_parts``: body parts (``hppf_ros.model.shape.PART_NAMES``)
    weighed at level 1 besides the torso, at the values the particles carry from the last
    frame, e.g. the head and thighs, which hang from the torso and the pelvis and pin them
    down where the torso's own large frustum barely moves its score (costs P part
    evaluations per part; level 1 then resamples whole particles). ``nudge_scale``: the
    last partition of levels 2 and 3 also diffuses the level-1 parameters by this fraction
    of their motion diffusion. ``nudge_by``: which weights resample those nudged level-1
    columns: ``"last"``, the last partition's (head, right leg), or ``"level"``, the product
    of all the level's partition weights (every partition of the level is then weighed on
    the nudged particles; the arms and legs judge the torso's yaw and position far better
    than the head or one leg). ``global_weight``:
    ``"global"`` weighs the global evaluation by pi(p) G(p) only (the paper),
    ``"global_parts"`` also by the partition likelihoods each particle carries from its
    levels (no extra evaluations). ``estimate_radius_m``: particles whose mean joint
    distance to the mode is at most this are averaged into the estimate. APF: ``apf_layers``
    annealing layers, each layer's exponent chosen by bisection in ``[0, apf_beta_max]`` so
    that the effective sample size is ``apf_survival_target`` of the particles, diffusion
    multiplied by ``apf_diffusion_decay`` per layer. Track loss: confidence below
    ``lost_confidence`` for ``lost_frames`` consecutive frames. Refinement of the reported
    estimate (``hppf_ros.filters.refine``): ``refine_rounds`` rounds of a coordinate search
    over the parameters ``refine_columns`` (empty = off), ``refine_steps`` candidates each
    over +-``refine_position_m`` (m) or +-``refine_angle_rad`` (rad), the spans shrinking by
    ``refine_shrink`` per round, scored by the whole-body likelihood; the particles'
    refined columns then move by ``refine_feedback`` times the change.
    """

    survival: float = _leaf(
        0.8, "Fraction of particles (best by weight) allowed to survive a resampling.",
        **_FRACTION)
    velocity_gain: float = _leaf(
        1.0, "Fraction of the estimated root velocity every particle first moves by.",
        low=0.0, high=10.0)
    velocity_frames: int = _leaf(
        3, "Estimates the velocity is averaged over; the tracker keeps 32.", low=1, high=31)
    nudge_scale: float = _leaf(
        0.25, "Diffusion of the level-1 columns by levels 2 and 3, x their motion diffusion.",
        low=0.0, high=10.0)
    nudge_by: str = _leaf(
        "level", "Which weights resample the nudged level-1 columns.", choices=NUDGE_BY)
    level1_global: bool = _leaf(
        False, "Also weigh level 1 by the global likelihood G.")
    level1_parts: list[str] = _leaf(
        ["left_thigh", "right_thigh"], "Body parts weighed at level 1 besides the torso.",
        choices=LEVEL1_EXTRA_PARTS, distinct=True)
    global_weight: str = _leaf(
        "global", "Weights of the global evaluation: G only, or also the partition terms.",
        choices=GLOBAL_WEIGHTS)
    estimate_radius_m: float = _leaf(
        0.1, "Particles within this mean joint distance of the mode form the estimate [m].",
        low=0.0, high=100.0)
    apf_layers: int = _leaf(5, "APF annealing layers.", low=1, high=1000)
    apf_survival_target: float = _leaf(
        0.5, "APF: effective sample size per layer, as a fraction of the particles.",
        **_FRACTION)
    apf_beta_max: float = _leaf(
        64.0, "APF: largest annealing exponent the bisection may choose.", low=0.0, high=1e9)
    apf_diffusion_decay: float = _leaf(
        0.5, "APF: diffusion factor per layer.", **_PROBABILITY)
    lost_confidence: float = _leaf(
        0.1, "Confidence below which a frame counts towards track loss.", **_PROBABILITY)
    lost_frames: int = _leaf(
        5, "Consecutive low-confidence frames that make the track lost.",
        low=1, high=limits.MAX_FRAMES)
    refine_columns: list[str] = _leaf(
        ["root_x", "root_y", "root_z", "body_yaw", "left_hip_flexion", "left_knee_flexion",
         "right_hip_flexion", "right_knee_flexion"],
        "Body parameters the estimate's refinement searches; empty = no refinement.",
        choices=PARAM_NAMES, distinct=True)
    refine_rounds: int = _leaf(2, "Refinement rounds.", low=0, high=100)
    refine_steps: int = _leaf(3, "Refinement candidates per parameter and round.",
                              low=2, high=101)
    refine_position_m: float = _leaf(
        0.04, "Refinement half-span of a position parameter [m].",
        low=0.0, high=10.0, low_open=True)
    refine_angle_rad: float = _leaf(
        0.14, "Refinement half-span of an angle parameter [rad].",
        low=0.0, high=math.pi, low_open=True)
    refine_shrink: float = _leaf(0.6, "Factor of the refinement spans per round.", **_FRACTION)
    refine_feedback: float = _leaf(
        0.5, "Fraction of the refinement's change the particles' refined columns follow.",
        **_PROBABILITY)


@dataclasses.dataclass
class LikelihoodConfig:
    """Part, partition and global likelihoods (see ``hppf_ros.likelihood``).

    ``sharpness``: s in ``lambda = exp(-(1 - M) R / s)`` per part and camera.
    ``silhouette`` / ``edges`` / ``colour``: which cues enter M and R (equal weights; at
    least one must be on). Edges are off by default: in a textured room the Sobel map has
    edges nearly everywhere except on the untextured body, so outline points placed off the
    body match better than at the truth (measurement in ``docs/configuration.md``).
    ``contour_tolerance``: a surface-ring point counts for the edge cue
    with weight ``1 - |normal . ray| / contour_tolerance`` (0 beyond). ``occluded_penalty``:
    the miss charged for each cue's share of points a nearer part hides (0 = the paper: hidden is
    free, and limbs learn to hide behind the torso). ``global_scale``: the 0.25 of
    ``G = exp(-(miss / on) / global_scale)``; ``bbox_growth``: the model's bounding box is
    grown by this fraction of its size each way. ``global_samples_along`` /
    ``global_samples_across``: the per-part sample grid of the global term's area
    integrals. ``dtype``: ``float32`` (fast) or ``float64`` for the geometry and maps.
    ``facing_weight``: weight of the front/back term (``hppf_ros.likelihood.facing``: the
    colours under the head's front and back against those at the initial pose) added to
    the global likelihood; 0 leaves it out.
    """

    sharpness: float = _leaf(
        0.1, "s in lambda = exp(-(1 - M) R / s) per part and camera.",
        low=0.0, high=1e9, low_open=True)
    silhouette: bool = _leaf(True, "Use the silhouette cue.")
    edges: bool = _leaf(False, "Use the edge cue (off: misleading in textured rooms).")
    colour: bool = _leaf(True, "Use the colour cue.")
    contour_tolerance: float = _leaf(
        0.5, "|normal . ray| at which a surface point stops counting for the edge cue.",
        low=0.0, high=1.0, low_open=True)
    occluded_penalty: float = _leaf(
        0.5, "Miss charged per cue for the share of a part's points a nearer part hides.",
        low=0.0, high=10.0)
    global_scale: float = _leaf(
        0.25, "Scale of G = exp(-(miss / on) / global_scale).",
        low=0.0, high=1e9, low_open=True)
    bbox_growth: float = _leaf(
        0.25, "Growth of the model's bounding box each way, as a fraction of its size.",
        low=0.0, high=100.0)
    global_samples_along: int = _leaf(
        8, "Global term: area samples per part along its axis.", low=1, high=1000)
    global_samples_across: int = _leaf(
        4, "Global term: area samples per part across its axis.", low=1, high=1000)
    dtype: str = _leaf("float32", "Float type of the geometry and maps.", choices=DTYPES)
    facing_weight: float = _leaf(
        0.0, "Weight of the front/back head-colour term in the global likelihood; 0 = off.",
        low=0.0, high=100.0)


@dataclasses.dataclass
class TrackerConfig:
    """Root of the configuration tree."""

    seed: int = _leaf(0, "Seed of the tracker's numpy Generator.", low=0, high=2**31 - 1)
    particles: int = _leaf(
        200, f"Particles per filter; at most {MAX_PARTICLES}: the likelihood's arrays take "
        f"{LIKELIHOOD_BYTES_PER_POINT} B per particle, point, part and camera (float64), "
        f"{MAX_PARTICLES} x 40 points x 10 parts x {BUDGET_CAMERAS} cameras fit "
        f"{MEMORY_BUDGET_BYTES // 2**30} GiB of 24.",
        low=2, high=MAX_PARTICLES)
    algorithm: str = _leaf("hppf", "Particle filter.", choices=ALGORITHMS)
    model: ModelConfig = dataclasses.field(default_factory=ModelConfig)
    observe: ObserveConfig = dataclasses.field(default_factory=ObserveConfig)
    motion: MotionConfig = dataclasses.field(default_factory=MotionConfig)
    filter: FilterConfig = dataclasses.field(default_factory=FilterConfig)
    likelihood: LikelihoodConfig = dataclasses.field(default_factory=LikelihoodConfig)


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


def constraints(cls: type = TrackerConfig, prefix: str = "") -> dict[str, Constraint]:
    """``{dotted key: Constraint}`` of every leaf, in declaration order."""
    out: dict[str, Constraint] = {}
    types_ = _field_types(cls)
    for f in dataclasses.fields(cls):
        if _is_dataclass_type(types_[f.name]):
            out.update(constraints(types_[f.name], f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = f.metadata["constraint"]
    return out


def flatten(cfg: Any, prefix: str = "") -> dict[str, Any]:
    """Dotted-name view of a config tree: ``{"observe.edge_threshold": 0.02, ...}``."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(cfg):
        value = getattr(cfg, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(value):
            out.update(flatten(value, key + "."))
        else:
            out[key] = list(value) if isinstance(value, tuple | list) else value
    return out


def _coerce(key: str, value: Any, tp: Any) -> Any:
    origin = typing.get_origin(tp)
    if origin in (list, tuple):
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{key}: expected a list, got {value!r}")
        (item_tp, *_rest) = typing.get_args(tp) or (Any,)
        items = [_coerce(f"{key}[{i}]", v, item_tp) for i, v in enumerate(value)]
        return items if origin is list else tuple(items)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in typing.get_args(tp) if a is not type(None)]
        if value is None:
            return None
        return _coerce(key, value, args[0])
    if tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}: expected true/false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{key}: expected an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{key}: expected a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}: expected a string, got {value!r}")
        return value
    return value


def _budget(key: str, particles: int, units: int, what: str, limit: int,
            bytes_per_unit: int) -> None:
    """Refuse ``particles x units`` above ``limit`` (the memory budget), naming both keys."""
    if particles * units > limit:
        raise ConfigError(
            f"{key}: {particles} particles x {units} {what} = {particles * units} exceeds "
            f"{limit} ({bytes_per_unit} B each per part and camera, {BUDGET_CAMERAS} cameras, "
            f"{MEMORY_BUDGET_BYTES // 2**30} GiB); use fewer particles or {what}")


def _check_section(cfg: Any, prefix: str) -> None:
    """The rules that tie several leaves of one section (or of the root) together."""
    if isinstance(cfg, ObserveConfig):
        n_bins = math.prod(cfg.colour_bins)
        if n_bins > MAX_COLOUR_BINS:
            raise ConfigError(f"{prefix}colour_bins: got {list(cfg.colour_bins)}, whose product "
                              f"{n_bins} exceeds {MAX_COLOUR_BINS} (int16 bin labels)")
    elif isinstance(cfg, LikelihoodConfig):
        if not (cfg.silhouette or cfg.edges or cfg.colour):
            raise ConfigError(f"{prefix}silhouette, {prefix}edges, {prefix}colour: all false, "
                              f"expected at least one cue on")
    elif isinstance(cfg, TrackerConfig):
        points = cfg.model.interior_points + cfg.model.outline_points
        _budget(f"{prefix}particles", cfg.particles, points,
                "model.interior_points + model.outline_points", MAX_PARTICLE_POINTS,
                LIKELIHOOD_BYTES_PER_POINT)
        samples = cfg.likelihood.global_samples_along * cfg.likelihood.global_samples_across
        _budget(f"{prefix}particles", cfg.particles, samples,
                "likelihood.global_samples_along x likelihood.global_samples_across",
                MAX_PARTICLE_SAMPLES, GLOBAL_BYTES_PER_SAMPLE)


def check_config(cfg: Any, prefix: str = "") -> None:
    """Check every leaf of ``cfg`` (a config dataclass, any section) against its constraint.

    Raises ``ConfigError`` naming the dotted key, the bad value and what is allowed: types,
    ranges, choices, list lengths, then the rules tying leaves together (bg_risk_cameras vs
    bg_log10_risk, the colour bins' product, at least one cue, the particle memory budgets).
    Called by every constructor of a config, so only checked configs reach the tracker.
    """
    types_ = _field_types(type(cfg))
    for f in dataclasses.fields(cfg):
        key, value = f"{prefix}{f.name}", getattr(cfg, f.name)
        if _is_dataclass_type(types_[f.name]):
            if not isinstance(value, types_[f.name]):
                raise ConfigError(f"{key}: expected a {types_[f.name].__name__} section, "
                                  f"got {value!r}")
            check_config(value, key + ".")
            continue
        value = _coerce(key, value, types_[f.name])
        rule: Constraint = f.metadata["constraint"]
        rule.check(key, value)
        if rule.same_length_as is not None:
            other = getattr(cfg, rule.same_length_as)
            if len(value) != len(other):
                raise ConfigError(f"{key}: got {len(value)} items, but "
                                  f"{prefix}{rule.same_length_as} has {len(other)}; expected "
                                  f"the same number")
    _check_section(cfg, prefix)


def unknown_key(dotted: str, extra: tuple[str, ...] = ()) -> ConfigError:
    """The error of an unknown key, suggesting the nearest known one (difflib)."""
    known = [*constraints(), *(f.name for f in dataclasses.fields(TrackerConfig)), *extra]
    near = difflib.get_close_matches(dotted, known, n=1, cutoff=0.6)
    hint = f" (did you mean '{near[0]}'?)" if near else ""
    return ConfigError(f"unknown configuration key '{dotted}'{hint}")


def _build(data: Mapping[str, Any], cls: type[T], prefix: str) -> T:
    types_ = _field_types(cls)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if key not in types_:
            raise unknown_key(dotted)
        tp = types_[key]
        if _is_dataclass_type(tp):
            if not isinstance(value, Mapping):
                raise ConfigError(f"{dotted}: expected a mapping, got {value!r}")
            kwargs[key] = _build(value, tp, dotted + ".")
        else:
            kwargs[key] = _coerce(dotted, value, tp)
    return cls(**kwargs)


def from_mapping(data: Mapping[str, Any], cls: type[T] = TrackerConfig, prefix: str = "") -> T:
    """Build and check a config from a nested mapping; unknown keys are errors naming them."""
    cfg = _build(data, cls, prefix)
    check_config(cfg, prefix)
    return cfg


def nest(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Turn dotted keys into a nested mapping."""
    root: dict[str, Any] = {}
    for key, value in flat.items():
        node = root
        *parents, leaf = key.split(".")
        for p in parents:
            node = node.setdefault(p, {})
        node[leaf] = value
    return root


def _dotted_leaves(tree: Mapping[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    """``(dotted key, value)`` of every non-mapping value of a nested mapping."""
    for key, value in tree.items():
        if isinstance(value, Mapping):
            yield from _dotted_leaves(value, f"{prefix}{key}.")
        else:
            yield f"{prefix}{key}", value


def from_flat(flat: Mapping[str, Any], cls: type[T] = TrackerConfig) -> T:
    """Build and check a config from dotted keys (ROS parameters, CLI overrides)."""
    return from_mapping(nest(flat), cls)


def with_overrides(cfg: T, flat: Mapping[str, Any]) -> T:
    """A checked copy of ``cfg`` with dotted-key overrides applied."""
    merged = flatten(cfg)
    for key in flat:
        if key not in merged:
            raise unknown_key(key)
    merged.update(flat)
    return from_flat(merged, type(cfg))


def is_node_only(key: str) -> bool:
    """Whether a dotted ROS parameter name belongs to the node, not to the configuration."""
    return key in NODE_PARAMETERS or any(fnmatch.fnmatchcase(key, p)
                                         for p in NODE_ONLY_PATTERNS)


def _ros_parameters(path: Path, data: Mapping[str, Any],
                    node_name: str | None) -> dict[str, Any] | None:
    """The configuration part of a ROS params file's entry for ``node_name`` (None: not one).

    Node-only parameters are dropped; an entry only for other nodes is an error.
    """
    entries = {k: v for k, v in data.items()
               if isinstance(v, Mapping) and "ros__parameters" in v}
    if not entries:
        return None
    if node_name is None:
        picked = next(iter(entries.values()))
    else:
        matching = [v for k, v in entries.items() if k in (node_name, f"/{node_name}", "/**")]
        if not matching:
            names = ", ".join(f"'{k}'" for k in entries)
            raise ConfigError(f"{path}: parameters for node{'s' if len(entries) > 1 else ''} "
                              f"{names}, not '{node_name}'")
        picked = matching[0]
    params = picked["ros__parameters"]
    if not isinstance(params, Mapping):
        raise ConfigError(f"{path}: ros__parameters: expected a mapping, got {params!r}")
    node_names = (*NODE_PARAMETERS, *NODE_ONLY_PATTERNS)
    flat = {}
    for key, value in _dotted_leaves(params):
        if is_node_only(key):
            continue
        if key not in constraints():
            raise ConfigError(f"{path}: {unknown_key(key, node_names)}")
        flat[key] = value
    return nest(flat)


def load_yaml(path: str | Path, node_name: str | None = None) -> TrackerConfig:
    """Read and check a config YAML: plain nested keys, or a ROS params file.

    A ROS params file (``node: {ros__parameters: ...}``) is read at the entry for
    ``node_name`` (or ``/node_name``, ``/**``); its node-only parameters (topics, cameras,
    ``extrinsics.*``, ``qos_overrides.*``, ``use_sim_time``) are left to the node. Any other
    unknown key, at any depth, is an error naming it.
    """
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: cannot read configuration: {exc}") from exc
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    ros = _ros_parameters(path, data, node_name)
    try:
        return from_mapping(data if ros is None else ros, TrackerConfig)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc


def reference_table() -> str:
    """The Markdown table of every key (``docs/configuration.md`` embeds it verbatim)."""
    types_ = {k: type(v).__name__ for k, v in flatten(TrackerConfig()).items()}
    defaults = flatten(TrackerConfig())
    rows = ["| key | type | default | allowed | description |", "|---|---|---|---|---|"]
    for key, rule in constraints().items():
        default = defaults[key]
        shown = ", ".join(map(str, default)) if isinstance(default, list) else default
        if isinstance(default, bool):
            shown = str(default).lower()
        kind = types_[key]
        if isinstance(default, list):
            item = _field_types_leaf(key)
            kind = f"list[{item}]"
        rows.append(f"| `{key}` | {kind} | `{shown}` | {rule.allowed() or 'any'} | "
                    f"{rule.description} |")
    return "\n".join(rows) + "\n"


def _field_types_leaf(key: str) -> str:
    """The item type name of a list leaf (``str``, ``float``, ``int``)."""
    cls: Any = TrackerConfig
    *sections, leaf = key.split(".")
    for s in sections:
        cls = _field_types(cls)[s]
    (item,) = typing.get_args(_field_types(cls)[leaf])
    return item.__name__
