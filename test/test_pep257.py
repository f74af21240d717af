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

"""Docstrings through ament_pep257, as the ROS package template runs it, in the project's style.

ament_pep257's "ament" convention ignores D212 and so enforces D213 (summary on the second
line); ruff.toml does the opposite (D213 ignored, D212 in force), and the code base follows
ruff. So the ament ignore list is kept except D212, and ruff.toml's docstring ignores and
per-file exemptions (tests) are added, plus the pydocstyle misfires listed in lint_style.
"""

import pytest
from ament_pep257.main import _ament_ignore, main
from lint_style import (
    LINT_PATHS,
    PYDOCSTYLE_CONFLICTS,
    REPO,
    docstring_exempt_paths,
    ignored_docstring_codes,
)


def project_ignores() -> list[str]:
    codes = [c for c in _ament_ignore if c != "D212"]
    return list(dict.fromkeys(codes + ignored_docstring_codes() + PYDOCSTYLE_CONFLICTS))


def exempt_files() -> list[str]:
    return sorted(str(p) for glob in docstring_exempt_paths() for p in REPO.glob(glob))


@pytest.mark.pep257
def test_pep257(monkeypatch):
    monkeypatch.chdir(REPO)
    argv = ["--ignore", *project_ignores(), "--exclude", *exempt_files(), "--", *LINT_PATHS]
    rc = main(argv=argv)
    assert rc == 0, "Found code style errors / warnings (listed on stderr above)"


def test_pep257_configuration_still_catches_errors(tmp_path, capsys):
    bad = tmp_path / "bad.py"
    bad.write_text(
        '"""\nSummary on the second line (D213 style, which ruff.toml rejects).\n\nMore.\n"""\n\n\n'
        'def f():\n    """No blank line after the summary.\n    Description."""\n'
    )
    good = tmp_path / "good.py"
    good.write_text('"""CameraInfo fields, like ``ordinals (gaps stay gaps)``."""\n')
    assert main(argv=["--ignore", *project_ignores(), "--", str(good)]) == 0
    capsys.readouterr()
    assert main(argv=["--ignore", *project_ignores(), "--", str(bad)]) == 1
    codes = sorted({line.split(": ")[1] for line in capsys.readouterr().err.splitlines()[:-1]})
    assert codes == ["D205", "D209", "D212"], codes
