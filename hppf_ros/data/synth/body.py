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

"""The rendered body: capsules and ellipsoids hung on the 38-joint CMU skeleton.

The synthetic images must show a body that is *not* the tracker's ten truncated cones, so
the tracker meets a real model mismatch, as on real data. The body here is built from the
mocap skeleton itself: a capsule per bone (thighs, shanks, feet with heels, clavicles,
upper arms, forearms, hands, neck) and ellipsoids for the pelvis, abdomen, chest and head,
oriented by the CMU segment rotations. Its girths and clothing colours are drawn once per
subject from a seeded generator (``BodyShape.sample``), so two subjects differ in shape and
look while one seed always gives the same person.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from hppf_ros.data.synth.skeleton import Pose

# Material ids: one colour each in ``BodyShape.palette``; HEAD is skin with hair on the
# top and back of the head (decided per pixel by the renderer).
SHIRT, TROUSERS, SKIN, HAIR, SHOES = range(5)
HEAD = 5
N_COLOURS = 5

_SHIRTS = ((0.70, 0.12, 0.12), (0.12, 0.30, 0.65), (0.15, 0.55, 0.25), (0.85, 0.65, 0.10),
           (0.55, 0.20, 0.55), (0.90, 0.90, 0.88), (0.20, 0.60, 0.65))
_TROUSERS = ((0.12, 0.16, 0.32), (0.10, 0.10, 0.11), (0.55, 0.48, 0.33), (0.30, 0.32, 0.34))
_SKINS = ((0.94, 0.78, 0.66), (0.85, 0.64, 0.49), (0.66, 0.46, 0.33), (0.45, 0.30, 0.21))
_HAIRS = ((0.08, 0.06, 0.05), (0.30, 0.18, 0.09), (0.70, 0.55, 0.30), (0.45, 0.40, 0.38))
_SHOES = ((0.06, 0.06, 0.06), (0.92, 0.92, 0.92), (0.35, 0.22, 0.12))

# Nominal girths (metres) of an average adult; ``sample`` scales them per subject.
_RADII = {
    "thigh": 0.072, "shank": 0.052, "foot": 0.040, "heel": 0.035,
    "clavicle": 0.055, "upper_arm": 0.047, "forearm": 0.038, "hand": 0.030, "neck": 0.052,
}
_SEMI_AXES = {  # (left, posterior, up) semi-axes in the segment's CMU frame
    "pelvis": (0.165, 0.110, 0.125), "abdomen": (0.145, 0.100, 0.135),
    "chest": (0.165, 0.108, 0.150), "head": (0.078, 0.098, 0.112),
}


@dataclasses.dataclass(frozen=True)
class BodyShape:
    """One subject's look: capsule radii and ellipsoid semi-axes (m) and a colour palette."""

    radii: dict[str, float]
    semi_axes: dict[str, tuple[float, float, float]]
    palette: np.ndarray   # (N_COLOURS, 3) RGB in [0, 1], indexed by material id

    @classmethod
    def nominal(cls) -> BodyShape:
        """The average body in a fixed outfit (for tests and as the sampling centre)."""
        palette = np.array([_SHIRTS[0], _TROUSERS[0], _SKINS[0], _HAIRS[0], _SHOES[0]])
        return cls(dict(_RADII), {k: tuple(v) for k, v in _SEMI_AXES.items()}, palette)

    @classmethod
    def sample(cls, rng: np.random.Generator) -> BodyShape:
        """A random subject: overall girth x0.88-1.15, each part a further +-6 %, clothes."""
        girth = rng.uniform(0.88, 1.15)
        radii = {k: v * girth * rng.uniform(0.94, 1.06) for k, v in _RADII.items()}
        semi = {k: tuple(float(a) for a in np.asarray(v) * girth * rng.uniform(0.94, 1.06, 3))
                for k, v in _SEMI_AXES.items()}
        semi["head"] = tuple(a / girth * rng.uniform(0.97, 1.03) for a in semi["head"])
        picks = [table[rng.integers(len(table))]
                 for table in (_SHIRTS, _TROUSERS, _SKINS, _HAIRS, _SHOES)]
        palette = np.clip(np.array(picks) + rng.normal(0.0, 0.03, (N_COLOURS, 3)), 0.0, 1.0)
        return cls(radii, semi, palette)


