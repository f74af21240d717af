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

"""The small stderr progress bar of the bag converter."""

import io

from hppf_ros.data.bag.progress import Progress


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_tty_redraws_one_line_and_ends_it():
    out = _Tty()
    bar = Progress(4, "conv", stream=out, interval_s=0.0, width=8)
    for _ in range(3):
        bar.update()
    bar.update(note="1 skipped")
    bar.close()
    text = out.getvalue()
    assert text.count("\n") == 1 and text.endswith("\n")
    last = text.rstrip("\n").split("\r")[-1]
    assert last.startswith("conv [########] 4/4") and last.endswith("1 skipped")
    assert "conv [##------] 1/4" in text


def test_pipe_prints_rarely_but_always_the_final_state():
    out = io.StringIO()
    bar = Progress(1000, "conv", stream=out, interval_s=0.0)
    for _ in range(1000):
        bar.update()
    bar.close()
    lines = out.getvalue().splitlines()
    assert len(lines) <= 3  # first update and the final line (plus one per 5 s)
    assert "1000/1000" in lines[-1] and "\r" not in out.getvalue()
