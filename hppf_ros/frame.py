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

"""What one synchronised frame set is, for every consumer (tracker, node, bag tools).

A ``FrameSet`` is what the node's synchroniser, the bag reader and the HumanEva reader all
produce and what ``Tracker.step`` consumes, so there is one processing path.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from hppf_ros.camera import Camera


@dataclasses.dataclass
class CameraView:
    """One camera's image with its calibration.

    ``image`` is ``(H, W, 3)`` uint8 RGB, the size of ``camera.width x camera.height``.
    """

    name: str
    camera: Camera
    image: np.ndarray


@dataclasses.dataclass
class FrameSet:
    """All cameras' views at one instant.

    ``stamp_ns`` is the common header stamp (ns since the epoch of the recording);
    ``frame`` the source frame number (HumanEva synchronised frame id), or -1 if unknown;
    ``ground_truth`` the 15 HumanEva joints ``(15, 3)`` in metres, world frame, if known.
    """

    stamp_ns: int
    views: list[CameraView]
    frame: int = -1
    ground_truth: np.ndarray | None = None

    @property
    def camera_names(self) -> list[str]:
        """Names of the cameras in view order."""
        return [v.name for v in self.views]

    def view(self, name: str) -> CameraView:
        """The view of camera ``name``."""
        for v in self.views:
            if v.name == name:
                return v
        raise KeyError(f"frame set {self.stamp_ns}: no camera {name!r} (has {self.camera_names})")

    def select(self, names: list[str]) -> FrameSet:
        """A frame set with only the named cameras, in the given order."""
        return dataclasses.replace(self, views=[self.view(n) for n in names])
