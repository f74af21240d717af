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

"""Optional numba compilation of the likelihood's innermost loops.

numba is not a requirement: every compiled loop has a NumPy path that gives the same
answers (the tests compare both), so the tracker runs without it, only slower. With
numba installed the loops are compiled on first use and cached on disk next to the
module (``cache=True``); ``HPPF_NO_NUMBA=1`` in the environment forces the NumPy paths.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

try:
    if os.environ.get("HPPF_NO_NUMBA"):
        raise ImportError("HPPF_NO_NUMBA is set")
    import numba
except ImportError:  # pragma: no cover - depends on the environment
    numba = None

#: Whether the compiled loops are available.
HAVE_NUMBA = numba is not None


def compile_loops(func: Callable[..., Any]) -> Callable[..., Any] | None:
    """``func`` compiled by numba (no Python objects, GIL released), None without numba."""
    return numba.njit(cache=True, nogil=True)(func) if HAVE_NUMBA else None


def use_compiled(use_numba: bool | None, where: str) -> bool:
    """Resolve a ``use_numba`` argument: None = whatever is available; True needs numba."""
    if use_numba is None:
        return HAVE_NUMBA
    if use_numba and not HAVE_NUMBA:
        raise RuntimeError(f"{where}: use_numba=True but numba is not installed "
                           "(or HPPF_NO_NUMBA is set)")
    return bool(use_numba)
