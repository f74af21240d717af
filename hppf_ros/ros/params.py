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

"""The tracker node's ROS parameters: every ``TrackerConfig`` leaf plus the node-only ones.

Core parameters carry the dotted names of ``hppf_ros.config.flatten`` (``observe.edge_threshold``),
so ``config/tracker.yaml``, ``-p`` overrides and the ``hppf`` CLI all fill the same object.
They are declared read-only: the tracker is built from them once, at start-up, and a
changed particle count or cue set mid-track would silently mean another filter. Each gets a
``ParameterDescriptor`` with a description and, for numbers, the range below (ranges are
what the filter can run with, not what is sensible: a typo is rejected, a bold setting is
not). Defaults are the dataclass defaults, which ``config/tracker.yaml`` repeats.

Node-only parameters (``NodeParams``): ``cameras`` (empty: every ``/<cam>/image_raw`` the
node discovers), ``world_frame``, ``sync.mode`` (exact | approximate), ``sync.queue_size``,
``sync.slop_s``, ``body_id`` (empty: a fresh REP-155 short random id per track),
``extrinsics.<cam>.translation`` [x, y, z] m and ``extrinsics.<cam>.rotation`` [x, y, z, w]
(world -> ``<cam>_optical_frame``), ``initial_pose`` (45 numbers: the 15 joints of
``hppf_ros.joints.JOINT_NAMES``, x y z each, metres, world frame), ``init.use_ground_truth``,
``init.wait_s``, ``diagnostics_period_s`` and ``warn_throttle_s``.
"""

from __future__ import annotations

import dataclasses
import fnmatch
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
)
from rclpy.node import Node
from rclpy.parameter import Parameter

from hppf_ros.config import ConfigError, TrackerConfig, flatten, from_flat
from hppf_ros.joints import N_JOINTS

#: Numeric ranges of the core parameters, by dotted name or shell pattern (first match).
RANGES: tuple[tuple[str, tuple[float, float]], ...] = (
    ("seed", (0, 2**31 - 1)),
    ("particles", (1, 100_000)),
    ("model.*_points", (1, 10_000)),
    ("observe.edge_threshold", (0.0, 1.0)),
    ("observe.min_blob_px", (0, 10_000_000)),
    ("observe.*log10_risk", (-300.0, 300.0)),
    ("observe.adaptive_history", (1, 100_000)),
    ("observe.adaptive_threshold", (0.0, 1e6)),
    ("observe.adaptive_learning_rate", (-1.0, 1.0)),
    ("observe.adaptive_warmup_frames", (0, 100_000)),
    ("observe.*_px", (0.0, 1000.0)),
    ("observe.colour_bins", (1, 256)),
    ("motion.clusters", (1, 10_000)),
    ("motion.length", (1, 100)),
    ("motion.heating", (0.0, 1000.0)),
    ("*probability", (0.0, 1.0)),
    ("motion.diffusion_*", (0.0, 10.0)),
    ("filter.survival", (0.0, 1.0)),
    ("filter.nudge_scale", (0.0, 10.0)),
    ("filter.velocity_gain", (0.0, 10.0)),
    ("filter.velocity_frames", (1, 32)),
    ("filter.*_m", (0.0, 100.0)),
    ("filter.apf_layers", (1, 1000)),
    ("filter.apf_survival_target", (0.0, 1.0)),
    ("filter.apf_beta_max", (0.0, 1e9)),
    ("filter.apf_diffusion_decay", (0.0, 1.0)),
    ("filter.lost_confidence", (0.0, 1.0)),
    ("filter.lost_frames", (1, 1_000_000)),
    ("filter.refine_rounds", (0, 100)),
    ("filter.refine_steps", (2, 101)),
    ("filter.refine_angle_rad", (0.0, 3.2)),
    ("filter.refine_shrink", (0.0, 1.0)),
    ("filter.refine_feedback", (0.0, 1.0)),
    ("likelihood.sharpness", (1e-9, 1e9)),
    ("likelihood.contour_tolerance", (0.0, 1.0)),
    ("likelihood.occluded_penalty", (0.0, 10.0)),
    ("likelihood.global_scale", (1e-9, 1e9)),
    ("likelihood.bbox_growth", (0.0, 100.0)),
    ("likelihood.global_samples_*", (1, 1000)),
)


