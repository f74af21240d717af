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

"""flake8 through ament_flake8, as the ROS package template runs it, in the project's style.

ament_flake8's own configuration file is kept (its checks, plugins and ignores) and adapted
only where it contradicts the project's ruff style, which is the source of truth:

- line length and docstring codes come from ruff.toml (100 columns; D401/D213/... ignored);
- flake8-quotes (single quotes preferred) is off: the code base uses double quotes;
- flake8-import-order's Google style is off: ruff's isort rules (``I``) own import order;
- flake8-builtins (A) and flake8-comprehensions (C4) run only if ruff.toml selects them;
- pycodestyle checks that stable ruff does not implement are off: continuation-line
  indentation (E12x, E131) and W391; E203 contradicts ruff's and black's slice spacing;
- D402 and D403 are off: pydocstyle misfires on text ruff accepts (see lint_style).
"""

import configparser
from pathlib import Path

import ament_flake8.main
import pytest
from ament_flake8.main import main_with_errors
from lint_style import (
    LINT_PATHS,
    PYDOCSTYLE_CONFLICTS,
    REPO,
    docstring_exempt_paths,
    ignored_docstring_codes,
    line_length,
    ruff_selects,
)

CONFLICTING_CODES = ["Q0", "I100", "I101", "I201", "I202", "E12", "E131", "E203", "W391"]
PLUGIN_FAMILIES = ["A", "C4"]  # flake8-builtins, flake8-comprehensions


def write_project_config(path: Path) -> Path:
    """ament_flake8's shipped configuration with the project's deviations applied."""
    shipped = Path(ament_flake8.main.__file__).parent / "configuration" / "ament_flake8.ini"
    config = configparser.ConfigParser()
    assert config.read(shipped), f"ament_flake8 configuration missing: {shipped}"
    section = config["flake8"]
    codes = [c.strip() for c in section.get("extend-ignore", "").split(",") if c.strip()]
    codes += ignored_docstring_codes() + PYDOCSTYLE_CONFLICTS + CONFLICTING_CODES
    codes += [family for family in PLUGIN_FAMILIES if not ruff_selects(family)]
    section["extend-ignore"] = ",".join(dict.fromkeys(codes))
    section["max-line-length"] = str(line_length())
    section["per-file-ignores"] = "".join(
        f"\n{REPO / glob}:D" for glob in docstring_exempt_paths()
    )
    with open(path, "w") as f:
        config.write(f)
    return path


@pytest.mark.flake8
def test_flake8(tmp_path, monkeypatch):
    monkeypatch.chdir(REPO)
    config = write_project_config(tmp_path / "flake8.ini")
    rc, errors = main_with_errors(argv=["--config", str(config), *LINT_PATHS])
    assert rc == 0, f"Found {len(errors)} code style errors / warnings:\n" + "\n".join(errors)


def test_flake8_configuration_still_catches_errors(tmp_path, monkeypatch):
    # The adapted configuration must not silence what it is for: long lines, unused
    # imports, pydocstyle errors outside the tests; and the 100-column limit is the real one.
    monkeypatch.chdir(tmp_path)
    config = write_project_config(tmp_path / "flake8.ini")
    bad = tmp_path / "bad.py"
    bad.write_text(
        '"""Module."""\n\nimport os\n\n\ndef f():\n    """  Padded docstring."""\n'
        f"    return {'1' * (line_length() - 11)}\n"
        f"\n\ndef g():\n    return {'2' * (line_length() - 11 + 1)}\n"
    )
    rc, errors = main_with_errors(argv=["--config", str(config), str(bad)])
    codes = sorted(e.split(" ")[1] for e in errors)
    assert rc == 1
    assert codes == ["D210", "E501", "F401"], errors
