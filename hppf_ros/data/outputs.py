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

"""Safe outputs: checked before any work starts, written atomically, replaced only if ours.

Every ``hppf`` command that writes goes through this module, because the failures it
prevents cost users their data: an output equal to an input (``hppf track BAG --out BAG
--force`` replaced the input bag with the result), ``--force`` onto a directory of the
user's (its files were deleted), an unwritable ``--json`` path found only after a long run
(the summary was lost), a run interrupted half-way (a half-written output that looks whole).

* :func:`check_output` runs before the work: the parent directory exists and is writable,
  the output is none of the inputs, not inside one and does not contain one (symlinks
  resolved; a bag is a directory), and an existing output is replaced only with ``force``
  and only if this package wrote it (:func:`written_by_us`);
* what we write is marked: bags carry ``written_by: hppf_ros`` in their metadata
  ``custom_data`` (``AtomicBagWriter``), directories a marker file :data:`DIR_MARKER`, JSON
  documents a top-level ``"written_by": "hppf_ros"`` key (:func:`mark`), Markdown files a
  last line :data:`MARKDOWN_MARKER`; action primitive models are recognised by their own
  ``format`` key and fitted sequences by their keys;
* writes are atomic: :func:`atomic_file`, :func:`atomic_write_text` and
  :func:`atomic_write_json` (a temporary file in the same directory, then ``os.replace``)
  and :class:`AtomicDirectory` (a hidden temporary sibling directory, renamed into place;
  an existing output is removed only after the new one is complete). On any exception,
  KeyboardInterrupt and the ``hppf`` SIGTERM exception included, the temporary file or
  directory is removed.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import zipfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import Any

from hppf_ros.errors import HppfError

#: Key and value that mark what this package wrote (bag custom_data, JSON documents).
WRITTEN_BY_KEY = "written_by"
WRITTEN_BY = "hppf_ros"
#: Marker file inside every directory (report folders) this package wrote.
DIR_MARKER = ".written_by_hppf_ros"
#: Last line of every Markdown file this package wrote.
MARKDOWN_MARKER = "<!-- written by hppf_ros -->"

PathLike = str | os.PathLike[str]


class OutputError(HppfError):
    """An output path is unsafe to write; the message names the path and says why."""


# ---- ownership ---------------------------------------------------------------------


def mark(doc: dict[str, Any]) -> dict[str, Any]:
    """``doc`` with the ``written_by`` key first, so a later ``--force`` may replace it."""
    return {WRITTEN_BY_KEY: WRITTEN_BY, **{k: v for k, v in doc.items() if k != WRITTEN_BY_KEY}}


def _bag_is_ours(metadata: Path) -> bool:
    import yaml

    try:
        doc = yaml.safe_load(metadata.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError):
        return False
    info = doc.get("rosbag2_bagfile_information", {}) if isinstance(doc, dict) else {}
    custom = info.get("custom_data") if isinstance(info, dict) else None
    return isinstance(custom, dict) and custom.get(WRITTEN_BY_KEY) == WRITTEN_BY


def _npz_is_ours(path: Path) -> bool:
    """Action primitive models (``format`` hppf_apm) and fitted sequences (their keys)."""
    import numpy as np

    try:
        with np.load(path, allow_pickle=False) as z:
            files = set(z.files)
            if "format" in files:
                return str(z["format"]).startswith("hppf")
            return {"params", "errors", "sample_indices", "fps", "source_fps"} <= files
    except (OSError, ValueError, zipfile.BadZipFile, EOFError):
        return False


def written_by_us(path: PathLike) -> bool:
    """Whether ``path`` carries this package's mark (see the module docstring)."""
    path = Path(path)
    if path.is_dir():
        if (path / DIR_MARKER).is_file():
            return True
        return (path / "metadata.yaml").is_file() and _bag_is_ours(path / "metadata.yaml")
    if not path.is_file():
        return False
    suffix = path.suffix.lower()
    try:
        if suffix == ".json":
            doc = json.loads(path.read_text(encoding="utf-8"))
            return isinstance(doc, dict) and doc.get(WRITTEN_BY_KEY) == WRITTEN_BY
        if suffix == ".md":
            lines = path.read_text(encoding="utf-8").rstrip().splitlines()
            return bool(lines) and lines[-1].strip() == MARKDOWN_MARKER
    except (OSError, UnicodeDecodeError, ValueError):
        return False
    if suffix == ".npz":
        return _npz_is_ours(path)
    return False


def mark_directory(path: PathLike) -> None:
    """Add :data:`DIR_MARKER` to a directory written by this package by other means."""
    (Path(path) / DIR_MARKER).write_text(f"{WRITTEN_BY}\n", encoding="utf-8")


