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

"""A small progress bar on stderr (tqdm is not a dependency of the package).

On a terminal it redraws one line; into a pipe or log it prints a line at most every
``interval_s`` seconds and at the end, so CI logs stay short.
"""

from __future__ import annotations

import sys
import time
from typing import TextIO


class Progress:
    """``done/total`` counter with rate and ETA; ``update()`` per item, ``close()`` at the end."""

    def __init__(self, total: int, label: str, stream: TextIO | None = None,
                 interval_s: float = 0.2, width: int = 30) -> None:
        self.total = max(int(total), 0)
        self.label = label
        self.stream = sys.stderr if stream is None else stream
        self.interval_s = interval_s
        self.width = width
        self.done = 0
        self.note = ""
        self._start = time.monotonic()
        self._last_draw = -float("inf")
        self._tty = bool(getattr(self.stream, "isatty", lambda: False)())
        if not self._tty:
            self.interval_s = max(interval_s, 5.0)

    def update(self, n: int = 1, note: str = "") -> None:
        """Count ``n`` more items done; ``note`` is shown after the counter (e.g. skips)."""
        self.done += n
        if note:
            self.note = note
        now = time.monotonic()
        if now - self._last_draw >= self.interval_s:
            self._draw(now)

    def _line(self, now: float) -> str:
        elapsed = now - self._start
        rate = self.done / elapsed if elapsed > 0 else 0.0
        frac = self.done / self.total if self.total else 1.0
        filled = int(round(frac * self.width))
        eta = (self.total - self.done) / rate if rate > 0 else float("nan")
        bar = "#" * filled + "-" * (self.width - filled)
        eta_text = f"{eta:5.0f}s" if eta == eta else "    ?s"
        note = f"  {self.note}" if self.note else ""
        return (f"{self.label} [{bar}] {self.done}/{self.total} {rate:5.1f}/s "
                f"eta {eta_text}{note}")

    def _draw(self, now: float) -> None:
        self._last_draw = now
        line = self._line(now)
        if self._tty:
            self.stream.write("\r" + line)
        else:
            self.stream.write(line + "\n")
        self.stream.flush()

    def close(self) -> None:
        """Draw the final state and end the line."""
        self._draw(time.monotonic())
        if self._tty:
            self.stream.write("\n")
            self.stream.flush()
