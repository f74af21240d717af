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

"""Motion-capture clips in the npz format of ``resources/mocap/README.md`` (CMU, 120 Hz).

The clips drive the synthetic sequences, train the action primitive model and are fitted
into the body model. ``Clip.joints15`` maps the 38-joint CMU skeleton onto the 15 HumanEva
joints of :mod:`hppf_ros.joints`; this mapping is the one every consumer uses:

* pelvis: midpoint of the two hip joints (``LeftUpLeg``, ``RightUpLeg``), the hip centre
  HumanEva's ``torsoDistal`` stands for (the CMU root sits ~10 cm higher, at the sacrum);
* thorax: ``Neck`` (top of the thorax, between the clavicle roots);
* shoulders, elbows, wrists: ``LeftArm``, ``LeftForeArm``, ``LeftHand`` (right alike);
* hips, knees, ankles: ``LeftUpLeg``, ``LeftLeg``, ``LeftFoot`` (right alike);
* head: ``Head_end`` (top of the head).
"""

from __future__ import annotations

import dataclasses
import math
import zipfile
from collections.abc import Sequence
from importlib import resources
from pathlib import Path

import numpy as np

from hppf_ros.errors import HppfError
from hppf_ros.joints import N_JOINTS

#: CMU joint names for each of the 15 HumanEva joints (a pair is averaged).
CMU_TO_HUMANEVA: tuple[tuple[str, ...], ...] = (
    ("LeftUpLeg", "RightUpLeg"),
    ("Neck",),
    ("LeftArm",), ("LeftForeArm",), ("LeftHand",),
    ("RightArm",), ("RightForeArm",), ("RightHand",),
    ("LeftUpLeg",), ("LeftLeg",), ("LeftFoot",),
    ("RightUpLeg",), ("RightLeg",), ("RightFoot",),
    ("Head_end",),
)
assert len(CMU_TO_HUMANEVA) == N_JOINTS

_REQUIRED_KEYS = ("fps", "joint_names", "parents", "offsets", "rotations",
                  "root_translation", "positions")


class ClipError(ValueError, HppfError):
    """A clip file is missing, unreadable or not in the documented npz format."""


@dataclasses.dataclass(frozen=True)
class Clip:
    """One motion-capture clip; positions in metres, world frame z up."""

    name: str
    fps: float
    joint_names: tuple[str, ...]
    parents: np.ndarray          # (J,) int, -1 for the root
    offsets: np.ndarray          # (J, 3) m, rest-pose bone offsets in the parent frame
    rotations: np.ndarray        # (T, J, 3, 3) local rotations
    root_translation: np.ndarray  # (T, 3) m
    positions: np.ndarray        # (T, J, 3) m
    activity: str = ""
    subject: int = 0

    @property
    def n_frames(self) -> int:
        """Number of mocap samples."""
        return int(self.positions.shape[0])

    @property
    def seconds(self) -> float:
        """Duration in seconds."""
        return self.n_frames / self.fps

    def joint(self, name: str) -> np.ndarray:
        """World positions ``(T, 3)`` of one CMU joint, in metres."""
        try:
            return self.positions[:, self.joint_names.index(name)]
        except ValueError:
            raise ClipError(f"clip {self.name}: no joint named {name!r}") from None

    @property
    def joints15(self) -> np.ndarray:
        """The 15 HumanEva joints ``(T, 15, 3)`` in metres (mapping in the module docstring)."""
        idx = [[self.joint_names.index(n) for n in names] for names in CMU_TO_HUMANEVA]
        out = np.empty((self.n_frames, N_JOINTS, 3))
        for j, cols in enumerate(idx):
            out[:, j] = self.positions[:, cols].astype(float).mean(axis=1)
        return out

    def resampled_indices(self, rate_hz: float, start_s: float = 0.0,
                          seconds: float | None = None) -> np.ndarray:
        """Sample indices for playing the clip at ``rate_hz`` (nearest mocap sample)."""
        end_s = self.seconds if seconds is None else min(self.seconds, start_s + seconds)
        times = np.arange(start_s, end_s - 1e-9, 1.0 / rate_hz)
        return np.clip(np.round(times * self.fps).astype(int), 0, self.n_frames - 1)


def shipped_clip_dir() -> Path:
    """Folder of the clips shipped inside the package."""
    return Path(str(resources.files("hppf_ros") / "resources" / "mocap"))