def core_range(name: str) -> tuple[float, float] | None:
    """The declared range of core parameter ``name`` (None: not numeric-ranged)."""
    for pattern, bounds in RANGES:
        if fnmatch.fnmatchcase(name, pattern):
            return bounds
    return None


def _descriptor(name: str, value: Any, description: str, read_only: bool,
                bounds: tuple[float, float] | None = None,
                constraints: str = "") -> ParameterDescriptor:
    d = ParameterDescriptor(description=description, read_only=read_only,
                            additional_constraints=constraints)
    sample = value[0] if isinstance(value, list) and value else value
    if bounds is not None and not isinstance(sample, bool):
        if isinstance(sample, int):
            d.integer_range = [IntegerRange(from_value=int(bounds[0]), to_value=int(bounds[1]),
                                            step=0)]
        elif isinstance(sample, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(bounds[0]),
                                                         to_value=float(bounds[1]), step=0.0)]
    return d


def core_descriptors() -> dict[str, tuple[Any, ParameterDescriptor]]:
    """``{dotted name: (default, descriptor)}`` of every ``TrackerConfig`` leaf."""
    out = {}
    for name, default in flatten(TrackerConfig()).items():
        section = name.rsplit(".", 1)[0] if "." in name else ""
        where = f"hppf_ros.config ({section or 'TrackerConfig'})"
        bounds = core_range(name)
        out[name] = (default, _descriptor(
            name, default, f"Tracker configuration {name!r}; see {where}.", True, bounds,
            "" if bounds is None else f"range [{bounds[0]}, {bounds[1]}]"))
    return out


def _typed_default(default: Any) -> Any:
    """An empty list cannot carry a ROS type: declare it by type (unset means default)."""
    if isinstance(default, list) and not default:
        return Parameter.Type.STRING_ARRAY
    return default


def declare_core(node: Node) -> TrackerConfig:
    """Declare every core parameter on ``node`` and build the config from their values."""
    flat = {}
    for name, (default, descriptor) in core_descriptors().items():
        p = node.declare_parameter(name, _typed_default(default), descriptor)
        flat[name] = default if p.value is None else _plain(p.value)
    try:
        return from_flat(flat)
    except ConfigError as err:
        raise ConfigError(f"parameters of node {node.get_name()}: {err}") from err


def _plain(value: Any) -> Any:
    """ROS array values (array.array, numpy) as plain lists."""
    if isinstance(value, str | bool | int | float):
        return value
    return list(value)


# ------------------------------------------------------------------- node-only parameters

SYNC_MODES = ("exact", "approximate")


@dataclasses.dataclass
class NodeParams:
    """The node-only parameters (see the module docstring)."""

    cameras: list[str]
    world_frame: str
    sync_mode: str
    sync_queue_size: int
    sync_slop_s: float
    body_id: str
    initial_pose: list[float]
    init_use_ground_truth: bool
    init_wait_s: float
    diagnostics_period_s: float
    warn_throttle_s: float


