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

"""Where the files of one HumanEva sequence are (humaneva.md 1.3).

The tree is the same for both data sets; the toolbox tells HE-I from HE-II by counting
``Sync_Data/<Action>_<Trial>_(*).ofs`` (7 -> HE-I, 4 -> HE-II). When a download lacks some
of those files the camera names (``BW*`` only exist in HE-I, ``C4`` only in HE-II) or
the image kind (AVI -> HE-I) decide, and the reason is recorded. Names are matched
case-insensitively, because at least one third-party tool spells ``Calibration_DATA``.
Nothing is opened here; missing optional files are ``None`` and the reader decides.
"""

from __future__ import annotations

import dataclasses
import re
from pathlib import Path

from hppf_ros.data.humaneva.errors import HumanEvaError
from hppf_ros.data.humaneva.sync import HE1_CAMERAS, HE2_CAMERAS

HE1 = "HE-I"
HE2 = "HE-II"


def find_child(parent: Path, name: str) -> Path | None:
    """``parent/name`` matched case-insensitively (an exact match wins), or None."""
    exact = parent / name
    if exact.exists():
        return exact
    if not parent.is_dir():
        return None
    low = name.lower()
    for child in sorted(parent.iterdir()):
        if child.name.lower() == low:
            return child
    return None


def _find_dir(parent: Path | None, name: str) -> Path | None:
    if parent is None:
        return None
    p = find_child(parent, name)
    return p if p is not None and p.is_dir() else None


@dataclasses.dataclass(frozen=True)
class SequenceLayout:
    """Paths of one sequence; ``None`` where a file does not exist.

    ``cameras`` is every camera of the data set in toolbox order; the per-camera dicts
    are keyed by those names. ``expected`` gives the path a missing file would have had
    (for error messages). ``dataset_reason`` says how the data set was recognised.
    """

    root: Path
    subject: str
    action: str
    trial: str
    subject_dir: Path
    dataset: str
    dataset_reason: str
    cameras: tuple[str, ...]
    calibration: dict[str, Path | None]
    offsets: dict[str, Path | None]
    images: dict[str, Path | None]
    mocap: Path | None
    mocap_c3d: Path | None
    static: Path | None
    mp: Path | None
    expected: dict[str, Path]

    @property
    def stem(self) -> str:
        """``<Action>_<Trial>``, the stem of the sequence's files."""
        return f"{self.action}_{self.trial}"

    def _background_dirs(self) -> list[Path]:
        # HE-I keeps backgrounds at the data set root, HE-II per subject; accept either.
        dirs = [_find_dir(self.subject_dir, "Background"), _find_dir(self.root, "Background")]
        if self.dataset == HE1:
            dirs.reverse()
        return [d for d in dirs if d is not None]

    def background_sets(self, camera: str) -> list[Path]:
        """``Background_<n>_(<CAM>)`` videos or directories, ordered by ``n``."""
        pattern = re.compile(rf"^background_(\d+)_\({re.escape(camera.lower())}\)(\.avi)?$")
        for d in self._background_dirs():
            found = []
            for child in d.iterdir():
                m = pattern.match(child.name.lower())
                if m and (child.is_dir() or m.group(2)):
                    found.append((int(m.group(1)), child))
            if found:
                return [p for _, p in sorted(found)]
        return []

    def background_stats_file(self, camera: str) -> Path | None:
        """Precomputed ``Background_(<CAM>).mat`` statistics, if present."""
        for d in self._background_dirs():
            p = find_child(d, f"Background_({camera}).mat")
            if p is not None and p.is_file():
                return p
        return None


def _ofs_cameras(sync_dir: Path | None, stem: str) -> dict[str, Path]:
    if sync_dir is None:
        return {}
    pattern = re.compile(rf"^{re.escape(stem.lower())}_\(([a-z0-9]+)\)\.ofs$")
    out = {}
    for child in sorted(sync_dir.iterdir()):
        m = pattern.match(child.name.lower())
        if m and child.is_file():
            out[m.group(1).upper()] = child
    return out


