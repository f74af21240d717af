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

"""Upper bounds on what the package accepts, checked before anything is allocated.

A typo (an extra zero or three) in a frame count or an image size must be one clear error,
not a run that ends when the memory does. The bounds are far above real use and well inside
a 24 GiB machine (derivations in ``docs/configuration.md``):

* ``MAX_FRAMES``: the largest frame count a command accepts (``--frames``,
  ``filter.lost_frames``); a tracked frame keeps about 1 KiB of results, so a million
  frames (4.6 hours at 60 fps) keep about 1 GiB.
* ``MAX_IMAGE_WIDTH`` / ``MAX_IMAGE_HEIGHT`` / ``MAX_IMAGE_PIXELS``: the largest image
  the tracker accepts, checked on the message's header fields before its array is made; an
  observation and its background model take about 100 B per pixel, so four cameras at the
  pixel bound take under 7 GiB.
"""

from __future__ import annotations

from hppf_ros.errors import HppfError

MAX_FRAMES = 1_000_000
MAX_IMAGE_WIDTH = 8192
MAX_IMAGE_HEIGHT = 8192
MAX_IMAGE_PIXELS = 4096 * 4096


class LimitError(HppfError, ValueError):
    """A count or size is above the package's bound; the message names it and the bound."""


def check_frames(count: int, name: str = "--frames") -> int:
    """``count`` if it is a frame count in [1, MAX_FRAMES], else ``LimitError`` naming ``name``."""
    if not 1 <= count <= MAX_FRAMES:
        raise LimitError(f"{name}: got {count}, expected a frame count in [1, {MAX_FRAMES}]")
    return count


def image_size_problem(width: int, height: int) -> tuple[str, str] | None:
    """``(field, problem)`` if a width x height image is above the bounds, else None."""
    if width > MAX_IMAGE_WIDTH:
        return "width", f"{width} px exceeds the largest accepted width {MAX_IMAGE_WIDTH} px"
    if height > MAX_IMAGE_HEIGHT:
        return "height", f"{height} px exceeds the largest accepted height {MAX_IMAGE_HEIGHT} px"
    if width * height > MAX_IMAGE_PIXELS:
        return "width", (f"{width} x {height} = {width * height} px exceeds the largest "
                         f"accepted image, {MAX_IMAGE_PIXELS} px")
    return None
