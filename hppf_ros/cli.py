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

"""The ``hppf`` command: the offline entry point, one subcommand per job.

Each subcommand lives in its own module under ``hppf_ros.commands`` and exposes
``register(subparsers)``, which adds its parser and sets ``func`` (``args -> exit code``).
Modules are discovered, so adding a command never touches this file.

Errors are handled here, once, so the commands need no try/except of their own: an
:class:`~hppf_ros.errors.HppfError` (a user-caused failure whose message is the whole
explanation) becomes one line ``hppf <command>: <message>`` and exit status 2; any other
exception is a bug and keeps its traceback. SIGTERM (what ``ros2 launch`` and ``kill``
send) is turned into an exception, like SIGINT, so that every ``with`` block and
``finally`` of the running command cleans up (no ``.partial`` outputs are left behind);
the exit status is then 128 + the signal number (130 for SIGINT, 143 for SIGTERM), as a
shell reports a process killed by the signal. ``--debug`` shows the traceback of any error.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import signal
import sys
import traceback
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from types import FrameType

from hppf_ros import __version__, commands
from hppf_ros.errors import HppfError

#: Exit status of a user-caused error (bad file, flag, key, topic or output).
EXIT_USER_ERROR = 2
#: Exit status of an unexpected exception (a bug).
EXIT_BUG = 1


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived; raised where the program was, so cleanup runs as for Ctrl-C.

    A ``KeyboardInterrupt`` subclass, so code that already cleans up after Ctrl-C (and
    everything catching ``BaseException``) handles it the same way.
    """

    signum = signal.SIGTERM


def _raise_terminated(signum: int, frame: FrameType | None) -> None:
    # A second SIGTERM while the cleanup runs must not interrupt the cleanup itself.
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    raise Terminated()


@contextmanager
def sigterm_raises() -> Iterator[None]:
    """Inside the block, SIGTERM raises :class:`Terminated` (restored afterwards).

    Only in the main thread (``signal.signal`` is refused elsewhere, e.g. when ``main``
    is called from a test thread); there it is a no-op.
    """
    try:
        previous = signal.signal(signal.SIGTERM, _raise_terminated)
    except ValueError:  # not the main thread
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def build_parser() -> argparse.ArgumentParser:
    """The parser with every discovered subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="hppf", description="HPPF body tracking: data, tracking and evaluation tools."
    )
    parser.add_argument("--version", action="version", version=f"hppf_ros {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="show the traceback of any error (user errors too)")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(sub)
    return parser


def command_name(args: argparse.Namespace) -> str:
    """``track``, ``bench speed``: the words that prefix every message of the command."""
    words = [args.command] + [v for v in (getattr(args, "bench", None),) if v]
    return " ".join(words)


def main(argv: Sequence[str] | None = None) -> int:
    """Run ``hppf``; returns the process exit code (0 ok, 2 user error, 130/143 signal)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return EXIT_USER_ERROR
    name = f"hppf {command_name(args)}"
    try:
        with sigterm_raises():
            return int(args.func(args) or 0)
    except KeyboardInterrupt as exc:  # Ctrl-C, or SIGTERM as Terminated
        if args.debug:
            traceback.print_exc()
        signum = getattr(exc, "signum", signal.SIGINT)
        print(f"{name}: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + int(signum)
    except HppfError as exc:
        if args.debug:
            traceback.print_exc()
        print(f"{name}: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except Exception:
        traceback.print_exc()
        print(f"{name}: internal error (a bug in hppf_ros, not in your input): "
              f"please report the traceback above", file=sys.stderr)
        return EXIT_BUG


if __name__ == "__main__":
    sys.exit(main())
