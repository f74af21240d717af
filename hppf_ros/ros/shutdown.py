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

"""Orderly shutdown of ``tracker_node`` and ``bag_player`` on SIGINT and SIGTERM.

Why not rclpy's own handlers (what ``rclpy.init()`` installs by default): from inside the
signal they shut the context down at once. The executor then raises
``ExternalShutdownException`` in whatever thread spins it, and every other thread that is
still working (the tracker's worker in the middle of a step, the player's replay loop)
publishes or logs into a dead context: ``RCLError: publisher's context is invalid``,
"Failed to publish log message to rosout", exit status 1. ``ros2 launch`` ends its nodes
with SIGINT and then SIGTERM, so both signals must end the process cleanly.

Here the signal only sets a flag. The main thread, which rclpy never blocks (the executor
spins in a :class:`Spinner` thread), sees it and winds down in order: stop the executor (no
more callbacks), let the program's own threads finish their current step, destroy the nodes
(their timers, publishers and subscriptions), and only then shut the context down. A second
signal while that runs ends the process at once (the default action of the signal), for a
shutdown that hangs.

A user error (a bad bag, parameter or ``--ros-args`` file) ends either executable with one
line on stderr and exit status 2 (:func:`refuse`), the package's convention.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
from collections.abc import Iterator, Sequence
from typing import Any

from hppf_ros.errors import HppfError

#: The signals that ask for an orderly shutdown (Ctrl-C, and what ``ros2 launch`` sends).
SHUTDOWN_SIGNALS = (signal.SIGINT, signal.SIGTERM)
#: How often a waiting main thread looks at the flag [s]: the shutdown latency.
POLL_S = 0.05
#: Longest wait for the executor's last callback when stopping it [s].
EXECUTOR_STOP_TIMEOUT_S = 5.0
#: The executor thread's longest wait [s] before it looks whether it should stop.
SPIN_WAKE_S = 0.25


#: Exit status of a run refused because of the user's input.
USER_ERROR_STATUS = 2
#: ``prctl`` option that names the calling thread (Linux ``PR_SET_NAME``).
_PR_SET_NAME = 15


def name_native_thread(name: str) -> bool:
    """Give the calling thread ``name`` (15 bytes at most) as the kernel sees it.

    Python's thread names stay inside Python; the kernel's (``/proc/<pid>/task/*/comm``,
    ``top -H``, py-spy) let ``hppf bench node`` split the node's CPU time between the
    executor and the worker. False where ``prctl`` is not available (not Linux).
    """
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        return libc.prctl(_PR_SET_NAME, name.encode()[:15], 0, 0, 0) == 0
    except (OSError, AttributeError):
        return False


class RosArgumentsError(HppfError):
    """rcl refused the ``--ros-args`` part of the command line (e.g. a missing params file)."""


def refuse(program: str, err: BaseException) -> int:
    """Print ``<program>: error: <err>`` on stderr; returns the exit status 2."""
    print(f"{program}: error: {err}", file=sys.stderr)
    return USER_ERROR_STATUS


@contextlib.contextmanager
def _ros_arguments() -> Iterator[None]:
    """Turn rcl's refusal of the ROS arguments (``RCLError``) into a RosArgumentsError."""
    from rclpy.impl.implementation_singleton import rclpy_implementation

    try:
        yield
    except rclpy_implementation.RCLError as err:
        raise RosArgumentsError(f"--ros-args: {err}") from err


def program_args(argv: Sequence[str]) -> list[str]:
    """``argv`` without its ROS arguments (rclpy's ``remove_ros_args``), program name kept."""
    from rclpy.utilities import remove_ros_args

    with _ros_arguments():
        return remove_ros_args(list(argv))


class ShutdownRequest:
    """The flag the signal handlers set; the main thread's sleeps and waits end on it.

    The handler only assigns an attribute: it runs in the main thread between two bytecodes,
    possibly while that thread holds a lock, so it must not take one (``Event.set`` would).
    """

    def __init__(self) -> None:
        self.reason: str | None = None
        #: The DDS configuration in force (``hppf_ros.ros.dds``), logged by :class:`Spinner`.
        self.dds = ""
        self._previous: dict[int, Any] = {}

    @property
    def requested(self) -> bool:
        """Whether a signal (or :meth:`request`) asked to stop."""
        return self.reason is not None

    def request(self, reason: str) -> None:
        """Ask to stop from code (e.g. the executor thread died); the first reason stays."""
        if self.reason is None:
            self.reason = reason

    def install(self, signals: Sequence[int] = SHUTDOWN_SIGNALS) -> ShutdownRequest:
        """Handle ``signals`` from now on (main thread only); returns ``self``."""
        for signum in signals:
            self._previous[signum] = signal.signal(signum, self._on_signal)
        return self

    def restore(self) -> None:
        """Put back the handlers that were there before :meth:`install`."""
        for signum, handler in self._previous.items():
            signal.signal(signum, handler)
        self._previous.clear()

    def _on_signal(self, signum: int, _frame: Any) -> None:
        if self.requested:
            # The second signal: the orderly shutdown hangs, the user insists.
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        self.request(signal.Signals(signum).name)

    def sleep(self, seconds: float) -> bool:
        """Sleep ``seconds`` [s] or until a stop is requested; True when it was."""
        deadline = time.monotonic() + seconds
        while not self.requested:
            left = deadline - time.monotonic()
            if left <= 0:
                break
            time.sleep(min(left, POLL_S))
        return self.requested

    def wait(self) -> str:
        """Block until a stop is requested; returns its reason (e.g. ``'SIGTERM'``)."""
        while not self.requested:
            time.sleep(POLL_S)
        return self.reason or ""


def _executor() -> Any:
    """The events executor where rclpy has it (Kilted; Jazzy from 7.1.4), else the single one.

    The events executor dispatches from C++ as the middleware signals each message; the
    single-threaded executor rebuilds and scans a wait set in Python for every message and
    timer, which on a node receiving four cameras' images and calibrations took most of a
    core and the GIL from the tracking thread (docs/throughput.md, "Executor").
    """
    try:
        from rclpy.experimental import EventsExecutor
    except ImportError:  # pragma: no cover - depends on the ROS distribution
        from rclpy.executors import SingleThreadedExecutor

        return SingleThreadedExecutor()
    return EventsExecutor()


class Spinner:
    """Spins ``nodes`` in a thread of their own, so the main thread stays free to see signals.

    A context manager: leaving it stops the executor (its running callback finishes) and
    joins the thread. An exception that ended the spinning (a bug in a callback) requests a
    stop and is raised again on leaving, with its traceback.
    """

    def __init__(self, nodes: Sequence[Any], stop: ShutdownRequest) -> None:
        self._stop = stop
        self._error: BaseException | None = None
        self.executor = _executor()
        for node in nodes:
            self.executor.add_node(node)
        self._leaving = threading.Event()
        self._thread = threading.Thread(target=self._spin, name="hppf_executor", daemon=True)

    def _spin(self) -> None:
        name_native_thread("hppf_executor")
        try:
            # Not executor.spin(): leaving has to stop this loop before the executor is shut
            # down (see __exit__); the timeout bounds how long a missed wake can delay that.
            while not self._leaving.is_set() and self.executor.context.ok():
                self.executor.spin_once(timeout_sec=SPIN_WAKE_S)
        except BaseException as err:  # noqa: BLE001 - handed to the main thread
            self._error = err
            self._stop.request(f"executor failed: {type(err).__name__}")

    def __enter__(self) -> Spinner:
        # logged here, once the nodes exist, so that a start refused for a bad parameter
        # stays the one line of refuse()
        if self._stop.dds:
            self.executor.get_nodes()[0].get_logger().info(self._stop.dds)
        self._thread.start()
        return self

    def __exit__(self, *_exc: object) -> None:
        # The spinning thread leaves its loop first, and only then is the executor shut
        # down: rclpy's shutdown() destroys the executor's guard condition, which blocks
        # (in C, where no signal reaches the main thread) for as long as another thread's
        # wait set holds it (ros2/rclpy#968); a bag_player hung there for 20 min after its
        # node was killed, deaf to SIGINT and SIGTERM.
        self._leaving.set()
        self.executor.wake()
        self._thread.join(timeout=EXECUTOR_STOP_TIMEOUT_S)
        if not self._thread.is_alive():
            self.executor.shutdown(timeout_sec=EXECUTOR_STOP_TIMEOUT_S)
        if self._error is not None:
            raise self._error


@contextlib.contextmanager
def ros_session(args: Sequence[str], dds_role: str = "images") -> Iterator[ShutdownRequest]:
    """``rclpy.init(args)`` with this module's signal handling instead of rclpy's.

    ``dds_role``: which shipped Fast DDS profile applies (``hppf_ros.ros.dds.PROFILE_FILES``)
    when the user set none.

    Yields the :class:`ShutdownRequest`; raises :class:`RosArgumentsError` when rcl refuses
    ``args``. On leaving, shuts the context down (after the
    caller destroyed its nodes inside the block) and restores the previous handlers. The
    handlers go in before ``rclpy.init`` so a signal during start-up is not lost either.
    """
    import rclpy
    from rclpy.signals import SignalHandlerOptions

    from hppf_ros.ros.dds import configure_dds

    stop = ShutdownRequest().install()
    try:
        stop.dds = configure_dds(role=dds_role)  # before rclpy.init: Fast DDS reads it then
        with _ros_arguments():
            rclpy.init(args=list(args), signal_handler_options=SignalHandlerOptions.NO)
        try:
            yield stop
        finally:
            rclpy.try_shutdown()
    finally:
        stop.restore()