# ---- the check before the work -----------------------------------------------------


def _related(out: Path, source: Path) -> str | None:
    """How ``out`` collides with the input ``source`` (both resolved), or None."""
    if out == source:
        return "is"
    if source in out.parents:
        return "is inside"
    if out in source.parents:
        return "contains"
    return None


def check_output(path: PathLike, *, inputs: Iterable[PathLike] = (), force: bool = False,
                 what: str = "--out") -> Path:
    """Refuse an unsafe output before any work starts; returns ``path`` as a Path.

    ``what`` names the option in the message (``--out``, ``--json``, ``--report``);
    ``inputs`` are the command's input files or directories (a bag is a directory: the
    output may not be it, be inside it or contain it). An existing output is accepted only
    with ``force`` and only if :func:`written_by_us`.
    """
    out = Path(path)
    parent = out.absolute().parent
    if not parent.is_dir():
        raise OutputError(f"{what} {out}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise OutputError(f"{what} {out}: directory {parent} is not writable")
    resolved = out.resolve()
    for source in inputs:
        how = _related(resolved, Path(source).resolve())
        if how is not None:
            raise OutputError(f"{what} {out} {how} the input {source}: refusing to write "
                              f"over an input; choose another output path")
    if out.exists() or out.is_symlink():
        if not force:
            raise OutputError(f"{what} {out} exists already; pass --force to replace it")
        if not written_by_us(out):
            kind = "directory" if out.is_dir() else "file"
            raise OutputError(f"{what} {out}: refusing to replace a {kind} that hppf_ros did "
                              f"not write (no {WRITTEN_BY_KEY}: {WRITTEN_BY} mark), even with "
                              f"--force; remove it yourself or choose another path")
    return out


# ---- atomic writes -----------------------------------------------------------------


@contextmanager
def atomic_file(path: PathLike) -> Iterator[Path]:
    """A temporary sibling of ``path`` to write, which then replaces ``path`` at once.

    ``tmp`` is a new empty file in ``path``'s directory with the same suffix (writers such
    as ``numpy.savez`` append one otherwise). Readers see the old content or the new one,
    never half a file; on any exception ``tmp`` is removed and ``path`` is untouched.
    """
    path = Path(path)
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.partial-", suffix=path.suffix,
                                dir=path.absolute().parent)
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` through :func:`atomic_file`; returns ``path``."""
    with atomic_file(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def atomic_write_json(path: PathLike, doc: dict[str, Any], indent: int = 1) -> Path:
    """:func:`atomic_write_text` of ``doc`` marked with :func:`mark` (one trailing newline)."""
    return atomic_write_text(path, json.dumps(mark(doc), indent=indent) + "\n")


def markdown(text: str) -> str:
    """``text`` with :data:`MARKDOWN_MARKER` as its last line (see :func:`written_by_us`)."""
    return text.rstrip("\n") + "\n\n" + MARKDOWN_MARKER + "\n"


def replace_path(new: Path, final: Path, scratch: Path) -> None:
    """Move the complete ``new`` to ``final``; an existing ``final`` goes into ``scratch``.

    The old output disappears only after the new one is complete, and is then deleted
    with ``scratch``. ``new`` and ``scratch`` must be on ``final``'s file system.
    """
    if final.exists() or final.is_symlink():
        os.rename(final, scratch / f"{final.name}.replaced")
    os.rename(new, final)


class AtomicDirectory:
    """A directory that appears complete under its name, or not at all.

    ``with AtomicDirectory(path, force=...) as tmp:`` write into ``tmp``; on a normal exit
    the marker :data:`DIR_MARKER` is added and ``tmp`` is renamed to ``path`` (an existing
    ``path`` is checked by :func:`check_output` on entry and removed only after the new
    one is in place). On any exception ``tmp`` is removed and ``path`` is untouched.
    """

    def __init__(self, path: PathLike, *, force: bool = False,
                 inputs: Iterable[PathLike] = (), what: str = "--report") -> None:
        self.path = Path(path)
        self.force = force
        self.inputs = list(inputs)
        self.what = what
        self._scratch: Path | None = None

    def __enter__(self) -> Path:
        check_output(self.path, inputs=self.inputs, force=self.force, what=self.what)
        self._scratch = Path(tempfile.mkdtemp(prefix=f".{self.path.name}.partial-",
                                              dir=self.path.absolute().parent))
        built = self._scratch / self.path.name
        built.mkdir()
        return built

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        scratch, self._scratch = self._scratch, None
        assert scratch is not None
        try:
            if exc_type is None:
                built = scratch / self.path.name
                mark_directory(built)
                replace_path(built, self.path, scratch)
        finally:
            shutil.rmtree(scratch, ignore_errors=True)