#: name -> (default, description, range or None); all read-only. Number arrays must be
#: written as floats (``[0.0, 1.0]``), as ROS types them by the YAML literal.
NODE_PARAMETERS: dict[str, tuple[Any, str, tuple[float, float] | None]] = {
    "cameras": ([], "Camera namespaces <cam> (inputs <cam>/image_raw and <cam>/camera_info); "
                    "empty: every /<cam>/image_raw seen within the first second", None),
    "world_frame": ("world", "Frame of every output and parent of the extrinsics", None),
    "sync.mode": ("exact", "exact (identical stamps, HumanEva bags) or approximate "
                           "(C++ message_filters ApproximateTime)", None),
    "sync.queue_size": (10, "Messages kept per input while a set is waiting", (1, 10_000)),
    "sync.slop_s": (0.05, "approximate: sets spanning more than this [s] are never formed",
                    (0.0, 10.0)),
    "body_id": ("", "REP-155 body id; empty: a fresh short random id per track", None),
    "initial_pose": ([], f"Initial pose: {N_JOINTS * 3} numbers, the {N_JOINTS} joints of "
                         "hppf_ros.joints.JOINT_NAMES (x y z, m, world frame); empty: none",
                     None),
    "init.use_ground_truth": (True, "Initialise from /ground_truth/joints of the first frame "
                                    "set when it is published", None),
    "init.wait_s": (2.0, "How long the first frame set waits for its ground truth or an "
                         "initial pose [s]", (0.0, 3600.0)),
    "diagnostics_period_s": (1.0, "Period of /diagnostics [s]", (0.01, 3600.0)),
    "warn_throttle_s": (5.0, "Minimum interval between repeated warnings of one kind [s]",
                        (0.0, 3600.0)),
}


def declare_node(node: Node) -> NodeParams:
    """Declare the node-only parameters and read them; bad values raise ``ConfigError``."""
    values = {}
    for name, (default, description, bounds) in NODE_PARAMETERS.items():
        typed = Parameter.Type.DOUBLE_ARRAY if name == "initial_pose" else _typed_default(default)
        descriptor = _descriptor(name, default, description, True, bounds)
        p = node.declare_parameter(name, typed, descriptor)
        values[name] = default if p.value is None else _plain(p.value)
    mode = values["sync.mode"]
    if mode not in SYNC_MODES:
        raise ConfigError(f"sync.mode: expected one of {SYNC_MODES}, got {mode!r}")
    pose = [float(v) for v in values["initial_pose"]]
    if pose and len(pose) != N_JOINTS * 3:
        raise ConfigError(f"initial_pose: expected {N_JOINTS * 3} numbers (15 joints x 3), "
                          f"got {len(pose)}")
    return NodeParams(
        cameras=[str(c) for c in values["cameras"]],
        world_frame=values["world_frame"],
        sync_mode=mode,
        sync_queue_size=values["sync.queue_size"],
        sync_slop_s=values["sync.slop_s"],
        body_id=values["body_id"],
        initial_pose=pose,
        init_use_ground_truth=values["init.use_ground_truth"],
        init_wait_s=values["init.wait_s"],
        diagnostics_period_s=values["diagnostics_period_s"],
        warn_throttle_s=values["warn_throttle_s"],
    )


def declare_extrinsics(node: Node, camera: str) -> tuple[list[float], list[float]] | None:
    """Declare ``extrinsics.<camera>.translation`` / ``.rotation``; their values if both set.

    Translation [x, y, z] m and rotation quaternion [x, y, z, w] of the transform
    world_frame -> ``<camera>_optical_frame`` (the pose of the camera in the world, as a TF
    static transform; not the OpenCV world->camera map).
    """
    out = []
    for leaf, size in (("translation", 3), ("rotation", 4)):
        name = f"extrinsics.{camera}.{leaf}"
        if node.has_parameter(name):
            value = node.get_parameter(name).value
        else:
            d = ParameterDescriptor(
                description=f"{leaf} of world -> {camera}_optical_frame "
                            f"({'x y z, m' if size == 3 else 'quaternion x y z w'})",
                read_only=True)
            value = node.declare_parameter(name, Parameter.Type.DOUBLE_ARRAY, d).value
        if value is None:
            return None
        numbers = [float(v) for v in value]
        if len(numbers) != size:
            raise ConfigError(f"{name}: expected {size} numbers, got {len(numbers)}")
        out.append(numbers)
    return out[0], out[1]
