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

"""One HumanEva sequence as synchronised frame sets: the reader's main API.

``HumanEvaSequence(root, "S2", "Combo", 1)`` finds the files (:mod:`.layout`), builds the
toolbox's common time line from *all* the data set's ``.ofs`` files (so offsets match
published numbers even when only some cameras are selected), opens each selected
camera's images and calibration, and, when the trial's mocap ``.mat`` exists, the
ground-truth converter (static trial + ``.mp`` -> limb parameters, 3.5-3.9).

A synchronised frame id ``F`` is listed in :attr:`frame_ids` when every selected camera
has its image for it; ground-truth validity is separate (``ground_truth(F)[1]``), so
frames whose mocap is lost or past the end of the trial are still listed.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros.camera import CalibrationError, Camera
from hppf_ros.data.humaneva.background import (
    BackgroundFrames,
    BackgroundStats,
    compute_stats,
    load_stats,
    open_background,
)
from hppf_ros.data.humaneva.body_pose import BodyPoseConverter, limb_parameters
from hppf_ros.data.humaneva.errors import FrameReadError, HumanEvaError
from hppf_ros.data.humaneva.images import ImageDirectory, VideoFile, open_images
from hppf_ros.data.humaneva.layout import SequenceLayout, discover
from hppf_ros.data.humaneva.mocap import describe_matches, load_mocap
from hppf_ros.data.humaneva.mp import read_mp
from hppf_ros.data.humaneva.sync import SyncStream, load_sync_stream, video_stamp_ns
from hppf_ros.frame import CameraView, FrameSet
from hppf_ros.joints import N_BODY_POSE, body_pose_to_joints

_LOG = logging.getLogger(__name__)

#: How many leading files may be unreadable before the image size is declared unknown.
_SIZE_PROBES = 5


class HumanEvaSequence:
    """Images, calibration and ground truth of one sequence, by synchronised frame id.

    ``cameras`` selects and orders nothing: the selection is kept in data set order
    (HE-I ``C1 C2 C3 BW1..BW4``, HE-II ``C1..C4``); names are case-insensitive.
    ``slerp_mode`` is ``"toolbox"`` (reproduces published ground truth) or
    ``"shortest"`` (humaneva.md 3.7).
    """

    def __init__(
        self,
        root: str | Path,
        subject: str,
        action: str,
        trial: str | int,
        cameras: Sequence[str] | None = None,
        slerp_mode: str = "toolbox",
    ):
        self.layout: SequenceLayout = discover(root, subject, action, trial)
        lay = self.layout
        self.subject, self.action, self.trial = lay.subject, lay.action, lay.trial
        self.dataset: str = lay.dataset
        self.slerp_mode = slerp_mode
        self.camera_names: list[str] = self._select(cameras)
        self.sync: SyncStream = load_sync_stream(
            {c: lay.offsets[c] or lay.expected[f"ofs:{c}"] for c in lay.cameras}
        )
        for cam in self.camera_names:
            if not self.sync.enabled[self.sync.cameras.index(cam)]:
                raise HumanEvaError(
                    f"{lay.expected[f'ofs:{cam}']}: camera {cam} has no usable offset file "
                    f"({self.sync.disabled.get(cam, '')}); expected 3 numbers im_st mc_st mc_sc"
                )
        self._sources: dict[str, ImageDirectory | VideoFile] = {}
        for cam in self.camera_names:
            path = lay.images[cam]
            if path is None:
                raise HumanEvaError(
                    f"{lay.expected[f'images:{cam}']}: image data of camera {cam} not found "
                    f"(expected a directory of frames or {lay.stem}_({cam}).avi)"
                )
            self._sources[cam] = open_images(path)
        self.cameras: dict[str, Camera] = {cam: self._camera(cam) for cam in self.camera_names}
        self.frame_ids: list[int] = self._frame_ids()
        self._gt_cache: dict[int, tuple[np.ndarray, bool]] = {}
        self._converter: BodyPoseConverter | None = None
        self._mocap_note = ""
        self._load_mocap()
        #: ``(F, message)`` of frame sets skipped by :meth:`iter_frame_sets`.
        self.skipped: list[tuple[int, str]] = []

    # ------------------------------------------------------------------ construction

    def _select(self, cameras: Sequence[str] | None) -> list[str]:
        all_cams = list(self.layout.cameras)
        if cameras is None:
            usable = [c for c in all_cams if self.layout.images[c] is not None
                      and self.layout.offsets[c] is not None]
            if usable and len(usable) < len(all_cams):
                _LOG.warning("%s %s: using cameras %s; %s lack image data or an .ofs file",
                             self.layout.subject_dir, self.layout.stem, usable,
                             sorted(set(all_cams) - set(usable)))
            return usable or all_cams
        wanted = {str(c).upper() for c in cameras}
        unknown = sorted(wanted - set(all_cams))
        if unknown:
            raise HumanEvaError(
                f"{self.layout.subject_dir}: cameras {unknown} are not {self.dataset} cameras "
                f"({', '.join(all_cams)})"
            )
        return [c for c in all_cams if c in wanted]

    def _camera(self, cam: str) -> Camera:
        cal = self.layout.calibration[cam]
        if cal is None:
            raise HumanEvaError(
                f"{self.layout.expected[f'cal:{cam}']}: calibration file of camera {cam} not "
                f"found (expected 22 numbers: fc, cc, alpha_c, kc, R, T)"
            )
        height, width = self._image_size(cam)
        try:
            return Camera.from_cal(cal, cam, width, height)
        except CalibrationError as exc:
            raise HumanEvaError(str(exc)) from exc

    def _image_size(self, cam: str) -> tuple[int, int]:
        source = self._sources[cam]
        errors = []
        for k in list(source.ordinals())[:_SIZE_PROBES]:
            try:
                return source.read(k).shape[:2]
            except FrameReadError as exc:
                errors.append(str(exc))
        raise HumanEvaError(
            f"{source.path}: cannot read any of the first images of camera {cam} to learn the "
            f"image size: {'; '.join(errors) or 'no frames'}"
        )

    def _frame_ids(self) -> list[int]:
        common: set[int] | None = None
        for cam in self.camera_names:
            start = self.sync.start[self.sync.cameras.index(cam)]
            ids = {k - start + 1 for k in self._sources[cam].ordinals() if k >= start}
            common = ids if common is None else common & ids
        return sorted(common or ())

    def _load_mocap(self) -> None:
        lay = self.layout
        if lay.mocap is None:
            if lay.mocap_c3d is not None:
                self._mocap_note = (f"{lay.mocap_c3d} exists but its .mat cache does not; .c3d "
                                    f"is not read (convert it with the HumanEva toolbox)")
                _LOG.warning("%s", self._mocap_note)
            else:
                self._mocap_note = f"no mocap ({lay.expected['mocap']} not found)"
            return
        for key, path in (("static", lay.static), ("mp", lay.mp)):
            if path is None:
                raise HumanEvaError(
                    f"{lay.expected[key]}: needed for the ground truth of {lay.mocap} "
                    f"(limb parameters come from the static trial and the subject .mp file)"
                )
        trial = load_mocap(lay.mocap)
        params = limb_parameters(load_mocap(lay.static), read_mp(lay.mp), lay.mp)
        self._converter = BodyPoseConverter(trial, params, self.slerp_mode)

    # ------------------------------------------------------------------ access

    @property
    def has_mocap(self) -> bool:
        """Whether this trial has mocap ground truth."""
        return self._converter is not None

    def mocap_position(self, frame: int) -> float:
        """``p(F)``: the (fractional, 1-based) mocap row of synchronised frame ``F``."""
        return float(self.sync.mocap_position(frame))

    def ground_truth(self, frame: int) -> tuple[np.ndarray, bool]:
        """The 20 ``body_pose`` points ``(20, 3)`` in mm and whether they are valid.

        Without mocap, or where the toolbox cannot convert the frame, points are NaN.
        """
        frame = int(frame)
        if frame not in self._gt_cache:
            if self._converter is None:
                self._gt_cache[frame] = (np.full((N_BODY_POSE, 3), np.nan), False)
            else:
                self._gt_cache[frame] = self._converter.convert(self.mocap_position(frame))
        pts, valid = self._gt_cache[frame]
        return pts.copy(), valid

    def joints15(self, frame: int) -> np.ndarray | None:
        """The 15 HumanEva joints ``(15, 3)`` in metres, or None if the ground truth is invalid."""
        pts, valid = self.ground_truth(frame)
        return body_pose_to_joints(pts) / 1000.0 if valid else None

    def image_file(self, camera_name: str, frame: int) -> str:
        """Where the image of ``camera_name`` at frame ``F`` is (file, or video and frame)."""
        cam = self._cam(camera_name)
        k = int(self.sync.image_index(frame, cam))
        source = self._sources[cam]
        if not source.has(k):
            raise HumanEvaError(
                f"{source.path}: camera {cam} has no image ordinal {k} for frame {frame} "
                f"(frames with images for all cameras: {self._range_text()})"
            )
        return source.where(k)

    def image(self, camera_name: str, frame: int) -> np.ndarray:
        """The ``(H, W, 3)`` uint8 RGB image of a camera at frame ``F``.

        Raises :class:`FrameReadError` (naming the file) if it cannot be decoded.
        """
        cam = self._cam(camera_name)
        where = self.image_file(cam, frame)
        k = int(self.sync.image_index(frame, cam))
        img = self._sources[cam].read(k)
        c = self.cameras[cam]
        if img.shape[:2] != (c.height, c.width):
            raise HumanEvaError(
                f"{where}: image is {img.shape[1]}x{img.shape[0]}, expected {c.width}x{c.height} "
                f"like the camera's first image"
            )
        return img

    def frame_set(self, frame: int) -> FrameSet:
        """All selected views at frame ``F``, stamped ``(F - 1) / 60`` s, with 15-joint GT."""
        views = [CameraView(cam, self.cameras[cam], self.image(cam, frame))
                 for cam in self.camera_names]
        return FrameSet(stamp_ns=int(video_stamp_ns(frame)), views=views, frame=int(frame),
                        ground_truth=self.joints15(frame))

    def iter_frame_sets(self, skip_unreadable: bool = False) -> Iterator[FrameSet]:
        """Frame sets in frame order; unreadable frames raise, or are skipped and recorded."""
        for frame in self.frame_ids:
            try:
                yield self.frame_set(frame)
            except FrameReadError as exc:
                if not skip_unreadable:
                    raise
                _LOG.warning("skipping frame %d: %s", frame, exc)
                self.skipped.append((frame, str(exc)))

    def __iter__(self) -> Iterator[FrameSet]:
        return self.iter_frame_sets()

    def __len__(self) -> int:
        return len(self.frame_ids)

    def background(self, camera_name: str) -> BackgroundFrames:
        """All background frames of a camera (every recording, in order), read lazily."""
        cam = self._cam(camera_name, selected=False)
        paths = self.layout.background_sets(cam)
        if not paths:
            raise HumanEvaError(
                f"{self.layout.subject_dir}: no Background_<n>_({cam}) recordings (looked in "
                f"{self.layout.subject_dir / 'Background'} and {self.layout.root / 'Background'})"
            )
        return open_background(paths)

    def background_stats(self, camera_name: str) -> BackgroundStats:
        """Per-recording mean/variance: the ``Background_(<CAM>).mat`` file, else computed."""
        cam = self._cam(camera_name, selected=False)
        path = self.layout.background_stats_file(cam)
        if path is not None:
            return load_stats(path)
        return compute_stats(self.background(cam))

    def describe(self) -> dict[str, Any]:
        """Plain-data summary for a bag's metadata (converts every frame's ground truth)."""
        lay = self.layout
        out: dict[str, Any] = {
            "subject": lay.subject, "action": lay.action, "trial": lay.trial,
            "dataset": lay.dataset, "dataset_reason": lay.dataset_reason, "root": str(lay.root),
            "cameras": list(self.camera_names),
            "image_size": {c: [self.cameras[c].width, self.cameras[c].height]
                           for c in self.camera_names},
            "images": {c: str(self._sources[c].path) for c in self.camera_names},
            "frame_range": [self.frame_ids[0], self.frame_ids[-1]] if self.frame_ids else [],
            "n_frames": len(self.frame_ids),
            "sync": {
                "t0": self.sync.t0, "scale": self.sync.scale,
                "start": dict(zip(self.sync.cameras, self.sync.start, strict=True)),
                "offsets": {c: None if o is None else [o.im_st, o.mc_st, o.mc_sc]
                            for c, o in zip(self.sync.cameras, self.sync.offsets, strict=True)},
                "disabled": dict(self.sync.disabled),
            },
            "has_mocap": self.has_mocap,
            "slerp_mode": self.slerp_mode,
        }
        conv = self._converter
        if conv is None:
            out["mocap_note"] = self._mocap_note
            return out
        valid = [f for f in self.frame_ids if self.ground_truth(f)[1]]
        out.update({
            "mocap_file": str(conv.trial.path), "mocap_rows": conv.trial.n_rows,
            "mocap_rate_hz": conv.trial.rate_hz,
            "static_file": str(lay.static), "mp_file": str(lay.mp),
            "labels": describe_matches(list(conv.layout.matches.values())),
            "label_order_problems": list(conv.layout.order_problems),
            "n_valid_ground_truth": len(valid),
            "slerp_mode_disagreements": len(conv.slerp_disagreements),
            "limb_params": conv.params.tolist(),
        })
        return out

    # ------------------------------------------------------------------ helpers

    def _cam(self, name: str, selected: bool = True) -> str:
        cam = str(name).upper()
        pool = self.camera_names if selected else list(self.layout.cameras)
        if cam not in pool:
            raise HumanEvaError(
                f"{self.layout.subject_dir}: no camera {name!r} in this sequence "
                f"(has {', '.join(pool)})"
            )
        return cam

    def _range_text(self) -> str:
        if not self.frame_ids:
            return "none"
        return f"{self.frame_ids[0]}..{self.frame_ids[-1]} ({len(self.frame_ids)} frames)"