def shipped_clips(activity: str | None = None) -> list[Path]:
    """Paths of the shipped clips, optionally only one activity (``walk``, ``run`` ...)."""
    paths = sorted(shipped_clip_dir().glob("cmu_*.npz"))
    if activity is not None:
        paths = [p for p in paths if p.stem.split("_", 3)[-1] == activity]
    return paths


def resolve_clip(name_or_path: str | Path) -> Path:
    """A clip path from a path or a shipped clip's name (``cmu_07_01_walk`` or ``07_01``)."""
    p = Path(name_or_path)
    if p.is_file():
        return p
    for candidate in shipped_clips():
        stem = candidate.stem
        if str(name_or_path) in (stem, candidate.name, stem[4:9]):
            return candidate
    raise ClipError(f"{name_or_path}: no such clip file and no shipped clip of that name")


def load_clip(name_or_path: str | Path) -> Clip:
    """Load a clip npz; errors name the file and the missing or malformed key."""
    path = resolve_clip(name_or_path)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = [k for k in _REQUIRED_KEYS if k not in z.files]
            if missing:
                raise ClipError(f"{path}: not a clip file, missing keys {missing}")
            data = {k: z[k] for k in z.files}
    except (OSError, zipfile.BadZipFile, ValueError) as exc:
        if isinstance(exc, ClipError):
            raise
        raise ClipError(f"{path}: cannot read clip: {exc}") from exc
    positions = np.asarray(data["positions"])
    if positions.ndim != 3 or positions.shape[2] != 3:
        raise ClipError(f"{path}: 'positions' must be (T, J, 3), got {positions.shape}")
    names = tuple(str(n) for n in data["joint_names"])
    if len(names) != positions.shape[1]:
        raise ClipError(f"{path}: {len(names)} joint names for {positions.shape[1]} joints")
    return Clip(
        name=path.stem,
        fps=float(data["fps"]),
        joint_names=names,
        parents=np.asarray(data["parents"], dtype=int),
        offsets=np.asarray(data["offsets"], dtype=float),
        rotations=np.asarray(data["rotations"]),
        root_translation=np.asarray(data["root_translation"], dtype=float),
        positions=positions,
        activity=str(data.get("activity", "")),
        subject=int(data.get("subject", 0)),
    )


def _heading_rad(clip: Clip, i: int) -> float:
    """Heading of the body at sample ``i``: the hip line's normal (CMU faces -Y at rest)."""
    j = clip.joints15[i]
    left = j[8] - j[11]                     # right hip -> left hip, horizontal
    return math.atan2(left[1], left[0])     # the hip line's angle; the facing is 90 deg off


def _rot_z(angle: np.ndarray) -> np.ndarray:
    """Rotations ``(..., 3, 3)`` about the vertical by ``angle`` rad."""
    c, s = np.cos(angle), np.sin(angle)
    out = np.zeros(np.shape(angle) + (3, 3))
    out[..., 0, 0], out[..., 0, 1], out[..., 1, 0], out[..., 1, 1] = c, -s, s, c
    out[..., 2, 2] = 1.0
    return out


#: Samples between the two poses whose difference is the motion :func:`phase_start` matches.
PHASE_LAG_SAMPLES = 6


def _pelvis_frame(joints15: np.ndarray, heading_rad: float) -> np.ndarray:
    """Joints ``(..., 15, 3)`` about the pelvis, turned so that the heading is 0."""
    rel = joints15 - joints15[..., :1, :]
    return np.einsum("ij,...kj->...ki", _rot_z(np.array(-heading_rad)), rel)


def phase_start(prev: Clip, nxt: Clip, window_s: float) -> int:
    """The sample of ``nxt``'s first ``window_s`` whose pose and motion are ``prev``'s end's.

    Both poses are taken about the pelvis in their own heading's frame; the cost is the
    mean joint distance of the pose plus that of its change over
    :data:`PHASE_LAG_SAMPLES`, so a leg swinging forward does not match one swinging back.
    """
    lag = PHASE_LAG_SAMPLES
    last = prev.n_frames - 1
    j_prev = prev.joints15[[last - lag, last]]
    ref = np.stack([_pelvis_frame(j_prev[i], _heading_rad(prev, last)) for i in (0, 1)])
    j_next = nxt.joints15
    n = min(nxt.n_frames - 1, max(int(round(window_s * nxt.fps)), lag + 1))
    cost = np.full(n, np.inf)
    for k in range(lag, n):
        heading = _heading_rad(nxt, k)
        pose = _pelvis_frame(j_next[k], heading)
        before = _pelvis_frame(j_next[k - lag], heading)
        cost[k] = (np.linalg.norm(pose - ref[1], axis=-1).mean()
                   + np.linalg.norm((pose - before) - (ref[1] - ref[0]), axis=-1).mean())
    return int(np.argmin(cost))


