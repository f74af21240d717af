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

"""The package builds with colcon and is found the way ``ros2 run`` finds packages.

One real ``colcon build`` into a temporary workspace per test session (module fixture); the
installed tree is then checked against what ament_index_python and ros2run expect
(ros-conventions.md sections 2.2-2.5), and package.xml against the issue's dependencies.
"""

import json
import os
import re
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
VENV_BIN = Path(sys.executable).parent
PKG = "hppf_ros"
# The console scripts setup.py declares (read from its source, so a new one is checked too).
CONSOLE_SCRIPTS = sorted(
    re.findall(r'"(\w+) = hppf_ros[\w.]*:main"', (REPO / "setup.py").read_text())
)
assert {"hppf", "tracker_node", "bag_player"} <= set(CONSOLE_SCRIPTS)
# Added to the temporary copies of config/ and launch/ so the install rules are exercised
# even while the repository's directories are still empty.
PROBES = {"config": "zz_packaging_probe.yaml", "launch": "zz_packaging_probe.launch.py"}


def repo_files(subdir: str) -> list[str]:
    return sorted(p.name for p in (REPO / subdir).iterdir() if p.is_file())


@pytest.fixture(scope="module")
def workspace(tmp_path_factory):
    """A colcon workspace with the package in src/, built once; returns its root."""
    ws = tmp_path_factory.mktemp("colcon_ws")
    src = ws / "src" / PKG
    src.mkdir(parents=True)
    for name in ("package.xml", "setup.py", "setup.cfg", "resource", PKG):
        (src / name).symlink_to(REPO / name)
    for subdir, probe in PROBES.items():
        shutil.copytree(REPO / subdir, src / subdir)
        (src / subdir / probe).write_text("# packaging test probe\n")
    env = dict(os.environ)
    env["PATH"] = f"{VENV_BIN}{os.pathsep}{env.get('PATH', '')}"
    env["COLCON_HOME"] = str(ws / ".colcon_home")  # no user-level colcon defaults
    for var in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH", "PYTHONPATH"):
        env.pop(var, None)
    build = subprocess.run(
        [str(VENV_BIN / "colcon"), "build", "--base-paths", "src"],
        cwd=ws, env=env, capture_output=True, text=True, timeout=300,
    )
    assert build.returncode == 0, f"colcon build failed:\n{build.stdout}\n{build.stderr}"
    return ws


@pytest.fixture(scope="module")
def prefix(workspace) -> Path:
    return workspace / "install" / PKG


@pytest.fixture(scope="module")
def run_env(workspace) -> dict[str, str]:
    """The environment of a shell that sourced install/setup.bash, plus the venv prefix on
    AMENT_PREFIX_PATH (the venv holds the index of the pip ROS wheels)."""
    base = {k: v for k, v in os.environ.items() if k not in ("AMENT_PREFIX_PATH", "PYTHONPATH")}
    base["PATH"] = f"{VENV_BIN}{os.pathsep}{base.get('PATH', '')}"
    dump = subprocess.run(
        ["bash", "-c", f"source '{workspace}/install/setup.bash' && env -0"],
        env=base, capture_output=True, text=True, check=True, timeout=60,
    )
    env = dict(line.split("=", 1) for line in dump.stdout.split("\0") if "=" in line)
    env["AMENT_PREFIX_PATH"] += f"{os.pathsep}{sys.prefix}"
    return env


def ros2run_executables(prefix: Path, package: str) -> list[Path]:
    """Executables under <prefix>/lib/<package>, as ros2run's get_executable_paths lists them."""
    found = []
    for dirpath, dirnames, filenames in os.walk(prefix / "lib" / package):
        dirnames[:] = [d for d in dirnames if not d.startswith(".")]
        for name in filenames:
            path = Path(dirpath) / name
            if os.access(path, os.X_OK):
                found.append(path)
    return found


def test_install_has_ament_index_marker_and_manifest(prefix):
    assert (prefix / "share/ament_index/resource_index/packages" / PKG).is_file()
    installed = prefix / "share" / PKG / "package.xml"
    assert installed.read_bytes() == (REPO / "package.xml").read_bytes()


@pytest.mark.parametrize("subdir", sorted(PROBES))
def test_install_ships_every_config_and_launch_file(prefix, subdir):
    installed = sorted(p.name for p in (prefix / "share" / PKG / subdir).iterdir())
    # config/ also gets the Fast DDS profile that lives with the package's resources
    extra = ["fastdds_profile.xml"] if subdir == "config" else []
    assert installed == sorted([*repo_files(subdir), PROBES[subdir], *extra])


