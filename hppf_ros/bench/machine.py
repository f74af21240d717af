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

"""Facts about the machine a benchmark ran on, recorded next to every timing.

A millisecond figure means nothing without the CPU, the core count, the BLAS and its
thread count: a number measured on 2 shared cores is not one measured on 16. Everything
here is read from the running interpreter and ``/proc`` (no extra dependency; ``psutil``
is not installed), and every field degrades to ``None`` rather than failing.
"""

from __future__ import annotations

import os
import platform
import resource
import sys
from pathlib import Path
from typing import Any


def _cpu_model() -> str | None:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.lower().startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or None


def _ram_mb() -> float | None:
    try:
        for line in Path("/proc/meminfo").read_text().splitlines():
            if line.startswith("MemTotal:"):
                return round(int(line.split()[1]) / 1024.0, 1)
    except (OSError, ValueError, IndexError):
        pass
    return None


def _version(module: str) -> str | None:
    try:
        mod = __import__(module)
    except ImportError:
        return None
    return str(getattr(mod, "__version__", None))


def blas_info() -> list[dict[str, Any]]:
    """Thread pools numpy/OpenCV use (threadpoolctl), e.g. OpenBLAS with its thread count."""
    import numpy  # noqa: F401  (loads the BLAS so threadpoolctl can see it)

    try:
        from threadpoolctl import threadpool_info
    except ImportError:
        return []
    keep = ("user_api", "internal_api", "version", "num_threads", "threading_layer",
            "architecture")
    return [{k: pool.get(k) for k in keep if k in pool} for pool in threadpool_info()]


def peak_rss_mb(pid: int | None = None) -> float | None:
    """Peak resident set size of process ``pid`` (default: this one) so far, in MB.

    Linux's ``VmHWM`` (``/proc/<pid>/status``), the peak of the process's own memory map:
    ``ru_maxrss`` is not that, it keeps the peak of the map a process had before its
    ``exec``, so a benchmark child started from a large parent (a pytest worker holding
    ~550 MB) reported the parent's size. None once ``pid`` is gone; ``ru_maxrss`` where there
    is no ``/proc`` (this process only).
    """
    try:
        for line in Path(f"/proc/{pid or 'self'}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return round(int(line.split()[1]) / 1024.0, 1)
    except OSError:
        pass
    if pid is not None:
        return None
    kib = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    scale = 1.0 / (1024.0 * 1024.0) if sys.platform == "darwin" else 1.0 / 1024.0
    return round(kib * scale, 1)


#: The ``/proc/<pid>/status`` lines :func:`memory_mb` reports, by their key there.
MEMORY_FIELDS = ("VmHWM", "VmRSS", "RssAnon", "RssFile", "RssShmem")


def memory_mb(pid: int | None = None) -> dict[str, float] | None:
    """Process ``pid``'s (default: this one's) memory now, by kind, in MB.

    ``VmHWM`` (the peak, see :func:`peak_rss_mb`), ``VmRSS`` and its parts: ``RssAnon``
    (heap, arenas, numpy arrays, DDS buffers), ``RssFile`` (mapped libraries and
    caches) and ``RssShmem`` (shared memory, e.g. Fast DDS segments the process touched),
    so that a peak can be told apart into what the process allocated and what it
    mapped. None where ``pid`` is gone or there is no ``/proc``.
    """
    try:
        lines = Path(f"/proc/{pid or 'self'}/status").read_text().splitlines()
    except OSError:
        return None
    out = {}
    for line in lines:
        key = line.split(":", 1)[0]
        if key in MEMORY_FIELDS:
            out[key] = round(int(line.split()[1]) / 1024.0, 1)
    return out or None


def machine_info() -> dict[str, Any]:
    """JSON-ready description of the machine and the numerical stack."""
    try:
        available = len(os.sched_getaffinity(0))
    except (AttributeError, OSError):
        available = os.cpu_count()
    cv2_version = None
    try:
        import cv2

        cv2_version = cv2.__version__
        cv2_threads: int | None = int(cv2.getNumThreads())
    except ImportError:
        cv2_threads = None
    return {
        "cpu_model": _cpu_model(),
        "cpu_count": os.cpu_count(),
        "cpus_available": available,
        "load_average": [round(x, 2) for x in os.getloadavg()] if hasattr(os, "getloadavg")
        else None,
        "ram_mb": _ram_mb(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": _version("numpy"),
        "scipy": _version("scipy"),
        "opencv": cv2_version,
        "opencv_threads": cv2_threads,
        "blas": blas_info(),
    }


def describe(info: dict[str, Any]) -> str:
    """One line for a report: CPU, cores, RAM, Python/numpy/OpenCV, BLAS."""
    blas = ", ".join(f"{b.get('internal_api')} {b.get('version')} x{b.get('num_threads')}"
                     for b in info.get("blas") or []) or "unknown BLAS"
    ram = info.get("ram_mb")
    ram_txt = f"{ram / 1024:.1f} GB RAM" if ram else "RAM unknown"
    load = info.get("load_average")
    load_txt = f", load {load[0]:.1f}" if load else ""
    return (f"{info.get('cpu_model')} ({info.get('cpus_available')} of "
            f"{info.get('cpu_count')} CPUs{load_txt}), {ram_txt}; Python {info.get('python')}, "
            f"numpy {info.get('numpy')}, OpenCV {info.get('opencv')}; {blas}")