def _from_sample(clip: Clip, k: int) -> Clip:
    """``clip`` from sample ``k`` on."""
    return dataclasses.replace(clip, positions=clip.positions[k:],
                               rotations=clip.rotations[k:],
                               root_translation=clip.root_translation[k:])


def concatenate_clips(clips: Sequence[Clip], name: str, turn_deg: float = 0.0,
                      turn_s: float = 0.0, match_s: float = 0.0) -> Clip:
    """The clips played one after the other as one clip, the root path joined.

    Each clip is turned about the vertical and shifted so that its first sample's heading
    (hip line) and pelvis position (horizontal) are those of the previous clip's last
    sample, so the root trajectory is continuous. With ``match_s`` > 0 each later clip
    starts at the sample of its first ``match_s`` seconds whose pose and motion are nearest
    the previous clip's end (:func:`phase_start`: the same gait phase, a gait cycle being
    about a second), so the limbs move on as they would; with 0 the limbs jump at each
    join (a different gait phase), as at a cut: up to 0.64 m in one sample between two CMU
    07 walks, where a walk moves a joint 60-150 mm in a 20 fps frame set. ``turn_deg``
    adds a turn at each join, spread
    (smoothstep) over the next clip's first ``turn_s`` seconds: the pelvis path is rebuilt
    from the clip's own steps turned by the angle reached at each sample, so it stays
    continuous and bends. Straight walks joined with no turn leave any room (five CMU 07
    walks make 18 m); with 180 deg over 1 s the subject walks back and forth, turning on a
    ~0.4 m radius. All clips need the same rate and skeleton.
    """
    if not clips:
        raise ClipError(f"{name}: no clips to concatenate")
    first = clips[0]
    for c in clips[1:]:
        if c.fps != first.fps or c.joint_names != first.joint_names:
            raise ClipError(f"{name}: clip {c.name} differs from {first.name} in rate or "
                            "skeleton; only clips of one subject can be joined")
    positions = [first.positions.astype(float)]
    roots = [first.root_translation]
    rotations = [first.rotations]
    prev = first
    for c in clips[1:]:
        if match_s > 0:
            c = _from_sample(c, phase_start(prev, c, match_s))
        base = _heading_rad(prev, prev.n_frames - 1) - _heading_rad(c, 0)
        n_turn = max(int(round(turn_s * c.fps)), 1)
        x = np.minimum(np.arange(c.n_frames) / n_turn, 1.0) if turn_s > 0 else \
            np.ones(c.n_frames)
        angle = base + math.radians(turn_deg) * x * x * (3.0 - 2.0 * x)
        rz = _rot_z(angle)                                   # (T, 3, 3)
        pelvis = c.joints15[:, 0].copy()
        pelvis[:, 2] = 0.0
        steps = np.einsum("tij,tj->ti", rz[1:], np.diff(pelvis, axis=0))
        q = np.zeros_like(pelvis)
        q[:, :2] = prev.joints15[-1, 0, :2]       # the previous clip's last pelvis
        q[1:] += np.cumsum(steps, axis=0)
        pos = np.einsum("tij,tkj->tki", rz, c.positions.astype(float) - pelvis[:, None]) \
            + q[:, None]
        root = c.parents < 0
        rot = c.rotations.astype(float).copy()
        rot[:, root] = rz[:, None] @ rot[:, root]
        positions.append(pos)
        roots.append(np.einsum("tij,tj->ti", rz, c.root_translation - pelvis) + q)
        rotations.append(rot)
        prev = dataclasses.replace(c, positions=pos)
    return dataclasses.replace(
        first, name=name, positions=np.concatenate(positions),
        root_translation=np.concatenate(roots), rotations=np.concatenate(rotations))


def save_clip(clip: Clip, path: str | Path) -> Path:
    """Write ``clip`` in the npz format :func:`load_clip` reads (written whole, then renamed)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.partial.npz")
    np.savez(tmp, fps=clip.fps, joint_names=np.array(clip.joint_names),
             parents=clip.parents, offsets=clip.offsets, rotations=clip.rotations,
             root_translation=clip.root_translation, positions=clip.positions,
             activity=clip.activity, subject=clip.subject)
    tmp.replace(path)
    return path