def _decide_dataset(ofs: dict[str, Path], image_dir: Path | None, stem: str,
                    where: Path) -> tuple[str, str]:
    if len(ofs) == len(HE1_CAMERAS):
        return HE1, f"{len(ofs)} .ofs files"
    if len(ofs) == len(HE2_CAMERAS):
        return HE2, f"{len(ofs)} .ofs files"
    names = set(ofs)
    if names & {"BW1", "BW2", "BW3", "BW4"}:
        return HE1, f".ofs files for {sorted(names)} (BW cameras exist only in HE-I)"
    if "C4" in names:
        return HE2, f".ofs files for {sorted(names)} (C4 exists only in HE-II)"
    if image_dir is not None:
        for child in image_dir.iterdir():
            low = child.name.lower()
            if low.startswith(stem.lower() + "_(") and low.endswith(".avi"):
                return HE1, "AVI image data"
            if low.startswith(stem.lower() + "_(") and child.is_dir():
                return HE2, "image directories"
    raise HumanEvaError(
        f"{where}: cannot tell HumanEva-I from HumanEva-II for {stem}: expected 7 (HE-I) or "
        f"4 (HE-II) files Sync_Data/{stem}_(<CAM>).ofs, found {sorted(names) or 'none'}, and "
        f"no Image_Data/{stem}_(<CAM>) video or directory"
    )


def discover(root: str | Path, subject: str, action: str, trial: str | int) -> SequenceLayout:
    """Locate the files of ``<root>/<subject>`` sequence ``<action>_<trial>``."""
    root = Path(root)
    trial = str(trial)
    if not root.is_dir():
        raise HumanEvaError(f"{root}: HumanEva root directory not found")
    subject_dir = _find_dir(root, subject)
    if subject_dir is None:
        subjects = sorted(p.name for p in root.iterdir() if p.is_dir())
        raise HumanEvaError(
            f"{root}: no subject directory {subject!r} (found {subjects})"
        )
    stem = f"{action}_{trial}"
    sync_dir = _find_dir(subject_dir, "Sync_Data")
    cal_dir = _find_dir(subject_dir, "Calibration_Data")
    image_dir = _find_dir(subject_dir, "Image_Data")
    mocap_dir = _find_dir(subject_dir, "Mocap_Data")
    ofs = _ofs_cameras(sync_dir, stem)
    dataset, reason = _decide_dataset(ofs, image_dir, stem, subject_dir)
    cameras = HE1_CAMERAS if dataset == HE1 else HE2_CAMERAS
    unknown = sorted(set(ofs) - set(cameras))
    if unknown:
        raise HumanEvaError(
            f"{sync_dir}: .ofs files for cameras {unknown} do not belong to {dataset} "
            f"(cameras {', '.join(cameras)})"
        )
    expected: dict[str, Path] = {}
    calibration: dict[str, Path | None] = {}
    images: dict[str, Path | None] = {}
    offsets: dict[str, Path | None] = {}
    for cam in cameras:
        expected[f"cal:{cam}"] = (cal_dir or subject_dir / "Calibration_Data") / f"{cam}.cal"
        expected[f"ofs:{cam}"] = (sync_dir or subject_dir / "Sync_Data") / f"{stem}_({cam}).ofs"
        expected[f"images:{cam}"] = (image_dir or subject_dir / "Image_Data") / f"{stem}_({cam})"
        cal = find_child(cal_dir, f"{cam}.cal") if cal_dir else None
        calibration[cam] = cal if cal is not None and cal.is_file() else None
        offsets[cam] = ofs.get(cam)
        img = None
        if image_dir is not None:
            img = _find_dir(image_dir, f"{stem}_({cam})")
            if img is None:
                avi = find_child(image_dir, f"{stem}_({cam}).avi")
                img = avi if avi is not None and avi.is_file() else None
        images[cam] = img

    def mocap_file(name: str) -> Path | None:
        if mocap_dir is None:
            return None
        p = find_child(mocap_dir, name)
        return p if p is not None and p.is_file() else None

    mocap_base = mocap_dir or subject_dir / "Mocap_Data"
    expected["mocap"] = mocap_base / f"{stem}.mat"
    expected["static"] = mocap_base / "Static.mat"
    expected["mp"] = mocap_base / f"{subject_dir.name}.mp"
    return SequenceLayout(
        root=root, subject=subject_dir.name, action=action, trial=trial,
        subject_dir=subject_dir, dataset=dataset, dataset_reason=reason, cameras=cameras,
        calibration=calibration, offsets=offsets, images=images,
        mocap=mocap_file(f"{stem}.mat"), mocap_c3d=mocap_file(f"{stem}.c3d"),
        static=mocap_file("Static.mat"), mp=mocap_file(f"{subject_dir.name}.mp"),
        expected=expected,
    )
