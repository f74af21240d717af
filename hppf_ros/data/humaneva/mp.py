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

"""Vicon subject measurement files (``S<k>.mp``): read, look up and write.

Format (humaneva.md 3.1): text, one ``$<Name> = <value>`` per line. The toolbox looks a
value up by *substring*, first match in file order (``readmp.m``), so :func:`mp_value`
does the same; the names it needs are :data:`MP_NAMES` (mm, except ``HeadOffset`` in
degrees). Unknown names (``Bodymass``, ``Height``, ...) are kept but never required.
"""

from __future__ import annotations

import re
from collections.abc import Mapping
from pathlib import Path

from hppf_ros.data.humaneva.errors import HumanEvaError

#: The ``.mp`` entries read by the toolbox's ``ComputeLimbParameters`` (humaneva.md 3.5).
MP_NAMES: tuple[str, ...] = (
    "LKneeWidth", "RKneeWidth", "LAnkleWidth", "RAnkleWidth",
    "LShoulderOffset", "RShoulderOffset", "LElbowWidth", "RElbowWidth",
    "LWristWidth", "RWristWidth", "HeadOffset",
)

# "$Name = value" with optional "$", any spacing; the value is the first token after "=".
_LINE = re.compile(r"^\s*\$?\s*([^\s=$]+)\s*=\s*(\S+)")


def read_mp(path: str | Path) -> dict[str, float]:
    """Read an ``.mp`` file into ``{name: value}`` in file order.

    Lines that are not ``$Name = number`` (comments, text values) are skipped, because
    real Vicon files carry entries the toolbox never reads.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="latin-1")
    except OSError as exc:
        raise HumanEvaError(f"{path}: cannot read the subject .mp file ({exc})") from exc
    values: dict[str, float] = {}
    for line in text.splitlines():
        m = _LINE.match(line)
        if m is None:
            continue
        try:
            number = float(m.group(2))
        except ValueError:
            continue
        values.setdefault(m.group(1), number)
    return values


def mp_value(values: Mapping[str, float], name: str, path: str | Path = "<mp>") -> float:
    """The first entry whose name contains ``name`` (the toolbox's substring rule).

    Raises :class:`HumanEvaError` naming ``path`` if nothing matches.
    """
    for key, value in values.items():
        if name in key:
            return float(value)
    raise HumanEvaError(
        f"{path}: no entry containing {name!r} (expected a line '${name} = <number>'; "
        f"has {sorted(values)})"
    )


def write_mp(path: str | Path, values: Mapping[str, float]) -> None:
    """Write ``values`` as ``$Name = value`` lines, the way Vicon writes subject files."""
    path = Path(path)
    lines = [f"${name} = {_format_number(float(v))}" for name, v in values.items()]
    path.write_text("\n".join(lines) + "\n", encoding="latin-1")


def _format_number(v: float) -> str:
    return str(int(v)) if v.is_integer() else repr(v)
