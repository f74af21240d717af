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

"""HumanEva ``.cal`` calibration files: the 22 raw numbers, read and written like the toolbox.

The file is what the official toolbox reads with MATLAB ``fscanf('%f')`` (``ReadSpicaCalib.m``)
and writes as ``"%f "`` plus a newline per number (``WriteSpicaCalib.m``): focal lengths,
principal point, skew, five distortion coefficients, the world->camera rotation (row-major) and
the translation in **millimetres**. ``CalData`` keeps those numbers exactly as in the file (no
unit conversion, no orthonormalisation) so that a file round trip is lossless;
``Camera.from_cal`` does the toolbox's interpretation and the mm -> m conversion.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import os
from pathlib import Path

import numpy as np

from hppf_ros.errors import HppfError

__all__ = ["CAL_NUMBERS", "CalData", "CalibrationError", "read_cal", "write_cal"]

log = logging.getLogger(__name__)

#: How many numbers a ``.cal`` file holds: fc(2) cc(2) alpha_c(1) kc(5) R(9) T(3).
CAL_NUMBERS = 22


class CalibrationError(ValueError, HppfError):
    """A calibration (``.cal`` file, CameraInfo, camera parameters) is malformed.

    The message names the file or field and says what was expected and what was found.
    """


def _frozen_array(value: object, shape: tuple[int, ...], what: str) -> np.ndarray:
    """A read-only float64 copy of ``value`` with the given shape, or CalibrationError."""
    try:
        arr = np.array(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise CalibrationError(f"{what}: expected numbers of shape {shape}, got {value!r}") from exc
    if arr.shape != shape:
        raise CalibrationError(f"{what}: expected shape {shape}, got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise CalibrationError(f"{what}: expected finite numbers, got {arr.tolist()}")
    arr.flags.writeable = False
    return arr


@dataclasses.dataclass(frozen=True, eq=False)
class CalData:
    """The 22 numbers of a HumanEva ``.cal`` file, in file order and file units.

    ``fc`` (2,) focal lengths px; ``cc`` (2,) principal point px; ``alpha_c`` Bouguet skew
    (dimensionless); ``kc`` (5,) k1, k2, p1, p2, k3; ``R`` (3, 3) world->camera rotation as
    written (row-major, not orthonormalised); ``T`` (3,) world->camera translation in **mm**.
    ``source`` names where the numbers came from (for error messages); it is not compared.
    """

    fc: np.ndarray
    cc: np.ndarray
    alpha_c: float
    kc: np.ndarray
    R: np.ndarray
    T: np.ndarray
    source: str = dataclasses.field(default="", compare=False)

    def __post_init__(self) -> None:
        where = self.source or "calibration"
        object.__setattr__(self, "fc", _frozen_array(self.fc, (2,), f"{where}: fc"))
        object.__setattr__(self, "cc", _frozen_array(self.cc, (2,), f"{where}: cc"))
        object.__setattr__(self, "kc", _frozen_array(self.kc, (5,), f"{where}: kc"))
        object.__setattr__(self, "R", _frozen_array(self.R, (3, 3), f"{where}: R"))
        object.__setattr__(self, "T", _frozen_array(self.T, (3,), f"{where}: T"))
        alpha = float(self.alpha_c)
        if not math.isfinite(alpha):
            raise CalibrationError(f"{where}: alpha_c must be finite, got {alpha}")
        object.__setattr__(self, "alpha_c", alpha)

    def as_vector(self) -> np.ndarray:
        """The 22 numbers in file order (fc, cc, alpha_c, kc, R row-major, T mm)."""
        return np.concatenate(
            [self.fc, self.cc, [self.alpha_c], self.kc, self.R.ravel(), self.T]
        )

    @classmethod
    def from_vector(cls, numbers: object, source: str = "") -> CalData:
        """Build from the 22 numbers in file order."""
        v = np.asarray(numbers, dtype=np.float64).ravel()
        if v.size != CAL_NUMBERS:
            raise CalibrationError(
                f"{source or 'calibration'}: expected {CAL_NUMBERS} numbers, got {v.size}"
            )
        return cls(
            fc=v[0:2], cc=v[2:4], alpha_c=float(v[4]), kc=v[5:10],
            R=v[10:19].reshape(3, 3), T=v[19:22], source=source,
        )

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CalData):
            return NotImplemented
        return bool(np.array_equal(self.as_vector(), other.as_vector()))

    def __hash__(self) -> int:
        return hash(self.as_vector().tobytes())


def read_cal(path: str | os.PathLike[str]) -> CalData:
    """Read a ``.cal`` file as the toolbox does: a whitespace token stream, first 22 floats.

    Line structure (one number per line, several per line, CRLF) is irrelevant, as with
    ``fscanf``. Fewer than 22 numbers, a non-numeric or non-finite token among them raise
    ``CalibrationError`` naming the file; extra tokens are ignored with a logged warning.
    """
    p = Path(path)
    try:
        text = p.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise CalibrationError(f"{p}: not a text .cal file ({exc})") from exc
    tokens = text.split()
    if len(tokens) < CAL_NUMBERS:
        raise CalibrationError(
            f"{p}: expected {CAL_NUMBERS} numbers (fc, cc, alpha_c, kc, R, T), "
            f"found only {len(tokens)} tokens"
        )
    numbers = []
    for i, tok in enumerate(tokens[:CAL_NUMBERS]):
        try:
            x = float(tok)
        except ValueError:
            raise CalibrationError(
                f"{p}: number {i + 1} of {CAL_NUMBERS} is not numeric: {tok!r}"
            ) from None
        if not math.isfinite(x):
            raise CalibrationError(f"{p}: number {i + 1} of {CAL_NUMBERS} is not finite: {tok!r}")
        numbers.append(x)
    if len(tokens) > CAL_NUMBERS:
        log.warning(
            "%s: %d tokens after the %d calibration numbers ignored (first: %r)",
            p, len(tokens) - CAL_NUMBERS, CAL_NUMBERS, tokens[CAL_NUMBERS],
        )
    return CalData.from_vector(numbers, source=str(p))


def write_cal(path: str | os.PathLike[str], cal: CalData) -> None:
    """Write ``cal`` in the official writer's format: ``"%f "`` plus a newline per number.

    Six decimals, as ``WriteSpicaCalib.m``; the file is written next to the target and renamed
    into place so a failed write never leaves a truncated calibration behind.
    """
    p = Path(path)
    text = "".join(f"{x:f} \n" for x in cal.as_vector())
    tmp = p.with_name(p.name + ".tmp")
    try:
        with open(tmp, "w", encoding="ascii", newline="\n") as f:
            f.write(text)
        os.replace(tmp, p)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise
