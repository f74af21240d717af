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

"""The exception types of the bag tools."""

from __future__ import annotations

from hppf_ros.errors import HppfError


class BagError(RuntimeError, HppfError):
    """A bag cannot be written or read; the message names the bag (and topic, if any)."""


class SelectionError(BagError, ValueError):
    """The frames or background frames asked for do not exist (the message names the flag)."""
