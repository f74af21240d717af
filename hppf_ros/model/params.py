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

"""The 24 body parameters: one table with order, unit, nominal range, level, partition and BFVs.

Everything else (filters, motion models, the fit, the prior) reads this table through the
index arrays exported below, so the parameter layout is written down exactly once.

Layout of a particle ``(P, 24)`` (hppf.md section 1), SI units:

* ``root_x, root_y, root_z`` (m, world): pelvis position (the hip-centre midpoint, the
  HumanEva ``pelvis`` joint);
* ``body_yaw`` (rad): heading of the body frame about world +z; 0 = facing world +x.
  It is an unwrapped (continuous) angle; the prior wraps it (``wrap=True``);
* ``spine_tilt``, ``spine_azimuth`` (rad): lean of the torso from the body vertical by
  ``tilt`` toward the body-frame direction ``azimuth`` (0 = forward, +pi/2 = the subject's
  left). Tilt is signed so that a torso passing through upright needs no azimuth flip;
* ``neck_flexion`` (forward nod positive), ``neck_lateral`` (bend to the left positive);
* per arm: ``shoulder_flexion`` (arm forward/up positive), ``shoulder_abduction`` (away
  from the body positive), ``shoulder_twist`` (internal rotation positive),
  ``elbow_flexion`` (hinge, 0 = straight arm, positive bends the forearm forward; a few
  degrees of hyperextension are in range);
* per leg: ``hip_flexion`` (thigh forward positive), ``hip_abduction`` (outward
  positive), ``hip_twist`` (internal rotation positive), ``knee_flexion`` (hinge, 0 =
  straight leg, positive bends the shin backward; the CMU subjects hyperextend the knee by
  up to ~5 degrees at heel strike, so the range starts slightly below 0).

The exact rotation conventions are in :mod:`hppf_ros.model.kinematics`.

Levels and partitions follow hppf.md section 4 (level 1 torso/global, level 2 arms and head,
level 3 legs). BFVs follow hppf.md section 2 with the project reading for the segment BFVs:
the upper segment of a limb is its shoulder/hip flexion and abduction, the lower segment
its twist and elbow/knee hinge.

Nominal ranges were chosen from anatomy and checked against the shipped CMU clips fitted by
:mod:`hppf_ros.model.fit` (walk, run, jog, punch, gesture, shoot, jump): more than 99 % of
the fitted values of every clip lie inside (``test/test_fit.py`` checks it).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

#: Partitions in filter order (hppf.md section 4: within a level, the last one listed is
#: the one that also nudges the higher-level parameters).
PARTITIONS: tuple[str, ...] = (
    "torso", "left_arm", "right_arm", "head", "left_leg", "right_leg",
)
LEVELS: tuple[int, ...] = (1, 2, 3)


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """One row of the parameter table."""

    name: str
    unit: str                 # 'm' or 'rad'
    low: float                # nominal range, in ``unit``
    high: float
    level: int                # filter level 1, 2 or 3
    partition: str            # one of PARTITIONS
    bfvs: tuple[str, ...]     # the BFVs (hppf.md section 2) the parameter belongs to
    wrap: bool = False        # circular: the prior wraps the value into [low, high)


def _arm(side: str) -> tuple[ParamSpec, ...]:
    limb, up, low = f"{side}_arm", f"{side}_upper_arm", f"{side}_lower_arm"
    whole = ("whole_body", limb)
    return (
        ParamSpec(f"{side}_shoulder_flexion", "rad", -1.3, 3.1, 2, limb, whole + (up,)),
        ParamSpec(f"{side}_shoulder_abduction", "rad", -0.8, 2.9, 2, limb, whole + (up,)),
        ParamSpec(f"{side}_shoulder_twist", "rad", -1.9, 1.9, 2, limb, whole + (low,)),
        ParamSpec(f"{side}_elbow_flexion", "rad", -0.15, 2.8, 2, limb, whole + (low,)),
    )


def _leg(side: str) -> tuple[ParamSpec, ...]:
    limb, up, low = f"{side}_leg", f"{side}_thigh", f"{side}_shin"
    whole = ("whole_body", limb)
    return (
        ParamSpec(f"{side}_hip_flexion", "rad", -0.8, 2.3, 3, limb, whole + (up,)),
        ParamSpec(f"{side}_hip_abduction", "rad", -0.6, 1.2, 3, limb, whole + (up,)),
        ParamSpec(f"{side}_hip_twist", "rad", -1.2, 1.2, 3, limb, whole + (low,)),
        ParamSpec(f"{side}_knee_flexion", "rad", -0.15, 2.7, 3, limb, whole + (low,)),
    )


#: The parameter table, in particle column order.
PARAMS: tuple[ParamSpec, ...] = (
    ParamSpec("root_x", "m", -10.0, 10.0, 1, "torso", ()),
    ParamSpec("root_y", "m", -10.0, 10.0, 1, "torso", ()),
    ParamSpec("root_z", "m", 0.3, 1.5, 1, "torso", ()),
    ParamSpec("body_yaw", "rad", -math.pi, math.pi, 1, "torso", (), wrap=True),
    ParamSpec("spine_tilt", "rad", -0.5, 1.4, 1, "torso", ()),
    ParamSpec("spine_azimuth", "rad", -math.pi / 2, math.pi / 2, 1, "torso", ()),
    ParamSpec("neck_flexion", "rad", -0.8, 1.2, 2, "head", ("whole_body", "head")),
    ParamSpec("neck_lateral", "rad", -0.8, 0.8, 2, "head", ("whole_body", "head")),
    *_arm("left"),
    *_arm("right"),
    *_leg("left"),
    *_leg("right"),
)
N_PARAMS = len(PARAMS)
assert N_PARAMS == 24

#: The 14 BFVs of hppf.md section 2, in a fixed order.
BFVS: tuple[str, ...] = (
    "whole_body",
    "left_arm", "right_arm", "left_leg", "right_leg",
    "head",
    "left_upper_arm", "left_lower_arm", "right_upper_arm", "right_lower_arm",
    "left_thigh", "left_shin", "right_thigh", "right_shin",
)

PARAM_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMS)
PARAM_INDEX: dict[str, int] = {p.name: i for i, p in enumerate(PARAMS)}
UNITS: tuple[str, ...] = tuple(p.unit for p in PARAMS)
LOW: np.ndarray = np.array([p.low for p in PARAMS])
HIGH: np.ndarray = np.array([p.high for p in PARAMS])
LEVEL: np.ndarray = np.array([p.level for p in PARAMS])
WRAP: np.ndarray = np.array([p.wrap for p in PARAMS])
#: Columns measured in radians / metres.
ANGLE_INDEX: np.ndarray = np.flatnonzero([p.unit == "rad" for p in PARAMS])
METRE_INDEX: np.ndarray = np.flatnonzero([p.unit == "m" for p in PARAMS])
for _a in (LOW, HIGH, LEVEL, WRAP, ANGLE_INDEX, METRE_INDEX):
    _a.setflags(write=False)


def _frozen(idx: list[int]) -> np.ndarray:
    arr = np.array(idx, dtype=np.intp)
    arr.setflags(write=False)
    return arr


#: Column indices of each level's parameters.
LEVEL_INDEX: dict[int, np.ndarray] = {
    lv: _frozen([i for i, p in enumerate(PARAMS) if p.level == lv]) for lv in LEVELS
}
#: Column indices of each partition's parameters.
PARTITION_INDEX: dict[str, np.ndarray] = {
    name: _frozen([i for i, p in enumerate(PARAMS) if p.partition == name]) for name in PARTITIONS
}
#: Partitions of each level, in table order.
LEVEL_PARTITIONS: dict[int, tuple[str, ...]] = {
    lv: tuple(x for x in PARTITIONS if {p.level for p in PARAMS if p.partition == x} == {lv})
    for lv in LEVELS
}
assert sum(len(v) for v in LEVEL_PARTITIONS.values()) == len(PARTITIONS)
#: Column indices of each BFV's parameters (table order).
BFV_INDEX: dict[str, np.ndarray] = {
    name: _frozen([i for i, p in enumerate(PARAMS) if name in p.bfvs]) for name in BFVS
}
#: The 18 joint angles (the ``whole_body`` BFV).
JOINT_ANGLE_INDEX: np.ndarray = BFV_INDEX["whole_body"]


def index_of(*names: str) -> np.ndarray:
    """Column indices of the named parameters; a clear error for an unknown name."""
    try:
        return _frozen([PARAM_INDEX[n] for n in names])
    except KeyError as exc:
        raise KeyError(f"unknown body parameter {exc.args[0]!r}; known: {PARAM_NAMES}") from None


def check_params(params: np.ndarray, what: str = "params") -> np.ndarray:
    """Validate a ``(..., 24)`` parameter array at a boundary; returns it as an array."""
    arr = np.asarray(params)
    if arr.ndim < 1 or arr.shape[-1] != N_PARAMS:
        raise ValueError(f"{what}: expected shape (..., {N_PARAMS}) body parameters, "
                         f"got {arr.shape}")
    if not np.issubdtype(arr.dtype, np.floating):
        arr = arr.astype(float)
    return arr


def wrap_angles(params: np.ndarray) -> np.ndarray:
    """Copy with the circular parameters (body yaw) wrapped into their ``[low, high)``."""
    arr = check_params(params).copy()
    for i in np.flatnonzero(WRAP):
        span = HIGH[i] - LOW[i]
        arr[..., i] = (arr[..., i] - LOW[i]) % span + LOW[i]
    return arr


def distance_outside(params: np.ndarray) -> np.ndarray:
    """Per-parameter distance outside the nominal range, ``(..., 24)``, 0 inside.

    Circular parameters are wrapped first, so they are never outside.
    """
    arr = wrap_angles(params)
    low = LOW.astype(arr.dtype)
    high = HIGH.astype(arr.dtype)
    return np.maximum(low - arr, 0) + np.maximum(arr - high, 0)


#: Decay lengths of the soft prior: 5 cm for positions, 0.1 rad (~6 deg) for angles.
PRIOR_SCALE: np.ndarray = np.where(np.array(UNITS) == "m", 0.05, 0.1)
PRIOR_SCALE.setflags(write=False)


def log_prior(params: np.ndarray, columns: np.ndarray | None = None) -> np.ndarray:
    """Log of the soft prior over ``columns`` (all 24 by default): ``(...,)``.

    ``-sum(distance_outside / scale)``; 0 when every parameter is inside its range.
    """
    d = distance_outside(params)
    scale = PRIOR_SCALE.astype(d.dtype)
    if columns is not None:
        d, scale = d[..., columns], scale[columns]
    return -(d / scale).sum(axis=-1)


def prior(params: np.ndarray, columns: np.ndarray | None = None) -> np.ndarray:
    """Soft range prior pi(p) (hppf.md section 1), batched ``(P, 24) -> (P,)``.

    1 inside the nominal range of every parameter, ``exp(-distance_outside / scale)``
    outside (product over parameters): out-of-range poses stay possible, just unlikely.
    ``columns`` restricts it to some parameters (see :func:`partition_prior`).
    """
    return np.exp(log_prior(params, columns))


def partition_prior(params: np.ndarray, partition: str) -> np.ndarray:
    """The prior pi(p_x) of one partition's parameters, ``(P, 24) -> (P,)``."""
    if partition not in PARTITION_INDEX:
        raise KeyError(f"unknown partition {partition!r}; known: {PARTITIONS}")
    return prior(params, PARTITION_INDEX[partition])


def fraction_inside(params: np.ndarray) -> np.ndarray:
    """Fraction of values inside the nominal range, per parameter: ``(T, 24) -> (24,)``."""
    d = distance_outside(params).reshape(-1, N_PARAMS)
    return (d == 0).mean(axis=0)
