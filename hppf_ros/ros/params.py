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
``ParameterDescriptor`` built from the leaf's ``hppf_ros.config.Constraint``: its
description, for numbers its range (what the filter can run with, not what is sensible: a
typo is rejected, a bold setting is not) and the rules in words. rclpy refuses an
out-of-range ``-p`` override at declaration; that refusal, like every bad value, becomes a
``ConfigError`` naming the parameter. Defaults are the dataclass defaults, which
``config/tracker.yaml`` repeats. The node-only names live in ``hppf_ros.node_params``.

Node-only parameters (``NodeParams``): ``cameras`` (namespaces or image topics; empty:
every ``/<cam>/image_raw`` the node discovers), ``world_frame``, ``sync.mode`` (approximate |
exact), ``sync.queue_size``, ``sync.slop_s``, ``sync.timeout_frames``, ``body_id`` (empty: a
fresh REP-155 short random id per track), ``extrinsics.<cam>.translation`` [x, y, z] m and
``extrinsics.<cam>.rotation`` [x, y, z, w] (world -> ``<cam>_optical_frame``),
``transport.<cam>`` (raw | compressed), ``initial_pose`` (45 numbers: the 15 joints of
``hppf_ros.joints.JOINT_NAMES``, x y z each, metres, world frame), ``init.source``,
``init.use_ground_truth``, ``init.wait_s``, ``skeleton2d_camera`` (the camera whose
image the 2-D skeleton is drawn in; empty: the first), ``diagnostics_period_s`` and
``warn_throttle_s``.
"""

from __future__ import annotations

import dataclasses
from typing import Any

from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
)
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from hppf_ros.config import (
    ConfigError,
    Constraint,
    TrackerConfig,
    constraints,
    flatten,
    from_flat,
    is_node_only,
    unknown_key,
)
from hppf_ros.joints import N_JOINTS
from hppf_ros.node_params import NODE_PARAMETERS, SYNC_MODES
from hppf_ros.session import INIT_SOURCES

__all__ = ["NODE_PARAMETERS", "SYNC_MODES", "NodeParams", "check_overrides", "core_descriptors",
           "declare_core",
           "declare_extrinsics", "declare_node", "declare_transport"]


def _descriptor(rule: Constraint, value: Any) -> ParameterDescriptor:
    """Read-only descriptor of a parameter: description, range of a number, rules in words.

    ROS ranges are inclusive, so an exclusive end (``filter.survival`` in (0, 1]) is declared
    closed and ``check_config`` refuses the end itself; ``additional_constraints`` states
    the exact rule.
    """
    d = ParameterDescriptor(description=rule.description, read_only=True,
                            additional_constraints=rule.allowed())
    if rule.low is not None and rule.high is not None and not isinstance(value, bool):
        if isinstance(value, int):
            d.integer_range = [IntegerRange(from_value=int(rule.low), to_value=int(rule.high),
                                            step=0)]
        elif isinstance(value, float):
            d.floating_point_range = [FloatingPointRange(from_value=float(rule.low),
                                                         to_value=float(rule.high), step=0.0)]
    return d


def core_descriptors() -> dict[str, tuple[Any, ParameterDescriptor]]:
    """``{dotted name: (default, descriptor)}`` of every ``TrackerConfig`` leaf."""
    defaults = flatten(TrackerConfig())
    return {name: (defaults[name], _descriptor(rule, defaults[name]))
            for name, rule in constraints().items()}


def _declare(node: Node, name: str, typed: Any, rule: Constraint, default: Any) -> Any:
    """Declare one parameter; rclpy's refusal of a ``-p`` override becomes ``ConfigError``."""
    try:
        return node.declare_parameter(name, typed, _descriptor(rule, default)).value
    except InvalidParameterValueException as err:
        allowed = f"a value {rule.allowed()}" if rule.ranged else rule.allowed()
        raise ConfigError(f"parameter '{name}': {_value_of(err)}expected {allowed}") from None
    except InvalidParameterTypeException as err:
        raise ConfigError(f"parameter '{name}': {err.args[0]}") from None


def _value_of(err: InvalidParameterValueException) -> str:
    """``got V, `` from rclpy's message ``Invalid parameter value (V) for parameter...``."""
    text = str(err.args[0]) if err.args else ""
    if text.startswith("Invalid parameter value (") and ") for" in text:
        return f"got {text[len('Invalid parameter value ('):text.index(') for')]}, "
    return ""


