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

"""HumanEva pose error metrics: 3D absolute/relative error in mm, 2D error in pixels.

Two definitions are offered because they give different numbers on the same poses
(humaneva.md section 5) and a reported score has to say which one it is:

``paper`` (default)
    The IJCV paper's Eq. 3: the mean Euclidean distance over the M = 15 virtual joints of
    :data:`hppf_ros.joints.JOINT_NAMES`, restricted to the markers enabled in both poses
    (the paper's delta-hat selection). 20-point ``body_pose`` inputs are first converted with
    :func:`hppf_ros.joints.body_pose_to_joints` (positions averaged). The relative variant
    subtracts each pose's own pelvis (joint 0) and scores the 14 other joints.

``toolbox``
    The official MATLAB ``@body_pose/error.m`` and ``error_rel.m`` as written, on the 20
    ``body_pose`` points with their Enabled flags: a paired joint (thorax, elbows, knees)
    is the mean of the *errors* of its two copies and is dropped from the list when both
    errors are exactly zero (``any([e1 e2])`` is false); the relative error has 14 entries
    and swaps the head markers (thorax pairs ``torsoProximal`` with ``headDistal``, head is
    ``headProximal``). A 15-joint input is expanded with
    :func:`hppf_ros.joints.joints_to_body_pose`, i.e. treated as a tree model. Where the
    MATLAB code would fail (an enabled/disabled mismatch on a single-marker joint appends an
    empty value) the entry is skipped, which is the paper's delta-hat.

In both modes a relative error needs the root: if the pelvis (``torsoDistal``) is disabled
in either pose, that frame has nothing to score.

Units: 3D positions come in metres (SI inside the package) and errors are reported in mm;
2D errors are in pixels, measured in the image after projecting both poses with the same
camera (humaneva.md 5.4). Frames whose ground truth is invalid (``valid`` mask false, or a
non-finite coordinate in an enabled ground-truth marker) are skipped and counted, never
scored; so are frames where no marker is enabled in both poses.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Literal, Protocol

import numpy as np

from hppf_ros.joints import (
    BODY_POSE_INDEX,
    BODY_POSE_NAMES,
    BODY_POSE_TO_JOINTS,
    JOINT_INDEX,
    JOINT_NAMES,
    N_BODY_POSE,
    N_JOINTS,
    body_pose_to_joints,
    joints_to_body_pose,
)

Mode = Literal["paper", "toolbox"]
MODES: tuple[str, ...] = ("paper", "toolbox")

_M_TO_MM = 1000.0
_PELVIS = JOINT_INDEX["pelvis"]
_TORSO_DISTAL = BODY_POSE_INDEX["torsoDistal"]

# Toolbox entries, in JOINT_NAMES order, as tuples of body_pose indices. error.m groups the
# 20 points exactly like the position conversion of joints.py (the same proximal/distal
# copies per joint), so the absolute entries are read off that matrix instead of restated.
_TOOLBOX_ABS: tuple[tuple[int, ...], ...] = tuple(
    tuple(int(k) for k in np.flatnonzero(row)) for row in BODY_POSE_TO_JOINTS
)


def _toolbox_rel_entries() -> tuple[tuple[int, ...], ...]:
    # error_rel.m: no pelvis entry; thorax = (torsoProximal, headDistal); head = headProximal.
    swapped = {
        "thorax": (BODY_POSE_INDEX["torsoProximal"], BODY_POSE_INDEX["headDistal"]),
        "head": (BODY_POSE_INDEX["headProximal"],),
    }
    return tuple(
        swapped.get(name, _TOOLBOX_ABS[j])
        for j, name in enumerate(JOINT_NAMES) if j != _PELVIS
    )


_TOOLBOX_REL = _toolbox_rel_entries()
_REL_NAMES: tuple[str, ...] = tuple(n for j, n in enumerate(JOINT_NAMES) if j != _PELVIS)


class Projector(Protocol):
    """What :func:`error_2d` needs from a camera (e.g. :class:`hppf_ros.camera.Camera`)."""

    def project(self, points_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Map ``(M, 3)`` world points in metres to ``(M, 2)`` pixels and an ``(M,)`` mask."""
        ...


