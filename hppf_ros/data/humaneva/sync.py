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

"""HumanEva synchronisation: ``.ofs`` files and the toolbox's common time line (humaneva.md 4).

Each camera's ``Sync_Data/<Action>_<Trial>_(<CAM>).ofs`` holds three numbers ``im_st``,
``mc_st``, ``mc_sc`` relating its image ordinals to mocap rows. The toolbox
(``@sync_stream/sync_stream.m``) folds all cameras into one time line: one mocap offset
``T0`` and scale ``S`` shared by every camera, and an integer start ordinal per camera.
Published HumanEva numbers were produced on that time line, so it is reproduced here
exactly - camera order, the 1e6 start of a disabled camera, the averaged scale, the
``T0 < 1`` branch and MATLAB's ``round`` (half away from zero, not numpy's half to even) -
rather than mapping each camera with its own file (which :meth:`SyncStream.exact_image_position`
offers for diagnostics: the rounding leaves up to half a video frame per camera).

Synchronised frame ids ``F`` are 1-based, like the frame ranges of humaneva.md 1.4.
Replay time stamps (humaneva.md 4.5): video frame ``F`` at ``(F - 1) / 60`` s, in integer
nanoseconds, and mocap position ``p(F)`` at the same instant.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import re
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from hppf_ros.data.humaneva.errors import HumanEvaError

_LOG = logging.getLogger(__name__)

#: Camera order of the toolbox (humaneva.md 1.3): it decides which camera anchors T0.
HE1_CAMERAS: tuple[str, ...] = ("C1", "C2", "C3", "BW1", "BW2", "BW3", "BW4")
HE2_CAMERAS: tuple[str, ...] = ("C1", "C2", "C3", "C4")
VIDEO_RATE_HZ = 60
#: ``start`` the toolbox gives a camera whose ``.ofs`` cannot be read.
DISABLED_START = 1_000_000.0
#: :meth:`SyncStream.image_indices` entry of a disabled camera.
NO_IMAGE = -1

# What MATLAB's fscanf('%f') accepts as a plain decimal number (no inf/nan, no "1_0").
_NUMBER = re.compile(r"[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?\Z")
_FIELDS = ("im_st", "mc_st", "mc_sc")


@dataclasses.dataclass(frozen=True)
class OffsetFile:
    """Content of one ``.ofs`` file; indices 1-based and possibly fractional.

    ``mocap_index = mc_st + (image_index - im_st) * mc_sc`` (``mc_sc`` mocap rows per image).
    """

    im_st: float
    mc_st: float
    mc_sc: float

    def mocap_index(self, image_index: np.ndarray | float) -> np.ndarray | float:
        """Mocap row (fractional) of an image ordinal of this camera."""
        return self.mc_st + (np.asarray(image_index, dtype=float) - self.im_st) * self.mc_sc

    def image_index(self, mocap_index: np.ndarray | float) -> np.ndarray | float:
        """Image ordinal (fractional) of a mocap row, by this camera's own file."""
        return self.im_st + (np.asarray(mocap_index, dtype=float) - self.mc_st) / self.mc_sc


def read_ofs(path: str | Path) -> OffsetFile:
    """Read an ``.ofs`` file: three whitespace-separated numbers ``im_st mc_st mc_sc``.

    Like the toolbox (``fscanf('%f')`` three times) anything after the third number is
    ignored, with a warning. Raises ``OSError`` (e.g. ``FileNotFoundError``) when the file
    cannot be opened and :class:`HumanEvaError` naming the file when its content is not
    three finite numbers with ``mc_sc > 0``.
    """
    path = Path(path)
    raw = path.read_bytes()
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError as exc:
        raise HumanEvaError(
            f"{path}: not an .ofs text file (non-ASCII byte at offset {exc.start})"
        ) from None
    tokens = text.split()
    if len(tokens) < 3:
        raise HumanEvaError(
            f"{path}: truncated .ofs file: expected 3 numbers (im_st, mc_st, mc_sc), "
            f"found {len(tokens)}"
        )
    values = []
    for name, token in zip(_FIELDS, tokens[:3], strict=True):
        if not _NUMBER.match(token):
            raise HumanEvaError(f"{path}: {name} must be a decimal number, got {token!r}")
        values.append(float(token))
    if len(tokens) > 3:
        _LOG.warning("%s: ignoring %d values after im_st, mc_st, mc_sc (as the toolbox does)",
                     path, len(tokens) - 3)
    ofs = OffsetFile(*values)
    _check_offsets(ofs, path)
    return ofs


