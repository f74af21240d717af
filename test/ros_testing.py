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

"""Shared helpers of the ROS tests: a small synthetic bag, processes, and a probe node.

The colcon workspace fixtures come from ``test_packaging`` (one definition of how the
package is built and how a sourced environment looks); this module adds what only the ROS
tests need. ``conftest.py`` already gave the session its own ROS_DOMAIN_ID.
"""

from __future__ import annotations

import fcntl
import os
import shutil
import signal
import subprocess
import sys
import threading
import time
from collections import defaultdict
from pathlib import Path

VENV_BIN = Path(sys.executable).parent


def make_synthetic_bag(root: Path, seconds: float = 0.3, cameras: int = 2,
                       width: int = 164, height: int = 122) -> Path:
    """``hppf synth`` + ``hppf humaneva2bag`` (step 3): a short real-format bag."""
    synth = root / "synth"
    bag = root / "bag"
    for cmd in (
        ["synth", "--clip", "cmu_07_01_walk", "--out", str(synth), "--seconds", str(seconds),
         "--cameras", str(cameras), "--width", str(width), "--height", str(height)],
        ["humaneva2bag", str(synth), "--subject", "S2", "--action", "Combo", "--trial", "1",
         "--out", str(bag), "--no-progress"],
    ):
        out = subprocess.run([str(VENV_BIN / "hppf"), *cmd], capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 0, f"hppf {cmd[0]} failed:\n{out.stdout}\n{out.stderr}"
    return bag


def shared_synthetic_bag(tmp_path_factory, **params) -> Path:
    """:func:`make_synthetic_bag` made once per test session and ``params``, for reading.

    The ROS tests replay the same small bag; rendering and converting it (two ``hppf``
    processes, ~5 s) once instead of in every module is the session's time. Shared by the
    pytest-xdist workers through their common base directory, under a file lock; built
    aside and renamed, so no caller sees a half-written bag. Callers must not change it
    (copy it first, as the damaged-bag test does).
    """
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent  # the directory all workers' base directories are in
    key = "-".join(f"{k}{v}" for k, v in sorted(params.items())) or "default"
    done = root / f"shared-bag-{key}"
    with open(root / f"shared-bag-{key}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not done.is_dir():
            partial = root / f"shared-bag-{key}.partial-{os.getpid()}"
            shutil.rmtree(partial, ignore_errors=True)
            partial.mkdir()
            make_synthetic_bag(partial, **params)
            partial.rename(done)
    return done / "bag"


class Process:
    """A child process with its output in a file (readable while it runs).

    Every process started is remembered until it is stopped, so that a test whose assertion
    fails before its ``stop()`` (a player that timed out, say) does not leave it running for
    the rest of the session: ``conftest.py`` stops what a test module left (``leftovers``).
    """

    started: list[Process] = []

    def __init__(self, cmd: list[str], log: Path, env: dict[str, str] | None = None,
                 cwd: Path | None = None) -> None:
        self.log = log
        self._file = open(log, "w")  # noqa: SIM115 - closed in stop()
        self.proc = subprocess.Popen(cmd, stdout=self._file, stderr=subprocess.STDOUT,
                                     env=env, cwd=cwd)
        Process.started.append(self)

    @classmethod
    def stop_leftovers(cls) -> list[str]:
        """Stop every process not stopped yet; the commands that were still running."""
        left = [p for p in cls.started if not p._file.closed]
        cls.started = []
        running = [" ".join(p.proc.args[:2]) for p in left if p.proc.poll() is None]
        for p in left:
            p.stop(timeout=5.0)
        return running

    def output(self) -> str:
        if not self._file.closed:
            self._file.flush()
        return self.log.read_text()

    def wait(self, timeout: float) -> int:
        try:
            return self.proc.wait(timeout=timeout)
        finally:
            self._file.flush()

    def send(self, signum: int, timeout: float = 60.0) -> int:
        """Send ``signum`` and wait for the exit; its status (a hang fails the wait)."""
        self.proc.send_signal(signum)
        return self.wait(timeout)

    def stop(self, timeout: float = 20.0) -> int:
        """SIGINT (rclpy's clean shutdown), then kill if it hangs."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._file.close()
        return self.proc.returncode


def console_script(name: str, *args: str) -> list[str]:
    """A console script as a user starts it after ``pip install``: ``tracker_node``, ..."""
    return [str(VENV_BIN / name), *args]


def node_command(*args: str) -> list[str]:
    """The tracker node from the source tree (the installed one is tested separately)."""
    return [sys.executable, "-m", "hppf_ros.ros.tracker_node", *args]


def player_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "hppf_ros.ros.bag_player", *args]


class Probe:
    """An rclpy node spinning in a thread that records every message of given topics."""

    def __init__(self, name: str = "hppf_test_probe") -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        if not rclpy.ok():
            rclpy.init()
        self.node = rclpy.create_node(name)
        self.messages: dict[str, list] = defaultdict(list)
        self._subscriptions: dict[str, object] = {}
        self._cond = threading.Condition()
        self._executor = SingleThreadedExecutor()
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._executor.spin, daemon=True)
        self._thread.start()

    def subscribe(self, msg_type: type, topic: str, qos=10) -> None:
        def record(msg, topic=topic):
            with self._cond:
                self.messages[topic].append(msg)
                self._cond.notify_all()

        self._subscriptions[topic] = self.node.create_subscription(msg_type, topic, record, qos)

    def wait_matched(self, topic: str, timeout: float) -> bool:
        """Wait until a publisher is matched to the probe's subscription of ``topic``.

        A volatile topic's messages published before the match are never delivered: a test
        that counts every answer of a node starts the node's input only after this (the
        node may answer its first frame set within a second of starting).
        """
        sub = self._subscriptions[topic]
        deadline = time.monotonic() + timeout
        while sub.get_publisher_count() == 0:
            if time.monotonic() >= deadline:
                return False
            time.sleep(0.05)
        return True

    def publisher(self, msg_type: type, topic: str, qos=10):
        return self.node.create_publisher(msg_type, topic, qos)

    def wait_for(self, predicate, timeout: float) -> bool:
        """Wait until ``predicate(messages)`` holds (checked on every arrival)."""
        deadline = time.monotonic() + timeout
        with self._cond:
            while not predicate(self.messages):
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._cond.wait(min(left, 0.2))
        return True

    def got(self, topic: str) -> list:
        with self._cond:
            return list(self.messages[topic])

    def close(self) -> None:
        self._executor.shutdown(timeout_sec=1.0)
        self._thread.join(timeout=2.0)
        self.node.destroy_node()


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def diagnostic_values(msg) -> dict[str, str]:
    return {kv.key: kv.value for kv in msg.status[0].values}


def env_with(**extra: str) -> dict[str, str]:
    env = dict(os.environ)
    env.update(extra)
    return env