@dataclasses.dataclass(frozen=True)
class PoseErrors:
    """Per-frame and per-joint errors of a pose sequence, plus its summary statistics.

    ``per_joint[t, k]`` is the error of entry ``joint_names[k]`` in frame ``t`` (NaN where the
    entry was not scored); ``per_frame[t]`` is the mean over the scored entries of frame ``t``
    (the paper's D), NaN for skipped frames. A single pose is a sequence of one frame.
    """

    per_frame: np.ndarray
    per_joint: np.ndarray
    joint_names: tuple[str, ...]
    evaluated: np.ndarray
    unit: str
    mode: str
    relative: bool

    @property
    def n_frames(self) -> int:
        """Number of frames given."""
        return int(self.per_frame.shape[0])

    @property
    def n_evaluated(self) -> int:
        """Frames that were scored."""
        return int(np.count_nonzero(self.evaluated))

    @property
    def n_skipped(self) -> int:
        """Frames not scored (invalid ground truth, or no marker enabled in both poses)."""
        return self.n_frames - self.n_evaluated

    @property
    def mean(self) -> float:
        """Sequence score: plain mean of the per-frame errors (NaN if no frame scored)."""
        scored = self.per_frame[self.evaluated]
        return float(scored.mean()) if scored.size else math.nan

    @property
    def std(self) -> float:
        """Population standard deviation of the per-frame errors (NaN if no frame scored)."""
        scored = self.per_frame[self.evaluated]
        return float(scored.std()) if scored.size else math.nan

    @property
    def per_joint_mean(self) -> np.ndarray:
        """``(K,)`` mean error of each entry over the frames where it was scored."""
        return _nanmean(self.per_joint, axis=0)


def error_3d(
    gt_m: np.ndarray,
    est_m: np.ndarray,
    *,
    mode: Mode = "paper",
    relative: bool = False,
    valid: np.ndarray | None = None,
    gt_enabled: np.ndarray | None = None,
    est_enabled: np.ndarray | None = None,
) -> PoseErrors:
    """3D pose error in **mm** between ground truth and estimate given in **metres**.

    ``gt_m``, ``est_m``: ``(T, N, 3)`` or ``(N, 3)`` with N = 15 joints or 20 body_pose points
    (the two may differ). ``valid``: ``(T,)`` ground-truth validity (humaneva.md 3.9).
    ``gt_enabled`` / ``est_enabled``: ``(N,)`` or ``(T, N)`` marker masks of that pose
    (toolbox ``<name>Enabled``; the paper's delta-hat for the estimate). In ``paper`` mode a
    joint averaged from two body_pose copies counts as enabled only if both copies are.
    """
    prepared = _prepare(gt_m, est_m, 3, mode, valid, gt_enabled, est_enabled)
    return _score(prepared, _M_TO_MM, "mm", relative)


def error_2d(
    gt_m: np.ndarray,
    est_m: np.ndarray,
    camera: Projector,
    *,
    mode: Mode = "paper",
    relative: bool = False,
    valid: np.ndarray | None = None,
    gt_enabled: np.ndarray | None = None,
    est_enabled: np.ndarray | None = None,
) -> PoseErrors:
    """2D pose error in **pixels**: project both 3D poses (metres) with ``camera``, then score.

    Arguments as :func:`error_3d`. The points are projected in the mode's own point set (15
    joints for ``paper``, so the joint is averaged in 3D before projection; the 20 points for
    ``toolbox``, as ``project2d`` does). A point the camera reports as not projectable
    (behind the camera) counts as a disabled marker of that pose.
    """
    p = _prepare(gt_m, est_m, 3, mode, valid, gt_enabled, est_enabled)
    gt_px, gt_ok = _project(camera, p.gt, p.gt_en)
    est_px, est_ok = _project(camera, p.est, p.est_en)
    projected = dataclasses.replace(
        p, gt=gt_px, est=est_px, gt_en=p.gt_en & gt_ok, est_en=p.est_en & est_ok
    )
    return _score(projected, 1.0, "px", relative)


def error_pixels(
    gt_px: np.ndarray,
    est_px: np.ndarray,
    *,
    mode: Mode = "paper",
    relative: bool = False,
    valid: np.ndarray | None = None,
    gt_enabled: np.ndarray | None = None,
    est_enabled: np.ndarray | None = None,
) -> PoseErrors:
    """2D error in pixels of poses already in the image, ``(T, N, 2)`` or ``(N, 2)``.

    For 2D trackers that fill a 2D body_pose directly (humaneva.md 5.4). Note that in
    ``paper`` mode a 20-point input is converted by averaging the 2D points.
    """
    prepared = _prepare(gt_px, est_px, 2, mode, valid, gt_enabled, est_enabled)
    return _score(prepared, 1.0, "px", relative)


