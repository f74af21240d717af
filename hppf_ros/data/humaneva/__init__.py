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
