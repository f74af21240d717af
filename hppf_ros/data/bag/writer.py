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

"""An atomic rosbag2 writer: the bag appears complete under its name, or not at all.

A conversion of a long sequence can fail half-way (a bad file, a full disk, Ctrl-C). A
half-written bag that looks like a bag is worse than none, because the replay and the
benchmarks would silently use it. So the bag is written under a hidden temporary sibling
directory and renamed into place only after rosbags has closed it (metadata written). On
any exception, KeyboardInterrupt included, the temporary directory is removed.

Layout: ``<parent>/.<name>.partial-XXXX/<name>/`` is what rosbags writes (its storage file
is named after the bag directory, ``<name>.mcap``), and that directory is renamed to
``<parent>/<name>``: same file system, so the rename is atomic. With ``force`` an existing
output is moved aside only after the new bag is complete, and then deleted.

Before anything is written the output is checked (``hppf_ros.data.outputs.check_output``):
its parent must be writable, it must not be one of ``inputs`` (nor inside one, nor contain
one), and an existing output is replaced only with ``force`` and only if it is a bag this
package wrote: every bag carries ``written_by: hppf_ros`` in its metadata ``custom_data``.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

from rosbags.interfaces import Connection, Qos
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError

from hppf_ros.data.bag.codec import TYPESTORE, build, serialize
from hppf_ros.data.bag.errors import BagError
from hppf_ros.data.bag.integrity import write_bag_crcs
from hppf_ros.data.outputs import (
    WRITTEN_BY,
    WRITTEN_BY_KEY,
    OutputError,
    check_output,
    replace_path,
)

#: ``--storage`` names -> rosbags plugins. MCAP first: rosbag2's default and self-describing.
STORAGES: dict[str, StoragePlugin] = {"mcap": StoragePlugin.MCAP, "sqlite3": StoragePlugin.SQLITE3}


class AtomicBagWriter:
    """Context manager around ``rosbags.rosbag2.Writer`` that commits by rename.

    ``storage`` is ``"mcap"`` or ``"sqlite3"``; an existing ``path`` is refused unless
    ``force`` and written by this package; ``inputs`` (files or bags the command reads)
    may not be, contain or be inside ``path``. Use ``add_connection`` / ``write`` /
    ``set_custom_data`` inside the ``with``.
    """

    def __init__(self, path: str | os.PathLike[str], *, storage: str = "mcap",
                 force: bool = False,
                 inputs: Sequence[str | os.PathLike[str]] = ()) -> None:
        self.path = Path(path)
        if storage not in STORAGES:
            raise BagError(f"{self.path}: unknown storage {storage!r} "
                           f"(expected one of {', '.join(STORAGES)})")
        self.storage = storage
        self.force = force
        self.inputs = list(inputs)
        self._tmpdir: Path | None = None
        self._writer: Writer | None = None

    # ---- lifecycle -------------------------------------------------------------------

    def __enter__(self) -> AtomicBagWriter:
        try:
            check_output(self.path, inputs=self.inputs, force=self.force, what="bag")
        except OutputError as err:  # callers of the bag tools catch BagError
            raise BagError(str(err)) from None
        parent = self.path.absolute().parent
        self._tmpdir = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.partial-", dir=parent))
        try:
            self._writer = Writer(self._tmpdir / self.path.name, version=9,
                                  storage_plugin=STORAGES[self.storage])
            self._writer.open()
            self._writer.set_custom_data(WRITTEN_BY_KEY, WRITTEN_BY)
        except BaseException:
            self._discard()
            raise
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is not None:
            self._discard()
            return
        try:
            self._commit()
        except BaseException:
            self._discard()
            raise

    def _commit(self) -> None:
        assert self._writer is not None and self._tmpdir is not None
        self._writer.close()
        self._writer = None
        built = self._tmpdir / self.path.name
        write_bag_crcs(built)
        # only with force (checked on entry) can the output exist: replaced once whole
        replace_path(built, self.path, self._tmpdir)
        shutil.rmtree(self._tmpdir)
        self._tmpdir = None

    def _discard(self) -> None:
        writer, self._writer = self._writer, None
        if writer is not None:
            try:
                writer.abort()
            except Exception:  # noqa: BLE001 - cleanup must not mask the original error
                pass
        tmpdir, self._tmpdir = self._tmpdir, None
        if tmpdir is not None:
            shutil.rmtree(tmpdir, ignore_errors=True)

    # ---- writing ---------------------------------------------------------------------

    def _open_writer(self) -> Writer:
        if self._writer is None:
            raise BagError(f"{self.path}: writer is not open (use it inside 'with')")
        return self._writer

    def add_connection(self, topic: str, msgtype: str, qos: Qos | Sequence[Qos]) -> Connection:
        """Register ``topic`` of ``msgtype`` (Kilted typestore) with its offered QoS."""
        profiles = [qos] if isinstance(qos, Qos) else list(qos)
        try:
            return self._open_writer().add_connection(
                topic, msgtype, typestore=TYPESTORE, offered_qos_profiles=profiles)
        except WriterError as err:
            raise BagError(f"{self.path}: topic {topic}: {err}") from err

    def write(self, connection: Connection, timestamp_ns: int, msg: Any) -> None:
        """Serialise a rosbags message and write it at bag time ``timestamp_ns``."""
        self._open_writer().write(connection, int(timestamp_ns), serialize(msg))

    def write_fields(self, connection: Connection, timestamp_ns: int,
                     fields: Mapping[str, Any]) -> None:
        """Build a message of the connection's type from a field dict and write it."""
        self.write(connection, timestamp_ns, build(connection.msgtype, fields))

    def set_custom_data(self, key: str, value: str) -> None:
        """Set one ``custom_data`` entry of metadata.yaml (strings only, as rosbag2)."""
        self._open_writer().set_custom_data(key, value)