def summarise_errors(errors: PoseErrors, *, per_frame: bool = False) -> dict[str, Any]:
    """JSON-ready summary (plain floats, ints, strings, lists; NaN becomes ``None``).

    Means are in ``errors.unit`` (mm for 3D, px for 2D). ``mode`` and ``relative`` are
    recorded so a reported number says which definition produced it.
    """
    out: dict[str, Any] = {
        "unit": errors.unit,
        "mode": errors.mode,
        "relative": errors.relative,
        "mean": _json_float(errors.mean),
        "std": _json_float(errors.std),
        "n_evaluated": errors.n_evaluated,
        "n_skipped": errors.n_skipped,
        "joints": list(errors.joint_names),
        "per_joint_mean": [_json_float(v) for v in errors.per_joint_mean],
    }
    if per_frame:
        out["per_frame"] = [_json_float(v) for v in errors.per_frame]
    return out


# --------------------------------------------------------------------------- internals


@dataclasses.dataclass(frozen=True)
class _Prepared:
    """Both poses in the mode's point set, with masks; ``scored`` = frames to score."""

    gt: np.ndarray       # (T, P, D), non-finite values only where never used (zeroed)
    est: np.ndarray      # (T, P, D)
    gt_en: np.ndarray    # (T, P) bool
    est_en: np.ndarray   # (T, P) bool
    scored: np.ndarray   # (T,) bool: ground truth valid
    mode: str


def _prepare(
    gt: np.ndarray,
    est: np.ndarray,
    dim: int,
    mode: str,
    valid: np.ndarray | None,
    gt_enabled: np.ndarray | None,
    est_enabled: np.ndarray | None,
) -> _Prepared:
    if mode not in MODES:
        raise ValueError(f"error mode must be one of {MODES}, got {mode!r}")
    gt = _as_batch(gt, "ground truth", dim)
    est = _as_batch(est, "estimate", dim)
    n_frames = gt.shape[0]
    if est.shape[0] != n_frames:
        raise ValueError(
            f"ground truth has {n_frames} frames but the estimate has {est.shape[0]}"
        )
    gt_en = _as_mask(gt_enabled, gt.shape[:2], "gt_enabled")
    est_en = _as_mask(est_enabled, est.shape[:2], "est_enabled")
    scored = np.ones(n_frames, dtype=bool) if valid is None else _as_valid(valid, n_frames)
    # Invalid ground truth: any non-finite coordinate in an enabled marker (humaneva.md 5.5).
    gt_finite = np.isfinite(gt).all(axis=-1)
    scored &= ~(gt_en & ~gt_finite).any(axis=1)
    # Never-used values (disabled markers, skipped frames) are zeroed so that averaging and
    # projection cannot spread a NaN into markers that are scored.
    gt = np.where((gt_en & scored[:, None])[..., None], gt, 0.0)
    est_used = est_en & scored[:, None]
    bad = est_used & ~np.isfinite(est).all(axis=-1)
    if bad.any():
        t, k = np.argwhere(bad)[0]
        names = JOINT_NAMES if est.shape[1] == N_JOINTS else BODY_POSE_NAMES
        raise ValueError(
            f"estimate has a non-finite coordinate at frame {t}, marker {names[k]!r}; "
            "disable markers that were not estimated (est_enabled) instead"
        )
    est = np.where(est_used[..., None], est, 0.0)
    gt, gt_en = _to_point_set(gt, gt_en, mode)
    est, est_en = _to_point_set(est, est_en, mode)
    return _Prepared(gt, est, gt_en, est_en, scored, mode)


def _as_batch(x: np.ndarray, what: str, dim: int) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.ndim == 2:
        x = x[None]
    if x.ndim != 3 or x.shape[1] not in (N_JOINTS, N_BODY_POSE) or x.shape[2] != dim:
        raise ValueError(
            f"{what} must have shape (T, 15 or 20, {dim}) or (15 or 20, {dim}), "
            f"got {np.shape(x)}"
        )
    return x


def _as_mask(mask: np.ndarray | None, shape: tuple[int, int], what: str) -> np.ndarray:
    if mask is None:
        return np.ones(shape, dtype=bool)
    m = np.asarray(mask)
    if m.dtype != bool:
        raise ValueError(f"{what} must be a boolean array, got dtype {m.dtype}")
    if m.shape == shape[1:]:
        m = np.broadcast_to(m, shape)
    if m.shape != shape:
        raise ValueError(f"{what} must have shape ({shape[1]},) or {shape}, got {m.shape}")
    return m.copy()