def write_ofs(path: str | Path, ofs: OffsetFile) -> None:
    r"""Write ``ofs`` in the official format (``WriteStreamOffset.m``: ``"%f \n"`` per value)."""
    path = Path(path)
    _check_offsets(ofs, path)
    text = "".join(f"{getattr(ofs, name):f} \n" for name in _FIELDS)
    path.write_text(text, encoding="ascii", newline="\n")


def _check_offsets(ofs: OffsetFile, path: Path) -> None:
    for name in _FIELDS:
        if not math.isfinite(getattr(ofs, name)):
            raise HumanEvaError(f"{path}: {name} must be finite, got {getattr(ofs, name)}")
    if ofs.mc_sc <= 0:
        raise HumanEvaError(
            f"{path}: mc_sc (mocap rows per image) must be > 0, got {ofs.mc_sc}"
        )


def matlab_round(x: np.ndarray | float) -> np.ndarray | float:
    """MATLAB ``round``: to the nearest integer, halves away from zero (2.5 -> 3, -2.5 -> -3).

    Computed from the exact fractional part, so 0.49999999999999994 rounds to 0 (adding 0.5
    and flooring would give 1). Returns floats, like MATLAB; a scalar in gives a float out.
    """
    a = np.asarray(x, dtype=float)
    whole = np.trunc(a)
    frac = a - whole  # exact in binary floating point
    out = whole + np.where(np.abs(frac) >= 0.5, np.sign(a), 0.0)
    return float(out) if out.ndim == 0 else out


def video_stamp_ns(frames: np.ndarray | int, rate_hz: int = VIDEO_RATE_HZ) -> np.ndarray | int:
    """Replay stamp of synchronised frame ``F``: ``(F - 1) / rate_hz`` s in integer ns.

    Exact integer arithmetic, rounded to the nearest nanosecond (60 Hz: 16666667 ns steps
    alternate so that frame 61 is at exactly 1 s).
    """
    f = _frame_ids(frames)
    if not isinstance(rate_hz, int | np.integer) or rate_hz <= 0:
        raise ValueError(f"rate_hz must be a positive integer, got {rate_hz!r}")
    ns = (2 * (f - 1) * 1_000_000_000 + rate_hz) // (2 * rate_hz)
    return int(ns) if ns.ndim == 0 else ns


def _frame_ids(frames: np.ndarray | int) -> np.ndarray:
    f = np.asarray(frames)
    if f.dtype.kind not in "iu":
        if f.dtype.kind != "f" or not np.all(np.isfinite(f)) or np.any(f != np.round(f)):
            raise ValueError(f"synchronised frame ids must be integers, got {frames!r}")
    f = f.astype(np.int64)
    if np.any(f < 1):
        raise ValueError(f"synchronised frame ids are 1-based, got {frames!r}")
    return f


@dataclasses.dataclass(frozen=True)
class SyncStream:
    """The toolbox's common time line of one sequence.

    ``t0`` / ``scale``: mocap position of frame 1 and mocap rows per frame (``T0``, ``S``);
    ``start``: per camera, the 1-based image ordinal shown at frame 1 (toolbox value, also for
    disabled cameras, where it is meaningless); ``disabled``: camera -> reason.
    """

    cameras: tuple[str, ...]
    offsets: tuple[OffsetFile | None, ...]
    enabled: tuple[bool, ...]
    start: tuple[int, ...]
    t0: float
    scale: float
    disabled: Mapping[str, str] = dataclasses.field(default_factory=dict)

    def mocap_position(self, frames: np.ndarray | int) -> np.ndarray | float:
        """``p(F) = T0 + (F - 1) S``: the (fractional) mocap row shown at frame ``F``."""
        f = _frame_ids(frames)
        p = self.t0 + (f - 1) * self.scale
        return float(p) if p.ndim == 0 else p

    def image_index(self, frames: np.ndarray | int, camera: str) -> np.ndarray | int:
        """``k(F) = start + F - 1``: 1-based image ordinal of ``camera`` at frame ``F``."""
        i = self._camera(camera)
        if not self.enabled[i]:
            raise HumanEvaError(f"camera {camera} is disabled: {self.disabled.get(camera, '')}")
        k = self.start[i] + _frame_ids(frames) - 1
        return int(k) if k.ndim == 0 else k

    def image_indices(self, frames: np.ndarray | int) -> np.ndarray:
        """``(..., n_cameras)`` image ordinals, :data:`NO_IMAGE` for disabled cameras."""
        f = _frame_ids(frames)[..., None]
        k = np.asarray(self.start, dtype=np.int64) + f - 1
        return np.where(np.asarray(self.enabled), k, NO_IMAGE)

    def exact_image_position(self, frames: np.ndarray | int, camera: str) -> np.ndarray | float:
        """Fractional image ordinal of ``camera`` at ``p(F)`` by its own ``.ofs`` (diagnostics).

        ``image_index - exact_image_position`` is the misalignment the toolbox's rounding of
        the start ordinals leaves (at most half a frame when all scales are equal).
        """
        i = self._camera(camera)
        ofs = self.offsets[i]
        if ofs is None:
            raise HumanEvaError(f"camera {camera} is disabled: {self.disabled.get(camera, '')}")
        x = ofs.image_index(self.mocap_position(frames))
        return float(x) if np.ndim(x) == 0 else x

    def n_frames_from_mocap(self, n_rows: int) -> int:
        """Synchronised frames a mocap trial of ``n_rows`` rows covers (``n_frames.m``)."""
        return math.floor((n_rows - self.t0) / self.scale)

    def mocap_stamp_ns(self, position: np.ndarray | float) -> np.ndarray | int:
        """Replay stamp of a (fractional) mocap row on the common time line, integer ns.

        ``p(F)`` gets the stamp of video frame ``F``: ``(p - T0) / S`` frames of 1/60 s.
        """
        frames = (np.asarray(position, dtype=float) - self.t0) / self.scale
        ns = np.asarray(matlab_round(frames * (1e9 / VIDEO_RATE_HZ))).astype(np.int64)
        return int(ns) if ns.ndim == 0 else ns

    def _camera(self, camera: str) -> int:
        try:
            return self.cameras.index(camera)
        except ValueError:
            raise HumanEvaError(
                f"unknown camera {camera!r}; this sequence has {', '.join(self.cameras)}"
            ) from None