@dataclasses.dataclass(frozen=True)
class BodyGeometry:
    """Primitives of the body for T frames, world metres.

    Capsule k is the segment ``cap_a[:, k] -> cap_b[:, k]`` thickened by ``cap_r[k]``;
    ellipsoid e is ``ell_c[:, e] + ell_axes[:, e] @ q`` for unit vectors q (the columns of
    ``ell_axes`` are the world semi-axes: left, posterior, up of its segment). ``*_frame``
    are the CMU segment rotations the primitives hang on (for placing markers).
    """

    cap_names: tuple[str, ...]
    cap_a: np.ndarray        # (T, K, 3)
    cap_b: np.ndarray        # (T, K, 3)
    cap_r: np.ndarray        # (K,)
    cap_material: np.ndarray  # (K,) int
    cap_frame: np.ndarray    # (T, K, 3, 3)
    ell_names: tuple[str, ...]
    ell_c: np.ndarray        # (T, E, 3)
    ell_axes: np.ndarray     # (T, E, 3, 3)
    ell_material: np.ndarray  # (E,) int

    @property
    def n_frames(self) -> int:
        """Number of frames."""
        return int(self.cap_a.shape[0])

    def at(self, t: int) -> BodyGeometry:
        """The primitives of frame ``t`` only (leading axis of length 1)."""
        s = slice(t, t + 1)
        return dataclasses.replace(
            self, cap_a=self.cap_a[s], cap_b=self.cap_b[s], cap_frame=self.cap_frame[s],
            ell_c=self.ell_c[s], ell_axes=self.ell_axes[s],
        )

    def capsule_surface(self, name: str, along: float, direction_local: np.ndarray,
                        extra_m: float = 0.0) -> np.ndarray:
        """Points ``(T, 3)`` on capsule ``name``, ``extra_m`` outside its surface.

        ``along`` in [0, 1] picks the axis point; ``direction_local`` (segment frame) is
        made perpendicular to the axis and gives the side.
        """
        k = self.cap_names.index(name)
        a, b = self.cap_a[:, k], self.cap_b[:, k]
        axis = _unit(b - a)
        d = np.einsum("tij,j->ti", self.cap_frame[:, k], np.asarray(direction_local, float))
        d = _unit(d - np.sum(d * axis, axis=-1, keepdims=True) * axis)
        return a + along * (b - a) + (self.cap_r[k] + extra_m) * d

    def ellipsoid_surface(self, name: str, direction_local: np.ndarray,
                          extra_m: float = 0.0) -> np.ndarray:
        """Points ``(T, 3)`` on ellipsoid ``name`` toward a local direction, ``extra_m`` out."""
        e = self.ell_names.index(name)
        q = np.asarray(direction_local, float)
        q = q / np.linalg.norm(q)
        axes = self.ell_axes[:, e]
        surf = self.ell_c[:, e] + axes @ q
        normal = _unit(np.linalg.solve(np.swapaxes(axes, -1, -2), np.broadcast_to(
            q, axes.shape[:-1])[..., None])[..., 0])
        return surf + extra_m * normal


def _unit(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def _offset(pose: Pose, joint: str, local: tuple[float, float, float]) -> np.ndarray:
    """A point given in a joint's segment frame (m): ``p[joint] + G[joint] @ local``."""
    return pose.joint(joint) + pose.direction(joint, np.asarray(local, dtype=float))


def build_body(pose: Pose, shape: BodyShape) -> BodyGeometry:
    """The body primitives of every frame of ``pose``."""
    r = shape.radii
    caps: list[tuple[str, np.ndarray, np.ndarray, float, int, str]] = []
    for side, s in (("Left", "L"), ("Right", "R")):
        caps += [
            (f"{s}thigh", pose.joint(f"{side}UpLeg"), pose.joint(f"{side}Leg"), r["thigh"],
             TROUSERS, f"{side}UpLeg"),
            (f"{s}shank", pose.joint(f"{side}Leg"), pose.joint(f"{side}Foot"), r["shank"],
             TROUSERS, f"{side}Leg"),
            (f"{s}foot", pose.joint(f"{side}Foot"), pose.joint(f"{side}ToeBase_end"),
             r["foot"], SHOES, f"{side}Foot"),
            (f"{s}heel", pose.joint(f"{side}Foot"),
             _offset(pose, f"{side}Foot", (0.0, 0.035, -0.045)), r["heel"], SHOES,
             f"{side}Foot"),
            (f"{s}clavicle", pose.joint(f"{side}Shoulder"), pose.joint(f"{side}Arm"),
             r["clavicle"], SHIRT, f"{side}Shoulder"),
            (f"{s}upper_arm", pose.joint(f"{side}Arm"), pose.joint(f"{side}ForeArm"),
             r["upper_arm"], SHIRT, f"{side}Arm"),
            (f"{s}forearm", pose.joint(f"{side}ForeArm"), pose.joint(f"{side}Hand"),
             r["forearm"], SKIN, f"{side}ForeArm"),
            (f"{s}hand", pose.joint(f"{side}Hand"), pose.joint(f"{side}HandIndex1_end"),
             r["hand"], SKIN, f"{side}Hand"),
        ]
    caps.append(("neck", pose.joint("Neck"), pose.joint("Head"), r["neck"], SKIN, "Neck"))

    sa = shape.semi_axes
    hips = 0.5 * (pose.joint("LeftUpLeg") + pose.joint("RightUpLeg"))
    head_up = sa["head"][2]
    ells = [
        ("pelvis", hips + pose.direction("Hips", (0.0, 0.0, 0.045)), "Hips", TROUSERS),
        ("abdomen", pose.joint("Spine"), "Spine", SHIRT),
        ("chest", _offset(pose, "Spine1", (0.0, 0.0, -0.02)), "Spine1", SHIRT),
        # the head's top touches the CMU head end, its centre a little anterior
        ("head", _offset(pose, "Head_end", (0.0, -0.012, -head_up)), "Head", HEAD),
    ]
    ell_axes = np.stack(
        [pose.frame(seg) * np.asarray(sa[name])[None, None, :] for name, _, seg, _ in ells],
        axis=1,
    )
    return BodyGeometry(
        cap_names=tuple(c[0] for c in caps),
        cap_a=np.stack([c[1] for c in caps], axis=1),
        cap_b=np.stack([c[2] for c in caps], axis=1),
        cap_r=np.array([c[3] for c in caps]),
        cap_material=np.array([c[4] for c in caps]),
        cap_frame=np.stack([pose.frame(c[5]) for c in caps], axis=1),
        ell_names=tuple(e[0] for e in ells),
        ell_c=np.stack([e[1] for e in ells], axis=1),
        ell_axes=ell_axes,
        ell_material=np.array([e[3] for e in ells]),
    )

