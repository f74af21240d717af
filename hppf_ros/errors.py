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


"""The package's one root exception.

Every failure a user can cause (a bad file, flag, configuration key, topic or an
unwritable output) raises a subclass of :class:`HppfError` whose message names the file,
key or topic. The adapters (the ``hppf`` commands, ``tracker_node``, ``bag_player``) turn
it into one line on stderr and exit status 2; anything else reaching them is a bug and
keeps its traceback.
"""

from __future__ import annotations


class HppfError(Exception):
    """A user-caused failure; the message is the whole explanation (no traceback needed)."""