def sync_stream(
    offsets: Mapping[str, OffsetFile | None],
    disabled: Mapping[str, str] | None = None,
) -> SyncStream:
    """The common time line of ``sync_stream.m`` from per-camera offsets, in camera order.

    ``offsets`` maps camera name -> :class:`OffsetFile`, or ``None`` for a camera whose file
    is missing (disabled: start 1e6, not counted in the average). Its order is the toolbox's
    camera order (:data:`HE1_CAMERAS`, :data:`HE2_CAMERAS`) and matters: the first enabled
    camera anchors ``T0``. ``disabled`` optionally gives the reason per disabled camera.
    """
    cameras = tuple(offsets)
    if not cameras:
        raise ValueError("sync_stream needs at least one camera")
    values = tuple(offsets.values())
    start: list[float] = []
    enabled: list[bool] = []
    t0 = scale = 0.0
    # Python floats in the toolbox's order of operations, so the doubles match MATLAB's.
    for i, ofs in enumerate(values):
        if ofs is None:
            start.append(DISABLED_START)
            enabled.append(False)
            continue
        if i == 0 or not any(enabled):
            t0 = ofs.mc_st
            scale = ofs.mc_sc
            start.append(ofs.im_st)
        else:
            start.append(ofs.im_st + (t0 - ofs.mc_st) / ofs.mc_sc)
            scale = scale + ofs.mc_sc
        enabled.append(True)
    if any(enabled):
        scale = scale / sum(enabled)
        m = min(start)
        t0 = t0 - scale * (m - 1)
        start = [s - m + 1 for s in start]
        if t0 < 1:
            start = [s - (t0 - 1) / scale for s in start]
            t0 = t0 - t0 + 1
        rounded = [int(matlab_round(s)) for s in start]
    else:
        scale, t0 = 1.0, 1.0
        rounded = [1] * len(cameras)
    reasons = {c: (disabled or {}).get(c, "no offset file")
               for c, on in zip(cameras, enabled, strict=True) if not on}
    return SyncStream(cameras, values, tuple(enabled), tuple(rounded), t0, scale, reasons)


def load_sync_stream(paths: Mapping[str, str | Path], *, strict: bool = True) -> SyncStream:
    """Read each camera's ``.ofs`` (camera order = mapping order) and build the time line.

    A file that is missing or cannot be opened disables its camera, as the toolbox does
    (it catches the error and warns "Offset file is missing"); the reason is kept in
    ``SyncStream.disabled`` and logged. A file that exists but is malformed (truncated,
    not numbers) raises :class:`HumanEvaError` unless ``strict=False``, which reproduces the
    toolbox's catch-all and disables that camera too: silently losing a camera because its
    file is corrupt would hide a data problem, so that is opt-in.
    """
    offsets: dict[str, OffsetFile | None] = {}
    reasons: dict[str, str] = {}
    for camera, path in paths.items():
        try:
            offsets[camera] = read_ofs(path)
        except OSError as exc:
            reasons[camera] = f"{path}: {exc.strerror or exc}"
        except HumanEvaError as exc:
            if strict:
                raise
            reasons[camera] = str(exc)
        if camera in reasons:
            offsets[camera] = None
            _LOG.warning("camera %s disabled: %s", camera, reasons[camera])
    return sync_stream(offsets, reasons)
