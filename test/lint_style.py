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

"""The project's lint settings, read from ruff.toml, for the ament lint tests.

ruff is the project's linter; ament_flake8 and ament_pep257 are what ``colcon test`` runs on
a ROS install. Their stock settings contradict ruff's in a few places (line length, which of
D212/D213 holds, imperative mood, quote preference, import-order style), so the ament tests
take those settings from ruff.toml instead of restating them: one source of truth.
"""

import tomllib
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
# The package's Python: what ``ament_flake8``/``ament_pep257`` would find from the package
# directory, minus the data-only resources tree.
LINT_PATHS = ["hppf_ros", "launch", "test", "setup.py", "msgs"]


def ruff_settings() -> dict:
    with open(REPO / "ruff.toml", "rb") as f:
        return tomllib.load(f)


def line_length() -> int:
    return int(ruff_settings().get("line-length", 88))


def ignored_docstring_codes() -> list[str]:
    """pydocstyle codes ruff.toml ignores project-wide (e.g. D213, D401)."""
    return [c for c in ruff_settings()["lint"].get("ignore", []) if c.startswith("D")]


# Where pydocstyle's checks misfire on text ruff accepts: D402 strips spaces before looking
# for "name(" in the summary, so "ordinals (gaps ...)" in ``ordinals`` counts as a signature;
# D403 wants the first word as str.capitalize() spells it, which flags CamelCase names such
# as "CameraInfo", while ruff's D403 only asks for an upper-case first letter.
PYDOCSTYLE_CONFLICTS = ["D402", "D403"]


def ruff_selects(prefix: str) -> bool:
    """Whether ruff.toml selects any rule of the code family ``prefix`` (e.g. "C4")."""
    selected = ruff_settings()["lint"].get("select", [])
    return any(prefix.startswith(s) or s.startswith(prefix) for s in selected)


def docstring_exempt_paths() -> list[str]:
    """Path globs of ruff.toml's per-file-ignores that switch docstring checks off."""
    per_file = ruff_settings()["lint"].get("per-file-ignores", {})
    return [glob for glob, codes in per_file.items() if "D" in codes]