def _typed_default(default: Any) -> Any:
    """An empty list cannot carry a ROS type: declare it by type (unset means default)."""
    if isinstance(default, list) and not default:
        return Parameter.Type.STRING_ARRAY
    return default


def declare_core(node: Node) -> TrackerConfig:
    """Declare every core parameter on ``node`` and build the config from their values."""
    flat = {}
    defaults = flatten(TrackerConfig())
    for name, rule in constraints().items():
        default = defaults[name]
        value = _declare(node, name, _typed_default(default), rule, default)
        flat[name] = default if value is None else _plain(value)
    try:
        return from_flat(flat)
    except ConfigError as err:
        raise ConfigError(f"parameters of node {node.get_name()}: {err}") from err


def check_overrides(node: Node) -> None:
    """Refuse ``-p`` / params-file values no parameter of the node takes.

    rclpy keeps an override for an undeclared name and never uses it, so a typo
    (``particels: 500``) would silently leave the default; YAML and flags refuse it, so does
    the node, with the nearest known name. ``_parameter_overrides`` is rclpy's own record of
    them (it has no public accessor).
    """
    for name in getattr(node, "_parameter_overrides", {}):
        # an empty section in a params file (``transport: {}``) arrives as its own name
        if node.has_parameter(name) or is_node_only(name) or is_node_only(f"{name}.x"):
            continue
        raise ConfigError(f"parameters of node {node.get_name()}: "
                          f"{unknown_key(name, tuple(NODE_PARAMETERS))}")


def _plain(value: Any) -> Any:
    """ROS array values (array.array, numpy) as plain lists."""
    if isinstance(value, str | bool | int | float):
        return value
    return list(value)


# ------------------------------------------------------------------- node-only parameters

@dataclasses.dataclass
class NodeParams:
    """The node-only parameters (see the module docstring)."""

    cameras: list[str]
    world_frame: str
    sync_mode: str
    sync_queue_size: int
    sync_slop_s: float
    sync_timeout_frames: float
    body_id: str
    initial_pose: list[float]
    init_source: str
    init_use_ground_truth: bool
    init_wait_s: float
    skeleton2d_camera: str
    diagnostics_period_s: float
    warn_throttle_s: float


def declare_node(node: Node) -> NodeParams:
    """Declare the node-only parameters and read them; bad values raise ``ConfigError``."""
    values = {}
    for name, (default, description, bounds) in NODE_PARAMETERS.items():
        typed = Parameter.Type.DOUBLE_ARRAY if name == "initial_pose" else _typed_default(default)
        rule = Constraint(description, *(bounds or (None, None)))
        value = _declare(node, name, typed, rule, default)
        values[name] = default if value is None else _plain(value)
    mode = values["sync.mode"]
    if mode not in SYNC_MODES:
        raise ConfigError(f"sync.mode: expected one of {SYNC_MODES}, got {mode!r}")
    if values["init.source"] not in INIT_SOURCES:
        raise ConfigError(f"init.source: expected one of {INIT_SOURCES}, "
                          f"got {values['init.source']!r}")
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
        sync_timeout_frames=values["sync.timeout_frames"],
        body_id=values["body_id"],
        initial_pose=pose,
        init_source=values["init.source"],
        init_use_ground_truth=values["init.use_ground_truth"],
        init_wait_s=values["init.wait_s"],
        skeleton2d_camera=str(values["skeleton2d_camera"]),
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


def declare_transport(node: Node, camera: str, transports: tuple[str, ...]) -> str:
    """Declare ``transport.<camera>`` (default ``raw``); ``ConfigError`` for an unknown one.

    ``compressed`` subscribes ``sensor_msgs/CompressedImage`` on ``<image topic>/compressed``
    (image_transport's naming), which a driver or ``image_transport republish`` offers.
    """
    name = f"transport.{camera}"
    d = ParameterDescriptor(description=f"How {camera}'s images arrive: "
                                        f"{' | '.join(transports)}", read_only=True)
    value = node.declare_parameter(name, transports[0], d).value
    if value not in transports:
        raise ConfigError(f"{name}: expected one of {transports}, got {value!r}")
    return str(value)
