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

"""Reader for the real HumanEva-I / HumanEva-II data sets and writers for their formats.

Module per concern (see ``humaneva.md``): ``layout`` finds the files of one sequence,
``mocap`` / ``mp`` read the motion-capture ``.mat`` and subject ``.mp`` files,
``body_pose`` converts markers to the toolbox's 20 ``body_pose`` points, ``images`` and
``background`` read frames, ``sync`` maps synchronised frame ids to image and mocap
positions, ``write`` writes the formats for synthetic sequences, and ``sequence`` ties
them together as :class:`HumanEvaSequence`.
"""

from __future__ import annotations

from typing import Any

from hppf_ros.data.humaneva.errors import FrameReadError, HumanEvaError

__all__ = ["FrameReadError", "HumanEvaError", "HumanEvaSequence"]


def __getattr__(name: str) -> Any:
    # Lazy so that importing one format module does not pull in OpenCV and the camera layer.
    if name == "HumanEvaSequence":
        from hppf_ros.data.humaneva.sequence import HumanEvaSequence

        return HumanEvaSequence
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