def _as_valid(valid: np.ndarray, n_frames: int) -> np.ndarray:
    v = np.asarray(valid)
    if v.dtype != bool or v.shape != (n_frames,):
        raise ValueError(
            f"valid must be a boolean array of shape ({n_frames},), "
            f"got dtype {v.dtype} shape {v.shape}"
        )
    return v.copy()


def _to_point_set(
    x: np.ndarray, enabled: np.ndarray, mode: str
) -> tuple[np.ndarray, np.ndarray]:
    """Convert to 15 joints (paper) or 20 body_pose points (toolbox), masks alike."""
    n = x.shape[1]
    if mode == "paper" and n == N_BODY_POSE:
        # A joint averaged from two copies is only known when both copies are enabled.
        disabled_sources = (~enabled).astype(float) @ (BODY_POSE_TO_JOINTS > 0).T
        return body_pose_to_joints(x), disabled_sources == 0
    if mode == "toolbox" and n == N_JOINTS:
        expanded = joints_to_body_pose(enabled[..., None].astype(float))[..., 0]
        return joints_to_body_pose(x), expanded > 0.5
    return x, enabled


def _project(
    camera: Projector, x_m: np.ndarray, enabled: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    n_frames, n_points, _ = x_m.shape
    uv, ok = camera.project(x_m.reshape(-1, 3))
    uv = np.asarray(uv, dtype=float)
    ok = np.asarray(ok, dtype=bool)
    if uv.shape != (n_frames * n_points, 2) or ok.shape != (n_frames * n_points,):
        raise ValueError(
            f"camera.project must return ((M, 2), (M,)) for M = {n_frames * n_points} "
            f"points, got {uv.shape} and {ok.shape}"
        )
    ok = ok & np.isfinite(uv).all(axis=-1)
    uv = np.where(ok[:, None], uv, 0.0)
    return uv.reshape(n_frames, n_points, 2), ok.reshape(n_frames, n_points) & enabled


def _score(p: _Prepared, scale: float, unit: str, relative: bool) -> PoseErrors:
    gt, est = p.gt * scale, p.est * scale
    both = p.gt_en & p.est_en
    root = _PELVIS if p.mode == "paper" else _TORSO_DISTAL
    if relative:
        gt = gt - gt[:, root : root + 1]
        est = est - est[:, root : root + 1]
        both = both & both[:, root : root + 1]
    dist = np.where(both, np.linalg.norm(gt - est, axis=-1), np.nan)
    if p.mode == "toolbox":
        per_joint = _toolbox_entries(dist, _TOOLBOX_REL if relative else _TOOLBOX_ABS)
    else:
        per_joint = np.delete(dist, _PELVIS, axis=1) if relative else dist
    entries = _REL_NAMES if relative else JOINT_NAMES
    per_joint = np.where(p.scored[:, None], per_joint, np.nan)
    per_frame = _nanmean(per_joint, axis=1)
    evaluated = np.isfinite(per_frame)
    return PoseErrors(per_frame, per_joint, tuple(entries), evaluated, unit, p.mode, relative)


def _toolbox_entries(dist: np.ndarray, entries: tuple[tuple[int, ...], ...]) -> np.ndarray:
    """The error list of error.m/error_rel.m; NaN where the toolbox appends nothing."""
    out = np.full((dist.shape[0], len(entries)), np.nan)
    for k, points in enumerate(entries):
        e = dist[:, list(points)]
        if len(points) == 1:
            out[:, k] = e[:, 0]
            continue
        present = np.isfinite(e)
        # MATLAB ``any([e1 e2])``: false when both are exactly 0 or absent -> entry dropped.
        keep = (present & (e != 0)).any(axis=1)
        total = np.where(present, e, 0.0).sum(axis=1)
        count = present.sum(axis=1)
        out[keep, k] = total[keep] / count[keep]
    return out


def _nanmean(x: np.ndarray, axis: int) -> np.ndarray:
    present = np.isfinite(x)
    count = present.sum(axis=axis)
    total = np.where(present, x, 0.0).sum(axis=axis)
    return np.divide(total, count, out=np.full(total.shape, np.nan), where=count > 0)


def _json_float(v: float) -> float | None:
    v = float(v)
    return v if math.isfinite(v) else None
