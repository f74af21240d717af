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

"""Image streams of one camera: an AVI file (HE-I) or a directory of frames (HE-II).

Frames are addressed by the toolbox's 1-based image ordinal ``k`` (humaneva.md 4.3).
A directory is read the way ``@image_stream`` does: the first of ``*.bmp``, ``*.png``,
``*.tif``, ``*.tiff`` that has files (case-insensitive here, then ``*.jpg``/``*.jpeg`` as
a last resort), each name parsed as ``<prefix><digits>.<ext>``; ordinal ``k`` is the file
whose counter is ``c0 + k - 1`` with ``c0`` the smallest counter. Real HE-II file names
are unknown, so any prefix (also none) and any zero padding is accepted.

Pixels come back as ``(H, W, 3)`` uint8 RGB (greyscale sources are expanded); a file that
cannot be decoded raises :class:`FrameReadError` naming it, which callers may skip.
"""

from __future__ import annotations

import logging
import re
import threading
from collections.abc import Sequence
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np

from hppf_ros.data.humaneva.errors import FrameReadError, HumanEvaError

_LOG = logging.getLogger(__name__)

#: Extensions tried in order; the toolbox's four first, JPEG only as a fallback.
IMAGE_EXTENSIONS: tuple[str, ...] = ("bmp", "png", "tif", "tiff", "jpg", "jpeg")
_NAME = re.compile(r"^(?P<prefix>.*?)(?P<digits>\d+)\.(?P<ext>[^.]+)$")


class ImageSource(Protocol):
    """What the sequence needs from one camera's frames."""

    path: Path

    def ordinals(self) -> Sequence[int]:
        """The 1-based image ordinals that exist, ascending."""
        ...

    def has(self, k: int) -> bool:
        """Whether ordinal ``k`` exists."""
        ...

    def where(self, k: int) -> str:
        """Human-readable location of ordinal ``k`` (for messages)."""
        ...

    def read(self, k: int) -> np.ndarray:
        """Frame ``k`` as ``(H, W, 3)`` uint8 RGB."""
        ...


def _to_rgb(img: np.ndarray) -> np.ndarray:
    if img.ndim == 2:
        return np.repeat(img[:, :, None], 3, axis=2)
    if img.shape[2] == 4:
        img = img[:, :, :3]
    elif img.shape[2] == 1:
        return np.repeat(img, 3, axis=2)
    return np.ascontiguousarray(img[:, :, ::-1])


