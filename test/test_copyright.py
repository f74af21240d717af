"""Copyright and license headers through ament_copyright (ROS package template test).

ament_copyright has no pip wheel, so this runs only on a real ROS install (rosdep installs
it as a test_depend); elsewhere the module is skipped at import.
"""

import pytest

ament_copyright_main = pytest.importorskip("ament_copyright.main")

from lint_style import LINT_PATHS, REPO  # noqa: E402


@pytest.mark.copyright
def test_copyright(monkeypatch):
    monkeypatch.chdir(REPO)
    rc = ament_copyright_main.main(argv=LINT_PATHS)
    assert rc == 0, "Found files without a copyright and license notice (listed above)"
