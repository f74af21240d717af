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


"""Finding people without ground truth: hull blobs, stature, body shape, a starting pose.

ROS-free, core layer (camera, model, observe, likelihood, motion, filters.refine). The
API: :class:`Detector` (one per camera set) and :func:`detect` (one-off), returning
:class:`Candidate` s best first; :func:`shape_from_stature` the body shape of an adult of
a given height. ``docs/detection.md`` has the measurements.
"""

from hppf_ros.detect.detector import (
    Candidate,
    Detection,
    Detector,
    DetectSettings,
    MotionHeading,
    detect,
    foreground_support,
    pose_library,
    weakest_camera_support,
)
from hppf_ros.detect.hull import Blob, VoxelGrid
from hppf_ros.detect.proportions import (
    SEGMENT_FRACTIONS,
    ProportionError,
    bone_lengths,
    shape_from_stature,
    stature_from_hull_top,
)

__all__ = [
    "SEGMENT_FRACTIONS",
    "Blob",
    "Candidate",
    "DetectSettings",
    "Detection",
    "Detector",
    "MotionHeading",
    "ProportionError",
    "VoxelGrid",
    "bone_lengths",
    "detect",
    "foreground_support",
    "pose_library",
    "shape_from_stature",
    "stature_from_hull_top",
    "weakest_camera_support",
]
