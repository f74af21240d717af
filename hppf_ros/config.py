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
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, TypeVar

T = TypeVar("T")


class ConfigError(ValueError):
    """A configuration value or key is wrong; the message names the dotted key."""


@dataclasses.dataclass
class ModelConfig:
    """Body model sampling (measurement points per part)."""

    interior_points: int = 24
    outline_points: int = 16


@dataclasses.dataclass
class ObserveConfig:
    """Per-camera observation: foreground, edges, colour (see ``hppf_ros.observe``).

    Risks are given as log10 because YAML 1.1 reads ``1e80`` as a string and the values
    span 80 decades; a pixel is foreground when its background likelihood is below
    ``1 / (256**3 * 10**log10_risk)`` (HumanEva ``BackgroundSubtraction.m``). The defaults
    are HumanEva-II's C1..C4 risks; other cameras get ``bg_default_log10_risk`` (risk 1,
    the HumanEva-I default).
    """

    edge_threshold: float = 0.02
    min_blob_px: int = 10
    keep_largest_blob: bool = False
    bg_risk_cameras: list[str] = dataclasses.field(
        default_factory=lambda: ["C1", "C2", "C3", "C4"]
    )
    bg_log10_risk: list[float] = dataclasses.field(
        default_factory=lambda: [80.0, 60.0, 30.0, 80.0]
    )
    bg_default_log10_risk: float = 0.0
    adaptive_method: str = "mog2"
    adaptive_history: int = 100
    adaptive_threshold: float = 16.0
    adaptive_learning_rate: float = -1.0
    adaptive_warmup_frames: int = 10
    foreground_blur_sigma_px: float = 2.0
    edge_distance_scale_px: float = 3.0
    colour_space: str = "hsv"
    colour_bins: list[int] = dataclasses.field(default_factory=lambda: [8, 4, 4])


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
    deviations per 20 fps frame, by parameter kind (m or rad).
    """

    clusters: int = 80
    length: int = 3
    apm_path: str = ""
    use_apm: bool = True
    heating: float = 1.0
    switching_probability: float = 0.5
    difference_probability: float = 0.5
    segment_probability: float = 0.5
    diffusion_position_m: float = 0.05
    diffusion_yaw_rad: float = 0.05
    diffusion_spine_rad: float = 0.05
    diffusion_head_rad: float = 0.03
    diffusion_arm_rad: float = 0.1
    diffusion_leg_rad: float = 0.1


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

    survival: float = 0.8
    velocity_gain: float = 1.0
    velocity_frames: int = 3
    nudge_scale: float = 0.25
    nudge_by: str = "level"
    level1_global: bool = False
    level1_parts: list[str] = dataclasses.field(
        default_factory=lambda: ["left_thigh", "right_thigh"])
    global_weight: str = "global"
    estimate_radius_m: float = 0.1
    apf_layers: int = 5
    apf_survival_target: float = 0.5
    apf_beta_max: float = 64.0
    apf_diffusion_decay: float = 0.5
    lost_confidence: float = 0.1
    lost_frames: int = 5
    refine_columns: list[str] = dataclasses.field(default_factory=lambda: [
        "root_x", "root_y", "root_z", "body_yaw", "left_hip_flexion", "left_knee_flexion",
        "right_hip_flexion", "right_knee_flexion"])
    refine_rounds: int = 2
    refine_steps: int = 3
    refine_position_m: float = 0.04
    refine_angle_rad: float = 0.14
    refine_shrink: float = 0.6
    refine_feedback: float = 0.5


@dataclasses.dataclass
class LikelihoodConfig:
    """Part, partition and global likelihoods (see ``hppf_ros.likelihood``).

    ``sharpness``: s in ``lambda = exp(-(1 - M) R / s)`` per part and camera.
    ``silhouette`` / ``edges`` / ``colour``: which cues enter M and R (equal weights).
    Edges are off by default: in a textured room the Sobel map has edges nearly everywhere
    except on the untextured body, so outline points placed off the body match better than
    at the truth (measured on the synthetic walk: a shin's outline matched 0.45 at the truth,
    0.72 at 30 degrees off; HPPF 200 particles, 30 frames, 5 seeds: 59 mm mean without
    edges, 83 mm with). ``contour_tolerance``: a surface-ring point counts for the edge cue
    with weight ``1 - |normal . ray| / contour_tolerance`` (0 beyond). ``occluded_penalty``:
    the miss charged for each cue's share of points a nearer part hides (0 = the paper: hidden is
    free, and limbs learn to hide behind the torso). ``global_scale``: the 0.25 of
    ``G = exp(-(miss / on) / global_scale)``; ``bbox_growth``: the model's bounding box is
    grown by this fraction of its size each way. ``global_samples_along`` /
    ``global_samples_across``: the per-part sample grid of the global term's area
    integrals. ``dtype``: ``float32`` (fast) or ``float64`` for the geometry and maps.
    """

    sharpness: float = 0.1
    silhouette: bool = True
    edges: bool = False
    colour: bool = True
    contour_tolerance: float = 0.5
    occluded_penalty: float = 0.5
    global_scale: float = 0.25
    bbox_growth: float = 0.25
    global_samples_along: int = 8
    global_samples_across: int = 4
    dtype: str = "float32"


@dataclasses.dataclass
class TrackerConfig:
    """Root of the configuration tree."""

    seed: int = 0
    particles: int = 200
    algorithm: str = "hppf"
    model: ModelConfig = dataclasses.field(default_factory=ModelConfig)
    observe: ObserveConfig = dataclasses.field(default_factory=ObserveConfig)
    motion: MotionConfig = dataclasses.field(default_factory=MotionConfig)
    filter: FilterConfig = dataclasses.field(default_factory=FilterConfig)
    likelihood: LikelihoodConfig = dataclasses.field(default_factory=LikelihoodConfig)


def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _is_dataclass_type(tp: Any) -> bool:
    return isinstance(tp, type) and dataclasses.is_dataclass(tp)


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


def from_mapping(data: Mapping[str, Any], cls: type[T] = TrackerConfig, prefix: str = "") -> T:
    """Build a config from a nested mapping; unknown keys are an error naming the key."""
    types_ = _field_types(cls)
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        dotted = f"{prefix}{key}"
        if key not in types_:
            raise ConfigError(f"unknown configuration key '{dotted}'")
        tp = types_[key]
        if _is_dataclass_type(tp):
            if not isinstance(value, Mapping):
                raise ConfigError(f"{dotted}: expected a mapping")
            kwargs[key] = from_mapping(value, tp, dotted + ".")
        else:
            kwargs[key] = _coerce(dotted, value, tp)
    return cls(**kwargs)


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


def from_flat(flat: Mapping[str, Any], cls: type[T] = TrackerConfig) -> T:
    """Build a config from dotted keys (ROS parameters, CLI overrides)."""
    return from_mapping(nest(flat), cls)


def with_overrides(cfg: T, flat: Mapping[str, Any]) -> T:
    """A copy of ``cfg`` with dotted-key overrides applied."""
    merged = flatten(cfg)
    for key in flat:
        if key not in merged:
            raise ConfigError(f"unknown configuration key '{key}'")
    merged.update(flat)
    return from_flat(merged, type(cfg))


def load_yaml(path: str | Path, node_name: str | None = None) -> TrackerConfig:
    """Read a config YAML: plain nested keys, or a ROS params file (``node: ros__parameters:``).

    Only the keys of the configuration tree are taken from a ROS params file; node-only
    parameters (topics, camera lists) are left to the node.
    """
    import yaml

    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except (OSError, yaml.YAMLError) as exc:
        raise ConfigError(f"{path}: cannot read configuration: {exc}") from exc
    if not isinstance(data, Mapping):
        raise ConfigError(f"{path}: expected a mapping at the top level")
    for key, value in data.items():
        if isinstance(value, Mapping) and "ros__parameters" in value:
            if node_name is None or key in (node_name, f"/{node_name}", "/**"):
                data = value["ros__parameters"]
                break
    known = set(_field_types(TrackerConfig))
    picked = {k: v for k, v in data.items() if k in known}
    try:
        return from_mapping(picked, TrackerConfig)
    except ConfigError as exc:
        raise ConfigError(f"{path}: {exc}") from exc