def test_console_scripts_land_where_ros2_run_looks(prefix):
    for script in CONSOLE_SCRIPTS:
        path = prefix / "lib" / PKG / script
        assert path.is_file() and os.access(path, os.X_OK)
        assert not (prefix / "bin" / script).exists()  # setup.cfg redirects away from bin/


def test_colcon_installs_no_pip_ros_wheels(prefix):
    site = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}"
    contents = sorted(p.name for p in (site / "site-packages").iterdir())
    assert contents[0] == PKG and len(contents) == 2, contents
    egg_info = site / "site-packages" / contents[1]
    assert egg_info.name.startswith(f"{PKG}-") and egg_info.name.endswith(".egg-info")
    requires = (egg_info / "requires.txt").read_text().split()
    assert not [r for r in requires if r.startswith("ros-") or r.startswith("rclpy")], requires
    # Nothing but this package's own prefix was created in the install space.
    packages = {p.name for p in prefix.parent.iterdir() if p.is_dir()}
    assert packages == {PKG}


def test_ament_index_resolves_to_the_install(prefix, run_env):
    probe = (
        "import json, hppf_ros\n"
        "from ament_index_python.packages import get_package_prefix,"
        " get_package_share_directory\n"
        "print(json.dumps({'prefix': get_package_prefix('hppf_ros'),"
        " 'share': get_package_share_directory('hppf_ros'),"
        " 'rclpy_prefix': get_package_prefix('rclpy'),"
        " 'module': hppf_ros.__file__}))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", probe], env=run_env, cwd=prefix,
        capture_output=True, text=True, timeout=60,
    )
    assert out.returncode == 0, out.stderr
    found = json.loads(out.stdout)
    assert Path(found["prefix"]) == prefix
    assert Path(found["share"]) == prefix / "share" / PKG
    assert Path(found["rclpy_prefix"]) == Path(sys.prefix)  # the wheels' index still found
    assert Path(found["module"]).is_relative_to(prefix)  # the installed copy, not the repo


def test_installed_hppf_runs_like_ros2_run(prefix, run_env):
    executables = ros2run_executables(prefix, PKG)
    assert sorted(p.name for p in executables) == sorted(CONSOLE_SCRIPTS)
    matches = [p for p in executables if p.name == "hppf"]
    assert len(matches) == 1
    out = subprocess.run(
        [str(matches[0]), "--help"], env=run_env, cwd=prefix,
        capture_output=True, text=True, timeout=120,
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.startswith("usage: hppf")


def test_installed_metadata_matches_package_xml(prefix):
    manifest = ET.parse(REPO / "package.xml").getroot()
    site = next((prefix / "lib").glob("python3.*/site-packages"))
    pkg_info = next(site.glob(f"{PKG}-*.egg-info")) / "PKG-INFO"
    fields = dict(
        line.split(": ", 1) for line in pkg_info.read_text().splitlines() if ": " in line
    )
    assert fields["Name"] == manifest.findtext("name")
    assert fields["Version"] == manifest.findtext("version")


# --- package.xml (no build needed) ------------------------------------------------------

EXEC_DEPENDS = {
    "rclpy", "sensor_msgs", "geometry_msgs", "visualization_msgs", "std_msgs",
    "diagnostic_msgs", "rosgraph_msgs", "python3-numpy", "python3-opencv", "python3-scipy",
    "python3-sklearn", "python3-rosbags-pip",
}
TEST_DEPENDS = {"ament_flake8", "ament_pep257", "ament_copyright", "python3-pytest"}


def test_package_xml_is_format_3_ament_python_with_the_dependencies():
    text = (REPO / "package.xml").read_text()
    assert "package_format3.xsd" in text  # the schema reference of REP-149 format 3
    root = ET.fromstring(text)
    assert root.tag == "package" and root.get("format") == "3"
    assert root.findtext("name") == PKG
    assert (REPO / "resource" / PKG).is_file()  # the marker file named after the package
    assert root.findtext("export/build_type") == "ament_python"
    exec_depends = {e.text for e in root.findall("exec_depend")}
    assert EXEC_DEPENDS <= exec_depends, EXEC_DEPENDS - exec_depends
    test_depends = {e.text for e in root.findall("test_depend")}
    assert TEST_DEPENDS <= test_depends, TEST_DEPENDS - test_depends
    for tag in ("description", "maintainer", "license", "version"):
        assert (root.findtext(tag) or "").strip(), f"package.xml: <{tag}> is empty"
    assert root.find("maintainer").get("email")
