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

Two cores. The loops over particles are ``prange`` loops (:func:`compile_parallel`): each
particle's (or row's) work is independent and written to its own output slots, and
every sum runs inside one iteration in a fixed order, so the numbers do not depend on
the number of threads (``NUMBA_NUM_THREADS``, ``numba.set_num_threads``; the tests
compare 1 thread with 2). Scratch arrays are per chunk of rows (:func:`n_chunks`), not
per row, so a parallel loop allocates a handful of times per call.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from typing import Any

# numba's OpenMP threads sleep as soon as a parallel loop ends instead of spinning for
# it: on a shared 2-core machine spinning workers took the main thread's core (a 0.1 ms
# serial kernel measured 20 ms with 15 runnable processes). Set before numba loads OpenMP;
# a value the user set is kept.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

try:
    if os.environ.get("HPPF_NO_NUMBA"):
        raise ImportError("HPPF_NO_NUMBA is set")
    import numba
except ImportError:  # pragma: no cover - depends on the environment
    numba = None

#: Whether the compiled loops are available.
HAVE_NUMBA = numba is not None

#: The parallel loop of the compiled kernels (``range`` without numba, never run then).
prange = numba.prange if HAVE_NUMBA else range

#: Chunks of rows per thread of a parallel loop: enough to balance uneven rows (parts
#: behind others cost more) without allocating scratch per row.
CHUNKS_PER_THREAD = 4

#: Fewest particles a call needs for its loops to run on several threads: below, waking
#: the threads costs more than it saves (the refinement's 17 poses run serially).
PARALLEL_MIN_PARTICLES = 64


if HAVE_NUMBA:
    from numba.core import types as _types
    from numba.extending import intrinsic

    @intrinsic
    def fma(typingctx: Any, a: Any, b: Any, c: Any) -> Any:  # pragma: no cover - numba typing
        """``a * b + c`` rounded once (the hardware's fused multiply-add), for compiled code.

        What OpenBLAS's kernels compute: NumPy's ``@`` of small float matrices goes through
        BLAS, whose products are FMA chains, so a compiled loop that must give NumPy's
        numbers bit for bit uses this instead of ``a * b + c`` (two roundings).
        """
        if not (isinstance(a, _types.Float) and a == b == c):
            return None

        def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
            return builder.fma(*args)

        return a(a, b, c), codegen
else:  # pragma: no cover - depends on the environment
    fma = None


def compile_loops(func: Callable[..., Any]) -> Callable[..., Any] | None:
    """``func`` compiled by numba (no Python objects, GIL released), None without numba."""
    return numba.njit(cache=True, nogil=True)(func) if HAVE_NUMBA else None


class ParallelKernel:
    """A loop with ``prange`` compiled twice: threaded and serial; the last argument picks.

    Called as ``kernel(*args, chunks)``: ``chunks`` (from :func:`n_chunks`) 1 runs the
    serial build (no thread wake-up for small calls), more runs the threaded one. Both
    builds run the same iterations in the same order within each row.
    """

    def __init__(self, func: Callable[..., Any]) -> None:
        self.serial = numba.njit(cache=True, nogil=True)(func)
        self.parallel = numba.njit(cache=True, nogil=True, parallel=True)(func)

    def __call__(self, *args: Any) -> Any:
        """Run the serial build when the last argument (``chunks``) is 1."""
        return (self.serial if args[-1] == 1 else self.parallel)(*args)


def compile_parallel(func: Callable[..., Any]) -> ParallelKernel | None:
    """``func`` as a :class:`ParallelKernel`; None without numba.

    For loops whose iterations are independent (see the module docstring): the results
    are the serial ones, bit for bit, whatever the thread count.
    """
    return ParallelKernel(func) if HAVE_NUMBA else None


def n_chunks(rows: int, particles: int) -> int:
    """Chunks a loop over ``rows`` rows of a ``particles``-particle call is cut into.

    1 (the serial build) below ``PARALLEL_MIN_PARTICLES`` particles or with one thread.
    """
    threads = numba.get_num_threads() if HAVE_NUMBA else 1
    if threads < 2 or particles < PARALLEL_MIN_PARTICLES:
        return 1
    return max(1, min(int(rows), threads * CHUNKS_PER_THREAD))


def use_compiled(use_numba: bool | None, where: str) -> bool:
    """Resolve a ``use_numba`` argument: None = whatever is available; True needs numba."""
    if use_numba is None:
        return HAVE_NUMBA
    if use_numba and not HAVE_NUMBA:
        raise RuntimeError(f"{where}: use_numba=True but numba is not installed "
                           "(or HPPF_NO_NUMBA is set)")
    return bool(use_numba)