class ImageDirectory:
    """A directory of numbered image files (``<prefix><counter>.<ext>``)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_dir():
            raise HumanEvaError(f"{self.path}: image directory not found")
        entries = [p for p in self.path.iterdir() if p.is_file()]
        chosen: list[Path] = []
        for ext in IMAGE_EXTENSIONS:
            chosen = [p for p in entries if p.suffix.lower() == "." + ext]
            if chosen:
                break
        if not chosen:
            raise HumanEvaError(
                f"{self.path}: no image files (expected <prefix><number>.<ext> with ext one of "
                f"{', '.join(IMAGE_EXTENSIONS)})"
            )
        groups: dict[tuple[str, str], dict[int, Path]] = {}
        unnumbered: list[str] = []
        for p in sorted(chosen):
            m = _NAME.match(p.name)
            if m is None:
                unnumbered.append(p.name)
                continue
            key = (m.group("prefix"), m.group("ext").lower())
            counter = int(m.group("digits"))
            group = groups.setdefault(key, {})
            if counter in group:
                raise HumanEvaError(
                    f"{self.path}: files {group[counter].name} and {p.name} both have frame "
                    f"number {counter}"
                )
            group[counter] = p
        if not groups:
            raise HumanEvaError(
                f"{self.path}: no numbered image files (expected <prefix><number>.<ext>, "
                f"found e.g. {unnumbered[:3]})"
            )
        if unnumbered:
            _LOG.warning("%s: ignoring %d files without a frame number (e.g. %s)",
                         self.path, len(unnumbered), unnumbered[0])
        # The toolbox's stream starts at the file with the smallest counter.
        key = min(groups, key=lambda g: min(groups[g]))
        if len(groups) > 1:
            others = [f"{p}*.{e}" for p, e in groups if (p, e) != key]
            _LOG.warning("%s: using files %s*.%s; ignoring other name patterns %s",
                         self.path, key[0], key[1], others)
        self.prefix, self.extension = key
        self._files = groups[key]
        self.first_counter = min(self._files)
        self._ordinals = sorted(c - self.first_counter + 1 for c in self._files)

    def ordinals(self) -> Sequence[int]:
        """Existing 1-based ordinals (gaps in the numbering stay gaps)."""
        return self._ordinals

    def has(self, k: int) -> bool:
        """Whether ordinal ``k`` has a file."""
        return (self.first_counter + k - 1) in self._files

    def file(self, k: int) -> Path:
        """The file of ordinal ``k``."""
        try:
            return self._files[self.first_counter + k - 1]
        except KeyError:
            raise HumanEvaError(
                f"{self.path}: no image for ordinal {k} (expected a file numbered "
                f"{self.first_counter + k - 1}, like {self._files[self.first_counter].name})"
            ) from None

    def where(self, k: int) -> str:
        """The file name of ordinal ``k``."""
        return str(self.file(k))

    def read(self, k: int) -> np.ndarray:
        """Decode ordinal ``k``; :class:`FrameReadError` names the file if it cannot."""
        path = self.file(k)
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise FrameReadError(path, k, "not a decodable image file")
        return _to_rgb(img)


class VideoFile:
    """An AVI (or any OpenCV-readable video); ordinal ``k`` is video frame ``k`` (1-based)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        if not self.path.is_file():
            raise HumanEvaError(f"{self.path}: video file not found")
        self._lock = threading.Lock()
        self._cap = cv2.VideoCapture(str(self.path))
        if not self._cap.isOpened():
            raise HumanEvaError(
                f"{self.path}: OpenCV cannot open this video (HumanEva-I AVIs are XVID; "
                f"OpenCV needs its FFmpeg backend)"
            )
        self.n_frames = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT))
        if self.n_frames <= 0:
            self.n_frames = self._count_frames()
        self._next = 1  # ordinal the capture will decode next

    def _count_frames(self) -> int:
        n = 0
        while self._cap.grab():
            n += 1
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
        return n

    def ordinals(self) -> Sequence[int]:
        """1 .. number of frames in the container."""
        return range(1, self.n_frames + 1)

    def has(self, k: int) -> bool:
        """Whether frame ``k`` is inside the video."""
        return 1 <= k <= self.n_frames

    def where(self, k: int) -> str:
        """``<file> frame k``."""
        return f"{self.path} frame {k}"

    def read(self, k: int) -> np.ndarray:
        """Decode frame ``k`` (sequential reads avoid seeking)."""
        if not self.has(k):
            raise HumanEvaError(f"{self.path}: no frame {k} (video has {self.n_frames})")
        with self._lock:
            if k != self._next:
                self._cap.set(cv2.CAP_PROP_POS_FRAMES, k - 1)
            ok, img = self._cap.read()
            self._next = k + 1 if ok else -1
        if not ok or img is None:
            raise FrameReadError(self.path, k, "the decoder returned no frame")
        return _to_rgb(img)

    def close(self) -> None:
        """Release the decoder."""
        self._cap.release()


def open_images(path: str | Path) -> ImageDirectory | VideoFile:
    """A directory of frames or a video file, whichever ``path`` is."""
    path = Path(path)
    if path.is_dir():
        return ImageDirectory(path)
    if path.is_file():
        return VideoFile(path)
    raise HumanEvaError(f"{path}: no image directory or video file here")
