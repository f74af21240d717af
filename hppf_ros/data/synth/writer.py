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

"""Write a synthetic HumanEva-II sequence from a real mocap clip, in the real layout.

The output is a HumanEva-II subject folder (humaneva.md 1.3, 7) that the HumanEva reader
and the bag converter treat exactly like real data::

    <root>/<subject>/Calibration_Data/C1.cal ... Cn.cal
    <root>/<subject>/Image_Data/<action>_<trial>_(Ck)/img_0001.png ...   (60 Hz)
    <root>/<subject>/Background/Background_1_(Ck)/img_0001.png ...       (empty room)
    <root>/<subject>/Sync_Data/<action>_<trial>_(Ck).ofs                 (1, 1, 2)
    <root>/<subject>/Mocap_Data/<action>_<trial>.mat (+ empty .c3d), Static.mat (+ .c3d),
                                <subject>.mp
    <root>/synth_<subject>_<action>_<trial>.json                         (provenance)

Timing: the clip (120 Hz) is centred horizontally in the capture area; video frame F
(1-based, 60 Hz) shows clip sample ``i0 + 2 (F - 1)`` with ``i0 = round(start * 120)`` and
is mocap row ``2F - 1`` (hardware sync, ``.ofs`` = 1, 1, 2). The mocap trial has
``2 n + 2`` rows (humaneva.md 7.4); rows past the clip's end repeat its last sample.

Absence (``SynthParams.absent_s``): during each window ``[a, b)`` s of sequence time
(frame F is at ``(F - 1) / 60`` s) the subject is out of the capture volume. Those frames
show the empty room (background plus the same sensor noise) in every camera, and their
mocap rows hold zeros, which is how Vicon writes lost markers: the toolbox's validity test
(humaneva.md 3.9) then marks the frame invalid, the reader gives no ground truth for it and
``hppf humaneva2bag`` writes no ``/ground_truth/joints`` message. The clip's time runs on
while the subject is away, so the subject reappears where the clip is at the window's end
(a tracker sees a jump, as after a walk out of view and back). Cameras, body and room are
planned from the whole clip as without absence, so every other file keeps its bytes.

The subject folder is assembled in a hidden temporary sibling and renamed into place
when complete, so an interrupted run leaves no half-written sequence.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shutil
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from hppf_ros import __version__
from hppf_ros.camera import CalData, Camera, write_cal
from hppf_ros.data.clips import Clip
from hppf_ros.data.humaneva.sync import VIDEO_RATE_HZ, OffsetFile, write_ofs
from hppf_ros.data.humaneva.write import write_mocap_mat, write_mp
from hppf_ros.data.synth.body import BodyGeometry, BodyShape, build_body
from hppf_ros.data.synth.imaging import Drift, Floor, ImagingParams, expose, render_realistic
from hppf_ros.data.synth.markers import MocapTrials, synthesise_mocap
from hppf_ros.data.synth.render import CameraRays, add_sensor_noise, render_body
from hppf_ros.data.synth.rig import RigSpec, check_visibility, fit_rig
from hppf_ros.data.synth.scene import Scene
from hppf_ros.data.synth.skeleton import clip_pose, rest_pose
from hppf_ros.errors import HppfError

MOCAP_RATE_HZ = 2.0 * VIDEO_RATE_HZ  # HumanEva-II mocap: two rows per video frame
#: Rows of the static trial (a neutral T-pose).
STATIC_ROWS = 5
#: Extra room around the camera circle, m.
ROOM_MARGIN_M = 2.0


class SynthError(ValueError, HppfError):
    """The requested synthetic sequence cannot be made (bad clip, range or output folder)."""


@dataclasses.dataclass(frozen=True)
class SynthParams:
    """Everything that determines a synthetic sequence (with the clip and the seed)."""

    subject: str = "S2"
    action: str = "Combo"
    trial: int = 1
    start_s: float = 0.0
    seconds: float | None = None      # None: to the end of the clip
    rig: RigSpec = dataclasses.field(default_factory=RigSpec)
    noise_sigma: float = 2.0          # sensor noise, 8-bit levels
    n_background: int = 10            # empty-room frames per camera
    image_prefix: str = "img_"
    png_compression: int = 1
    #: Windows ``(start, end)`` of sequence time, s, in which the subject is absent.
    absent_s: tuple[tuple[float, float], ...] = ()
    #: Realistic imaging (shadow, blur, drift, shot noise, JPEG); None: clean frames.
    imaging: ImagingParams | None = None


def params_record(params: SynthParams) -> dict:
    """``params`` as JSON-ready data: the cache key's and the manifest's view of them.

    ``absent_s`` and ``imaging`` appear only when set, so a sequence without them has the
    record (and hence the cache folder and the manifest bytes) it had before they existed.
    """
    record = dataclasses.asdict(params)
    if not params.absent_s:
        del record["absent_s"]
    if params.imaging is None:
        del record["imaging"]
    return record


def absent_frames(n_frames: int, absent_s: tuple[tuple[float, float], ...]) -> np.ndarray:
    """``(n_frames,)`` bool: video frame ``F = i + 1`` is absent if ``a <= i / 60 < b``.

    A window must be ``0 <= a < b`` and start inside the sequence; it may run past the
    end (absent to the end).
    """
    duration_s = n_frames / VIDEO_RATE_HZ
    times_s = np.arange(n_frames) / VIDEO_RATE_HZ
    out = np.zeros(n_frames, dtype=bool)
    for a, b in absent_s:
        if not (math.isfinite(a) and math.isfinite(b) and 0.0 <= a < b):
            raise SynthError(f"--absent {a:g}:{b:g}: need 0 <= start < end (seconds)")
        if a >= duration_s:
            raise SynthError(f"--absent {a:g}:{b:g}: starts after the sequence's end "
                             f"({duration_s:.3f} s, {n_frames} frames)")
        out |= (times_s >= a - 1e-9) & (times_s < b - 1e-9)
    return out


@dataclasses.dataclass(frozen=True)
class SynthResult:
    """What was written, and the ground truth the construction targets.

    ``targets_m[F - 1]`` are the 15 HumanEva joints of video frame F (world metres) that
    the toolbox conversion of the written mocap reproduces; they equal the clip's
    ``joints15`` at ``clip_indices`` plus ``offset_m`` except the head (see ``markers``),
    and are NaN where ``absent`` (no ground truth: the subject is out of view).
    """

    root: Path
    subject_dir: Path
    cameras: list[Camera]
    radius_m: float
    offset_m: np.ndarray        # (3,) translation applied to the clip
    clip_indices: np.ndarray    # (n,) clip sample of each video frame
    targets_m: np.ndarray       # (n, 15, 3)
    n_frames: int
    render_seconds: float
    absent: np.ndarray          # (n,) bool: frames without the subject (and ground truth)


def _sequence_dirname(p: SynthParams, cam: str) -> str:
    return f"{p.action}_{p.trial}_({cam})"


def frame_range(clip: Clip, start_s: float, seconds: float | None) -> tuple[int, int]:
    """``(i0, n)``: first clip sample and number of 60 Hz video frames."""
    if abs(clip.fps - MOCAP_RATE_HZ) > 1e-9:
        raise SynthError(
            f"clip {clip.name}: HumanEva-II needs 120 Hz mocap (2 rows per 60 Hz video "
            f"frame), the clip is {clip.fps} Hz"
        )
    if start_s < 0 or start_s >= clip.seconds:
        raise SynthError(f"clip {clip.name}: --start {start_s} s outside 0..{clip.seconds:.3f} s")
    i0 = int(round(start_s * clip.fps))
    n_max = (clip.n_frames - 1 - i0) // 2 + 1
    if seconds is None:
        return i0, n_max
    n = int(math.floor(seconds * VIDEO_RATE_HZ + 1e-9))
    if n < 1 or n > n_max:
        raise SynthError(
            f"clip {clip.name}: --seconds {seconds} gives {n} video frames; from "
            f"--start {start_s} s the clip has {n_max} ({n_max / VIDEO_RATE_HZ:.3f} s)"
        )
    return i0, n


def _write_png(path: Path, rgb: np.ndarray, compression: int) -> None:
    if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1]),
                       [cv2.IMWRITE_PNG_COMPRESSION, compression]):
        raise SynthError(f"{path}: could not write PNG")


@dataclasses.dataclass(frozen=True)
class SynthPlan:
    """Everything a sequence is rendered from, before any file is written."""

    params: SynthParams
    clip: Clip
    n_frames: int
    rows: np.ndarray            # (2n + 2,) clip sample of each mocap row
    offset_m: np.ndarray        # (3,)
    shape: BodyShape
    body: BodyGeometry          # one entry per mocap row
    mocap: MocapTrials
    targets_m: np.ndarray       # (n, 15, 3) ground truth per video frame, NaN when absent
    absent: np.ndarray          # (n,) bool: the subject is out of the capture volume
    cameras: list[Camera]       # as a reader gets them from the written .cal files
    radius_m: float
    scene: Scene
    noise_rng: np.random.Generator

    @property
    def video_indices(self) -> np.ndarray:
        """Clip sample shown in each video frame."""
        return self.rows[0:2 * self.n_frames:2]


def _as_written(cam: Camera) -> Camera:
    """The camera as it reads back from its ``.cal`` file (``%f``: six decimals)."""
    cal = CalData.from_vector([float(f"{x:f}") for x in cam.to_cal().as_vector()])
    return Camera.from_cal(cal, cam.name, cam.width, cam.height)


def plan_sequence(clip: Clip, params: SynthParams, rng: np.random.Generator) -> SynthPlan:
    """Body, mocap, cameras and room of a sequence; ``rng`` drives everything random."""
    i0, n = frame_range(clip, params.start_s, params.seconds)
    if params.n_background < 1:
        raise SynthError(f"n_background must be >= 1, got {params.n_background}")
    rows = np.minimum(i0 + np.arange(2 * n + 2), clip.n_frames - 1)
    video = rows[0:2 * n:2]
    # centre the path horizontally in the capture area; the floor stays at z = 0
    hips = clip.joints15[video, 0]
    offset = np.zeros(3)
    offset[:2] = -0.5 * (hips[:, :2].min(axis=0) + hips[:, :2].max(axis=0))

    shape_rng, rig_rng, scene_rng, noise_rng = rng.spawn(4)
    shape = BodyShape.sample(shape_rng)
    pose = clip_pose(clip, rows, offset)
    body = build_body(pose, shape)
    rest = rest_pose(clip, STATIC_ROWS)
    mocap = synthesise_mocap(pose, body, rest, build_body(rest, shape), shape, params.subject)
    targets_m = mocap.targets_mm[0:2 * n:2] / 1000.0
    visible = np.concatenate([pose.positions_m[0:2 * n:2].reshape(-1, 3),
                              targets_m.reshape(-1, 3)])
    cameras, radius = fit_rig(params.rig, visible, rig_rng)
    cameras = [_as_written(c) for c in cameras]
    check_visibility(cameras, visible, params.rig.margin_px / 2)
    absent = absent_frames(n, params.absent_s)
    if absent.any():
        # frame F reads mocap rows 2F-1 and 2F (1-based): lost markers are zeros there
        dynamic = mocap.dynamic_mm.copy()
        lost = np.flatnonzero(absent)
        dynamic[2 * lost] = 0.0
        dynamic[2 * lost + 1] = 0.0
        mocap = dataclasses.replace(mocap, dynamic_mm=dynamic)
        targets_m = targets_m.copy()
        targets_m[absent] = np.nan
    return SynthPlan(
        params=params, clip=clip, n_frames=n, rows=rows, offset_m=offset, shape=shape,
        body=body, mocap=mocap, targets_m=targets_m, absent=absent, cameras=cameras,
        radius_m=radius, scene=Scene.sample(radius + ROOM_MARGIN_M, scene_rng),
        noise_rng=noise_rng,
    )


class _CameraImaging:
    """One camera's frames: clean (ray cast + Gaussian noise) or with realistic imaging.

    The clean path draws from ``rng`` exactly as before imaging existed (same bytes); the
    realistic one first spawns the camera's drift generator from it.
    """

    def __init__(self, view: CameraRays, plan: SynthPlan, rng: np.random.Generator) -> None:
        self.view, self.plan, self.rng = view, plan, rng
        self.background, self.depth = plan.scene.render(view)
        self.imaging = plan.params.imaging
        if self.imaging is not None:
            self.floor = Floor.of(view, self.depth)
            self.drift = Drift.sample(self.imaging, rng.spawn(1)[0])

    def frame(self, row: int | None, t_s: float) -> np.ndarray:
        """8-bit RGB of mocap row ``row`` (None: the empty room) at sequence time ``t_s``."""
        plan, im = self.plan, self.imaging
        if im is None:
            image = self.background if row is None else render_body(
                self.view, plan.body, plan.shape.palette, row, self.background, self.depth)[0]
            return add_sensor_noise(image, plan.params.noise_sigma, self.rng)
        image = self.background if row is None else render_realistic(
            self.view, self.floor, plan.body, plan.shape.palette, row, self.background,
            self.depth, im, MOCAP_RATE_HZ)
        return expose(image, self.drift.gains(t_s), im, self.rng)


def write_sequence(clip: Clip, root: str | Path, params: SynthParams,
                   rng: np.random.Generator, force: bool = False,
                   progress: Callable[[str], None] | None = None) -> SynthResult:
    """Render and write one synthetic sequence under ``root/<subject>``.

    ``rng`` drives everything random (body shape and clothes, camera jitter, room texture,
    sensor noise): the same generator state gives byte-identical files. An existing
    ``root/<subject>`` is an error unless ``force``, which replaces it once the new one is
    complete.
    """
    t_start = time.perf_counter()
    root = Path(root)
    final = root / params.subject
    if final.exists() and not force:
        raise SynthError(f"{final} already exists (remove it, choose another --out, or force)")
    plan = plan_sequence(clip, params, rng)
    n = plan.n_frames
    root.mkdir(parents=True, exist_ok=True)
    tmp = root / f".{params.subject}.partial-{os.getpid()}"
    if tmp.exists():
        shutil.rmtree(tmp)
    try:
        _write_files(tmp, params, plan.cameras, plan.mocap)
        digits = max(4, len(str(max(n, params.n_background))))
        cams = plan.cameras
        for cam, cam_rng in zip(cams, plan.noise_rng.spawn(len(cams)), strict=True):
            view = CameraRays.of(cam)
            camera = _CameraImaging(view, plan, cam_rng)
            bg_dir = tmp / "Background" / f"Background_1_({cam.name})"
            bg_dir.mkdir(parents=True)
            for b in range(params.n_background):
                # background frames are taken before the sequence (drift at negative times)
                _write_png(bg_dir / f"{params.image_prefix}{b + 1:0{digits}d}.png",
                           camera.frame(None, (b - params.n_background) / VIDEO_RATE_HZ),
                           params.png_compression)
            img_dir = tmp / "Image_Data" / _sequence_dirname(params, cam.name)
            img_dir.mkdir(parents=True)
            for f in range(n):
                _write_png(img_dir / f"{params.image_prefix}{f + 1:0{digits}d}.png",
                           camera.frame(None if plan.absent[f] else 2 * f, f / VIDEO_RATE_HZ),
                           params.png_compression)
            if progress is not None:
                progress(f"{cam.name}: {n} frames, {params.n_background} background frames")
        if final.exists():
            trash = root / f".{params.subject}.old-{os.getpid()}"
            final.rename(trash)
            tmp.rename(final)
            shutil.rmtree(trash)
        else:
            tmp.rename(final)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    result = SynthResult(
        root=root, subject_dir=final, cameras=plan.cameras, radius_m=plan.radius_m,
        offset_m=plan.offset_m, clip_indices=plan.video_indices, targets_m=plan.targets_m,
        n_frames=n, render_seconds=time.perf_counter() - t_start, absent=plan.absent,
    )
    _write_manifest(root, clip, params, result, plan.mocap.p11_mm)
    return result


def _write_files(base: Path, params: SynthParams, cameras: list[Camera],
                 mocap: MocapTrials) -> None:
    """Calibration, sync and mocap files.

    The cameras are already rounded as ``.cal`` keeps them (``_as_written``), so the images
    are rendered with exactly the cameras a reader gets from the files.
    """
    cal_dir = base / "Calibration_Data"
    sync_dir = base / "Sync_Data"
    mocap_dir = base / "Mocap_Data"
    for d in (cal_dir, sync_dir, mocap_dir):
        d.mkdir(parents=True)
    for cam in cameras:
        write_cal(cal_dir / f"{cam.name}.cal", cam.to_cal())
        write_ofs(sync_dir / f"{_sequence_dirname(params, cam.name)}.ofs",
                  OffsetFile(im_st=1.0, mc_st=1.0, mc_sc=2.0))
    stem = f"{params.action}_{params.trial}"
    write_mocap_mat(mocap_dir / f"{stem}.mat", mocap.dynamic_mm, mocap.labels, MOCAP_RATE_HZ)
    (mocap_dir / f"{stem}.c3d").touch()
    write_mocap_mat(mocap_dir / "Static.mat", mocap.static_mm, mocap.labels, MOCAP_RATE_HZ)
    (mocap_dir / "Static.c3d").touch()
    write_mp(mocap_dir / f"{params.subject}.mp", mocap.mp)


def _write_manifest(root: Path, clip: Clip, params: SynthParams, result: SynthResult,
                    p11_mm: float) -> None:
    info = {
        "generator": f"hppf_ros {__version__} hppf synth",
        "clip": clip.name,
        "params": params_record(params),
        "frames": result.n_frames,
        "cameras": [c.name for c in result.cameras],
        "camera_radius_m": result.radius_m,
        "offset_m": result.offset_m.tolist(),
        "first_clip_sample": int(result.clip_indices[0]),
        "torso_radius_p11_mm": p11_mm,
        "ground_truth": "15 joints = clip joints15 + offset, except the head: thorax origin + "
                        "316.103 mm toward the clip's Head_end (toolbox constant)",
    }
    if result.absent.any():
        info["absent_frames"] = [int(f) + 1 for f in np.flatnonzero(result.absent)]
    path = root / f"synth_{params.subject}_{params.action}_{params.trial}.json"
    path.write_text(json.dumps(info, indent=2) + "\n", encoding="utf-8")
