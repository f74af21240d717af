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

"""The one exception type of the HumanEva reader.

Users bring the real data set, which we never see; when a file is not what the
specification (``humaneva.md``) expects, the message must say which file and what was
expected so that the user can fix the tree, not debug our code.
"""

from __future__ import annotations

from hppf_ros.errors import HppfError


class HumanEvaError(ValueError, HppfError):
    """A HumanEva file or directory is missing or not in the expected format.

    The message names the file (or directory) and what was expected.
    """


class FrameReadError(HumanEvaError):
    """One image frame cannot be read; callers may skip the frame and count it.

    ``path`` is the file (image or video) and ``index`` the 1-based frame ordinal in it.
    """

    def __init__(self, path: object, index: int, reason: str) -> None:
        super().__init__(f"{path}: cannot read frame {index}: {reason}")
        self.path = path
        self.index = index
