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

"""Build the interface packages of msgs/ into the venv that runs this script (``make msgs``).

``tf2_msgs`` and ``hri_msgs`` have no pip wheels, so the Python-only path builds them here
with colcon and the pip rosidl toolchain. Only what the environment lacks is built: a
package that already imports from somewhere else (a sourced ROS install) is left alone, so
a real ROS keeps its own packages. The result is installed under ``<venv>/ros_msgs/install``
and made visible without sourcing anything:

- ``<site-packages>/hppf_ros_msgs.pth`` adds the install's Python path;
- every built shared library is symlinked into ``<venv>/lib``, the directory the pip ROS
  wheels keep their own libraries in and that their bootstrapper (``ros_wheels_bootstrapper``,
  run from a ``.pth`` at interpreter start) puts on the loader path. The typesupport
  libraries are loaded by name at run time (dlopen), so an rpath would not be enough.

This script does not import hppf_ros: it runs before the package matters and must not
depend on it. Bad set-ups end with one line naming what is missing and exit status 2.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import sysconfig
import time
from pathlib import Path

MSGS = Path(__file__).resolve().parent
FIXUPS = MSGS / "cmake" / "pip_wheel_fixups.cmake"
PTH_NAME = "hppf_ros_msgs.pth"


class BuildError(Exception):
    """A set-up problem the user can fix; the message names it."""


def interface_packages(msgs: Path = MSGS) -> list[str]:
    """The package directories under msgs/ (a directory with a package.xml is one)."""
    return sorted(p.parent.name for p in msgs.glob("*/package.xml"))


def venv_paths(prefix: Path) -> tuple[Path, Path, Path]:
    """(install base, its site-packages, the venv's site-packages) for a venv prefix."""
    version = f"python{sys.version_info.major}.{sys.version_info.minor}"
    install = prefix / "ros_msgs" / "install"
    site = Path("lib") / version / "site-packages"
    return install, install / site, prefix / site


def provider(package: str, python: str) -> Path | None:
    """Where ``<package>.msg`` imports from for ``python``, or None if it does not import.

    Probed in a fresh interpreter so the answer is what a console script of the venv sees.
    """
    probe = f"import {package}.msg, pathlib; print(pathlib.Path({package}.__file__).resolve())"
    out = subprocess.run([python, "-c", probe], capture_output=True, text=True, timeout=120)
    if out.returncode != 0:
        return None
    return Path(out.stdout.strip().splitlines()[-1])


def to_build(packages: list[str], python: str, install: Path) -> tuple[list[str], dict]:
    """Split ``packages`` into the ones to build and {package: path} of those provided.

    A package importable from our own install is rebuilt (colcon is incremental); one
    importable from anywhere else belongs to that environment and is not built.
    """
    build, provided = [], {}
    for package in packages:
        where = provider(package, python)
        if where is None or where.is_relative_to(install.resolve()):
            build.append(package)
        else:
            provided[package] = where
    return build, provided


def check_toolchain(prefix: Path) -> dict[str, str]:
    """The CMake definitions the build needs; BuildError naming what is missing."""
    for tool in ("cmake", "c++"):
        if shutil.which(tool) is None:
            raise BuildError(f"'{tool}' is not on PATH (the message packages are compiled)")
    for share in ("ament_cmake", "rosidl_default_generators", "python_cmake_module"):
        if not (prefix / "share" / share).is_dir():
            raise BuildError(f"{share} is not installed in {prefix} "
                             "(pip install -r msgs/requirements.txt -c constraints.txt)")
    python_include = Path(sysconfig.get_paths()["include"])
    if not (python_include / "Python.h").is_file():
        raise BuildError(f"Python headers missing: no Python.h in {python_include}")
    try:
        import numpy
    except ImportError as exc:
        raise BuildError(f"numpy is not installed in {prefix}") from exc
    return {
        "Python3_EXECUTABLE": str(prefix / "bin" / "python"),
        "BUILD_TESTING": "OFF",
        "CMAKE_PROJECT_INCLUDE": str(FIXUPS),
        "HPPF_PYTHON_INCLUDE_DIR": str(python_include),
        "HPPF_NUMPY_INCLUDE_DIR": numpy.get_include(),
    }


def colcon_build(packages: list[str], prefix: Path, definitions: dict[str, str]) -> None:
    """Run colcon build of ``packages`` (directories under msgs/) into <prefix>/ros_msgs.

    Only those directories are crawled, never the repository root (whose package.xml is
    hppf_ros itself); the environment sees the venv as its only ROS prefix.
    """
    base = prefix / "ros_msgs"
    env = {k: v for k, v in os.environ.items()
           if k not in ("AMENT_PREFIX_PATH", "COLCON_PREFIX_PATH", "CMAKE_PREFIX_PATH")}
    env["PATH"] = f"{prefix / 'bin'}{os.pathsep}{env.get('PATH', '')}"
    env["CMAKE_PREFIX_PATH"] = str(prefix)
    env["AMENT_PREFIX_PATH"] = str(prefix)  # rosidl finds its typesupports in the ament index
    env["COLCON_HOME"] = str(base / "colcon_home")  # no user-level colcon defaults
    cmd = [str(prefix / "bin" / "colcon"), "--log-base", str(base / "log"), "build",
           "--base-paths", *(str(MSGS / p) for p in packages),
           "--build-base", str(base / "build"), "--install-base", str(base / "install"),
           "--merge-install", "--event-handlers", "console_direct-", "summary+",
           "--cmake-args", *(f"-D{k}={v}" for k, v in definitions.items())]
    out = subprocess.run(cmd, env=env, cwd=base.parent, text=True,
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    if out.returncode != 0:
        sys.stderr.write(out.stdout)
        raise BuildError(f"colcon build of {', '.join(packages)} failed "
                         f"(logs in {base / 'log'})")


def link_into_venv(prefix: Path) -> list[Path]:
    """Make the install importable and its libraries loadable; returns the links made.

    Links of ours whose target is gone (a removed package) are dropped.
    """
    install, install_site, venv_site = venv_paths(prefix)
    (venv_site / PTH_NAME).write_text(f"{install_site}\n")
    lib = prefix / "lib"
    ours = (install / "lib").resolve()
    for link in lib.glob("*.so"):
        if link.is_symlink() and not link.exists() \
                and Path(os.readlink(link)).parent.resolve() == ours:
            link.unlink()
    made = []
    for library in sorted((install / "lib").glob("*.so")):
        link = lib / library.name
        if link.is_symlink() or not link.exists():
            if link.is_symlink():
                link.unlink()
            link.symlink_to(os.path.relpath(library, lib))
            made.append(link)
        # A real file of that name belongs to a wheel: never replaced.
    return made


def main(argv: list[str] | None = None) -> int:
    """Build what is missing, link it into the venv, print one line per package."""
    del argv  # no options: the venv is the interpreter's own
    prefix = Path(sys.prefix)
    install, _, _ = venv_paths(prefix)
    try:
        if sys.prefix == sys.base_prefix:
            raise BuildError(f"run it with a virtual environment's python, not {sys.executable}")
        packages = interface_packages()
        build, provided = to_build(packages, sys.executable, install)
        for package, where in provided.items():
            print(f"msgs: {package} comes from {where}; not built")
        if build:
            start = time.monotonic()
            colcon_build(build, prefix, check_toolchain(prefix))
            link_into_venv(prefix)
            missing = [p for p in build if provider(p, sys.executable) is None]
            if missing:
                raise BuildError(f"built but not importable: {', '.join(missing)}")
            print(f"msgs: built {', '.join(build)} into {install} "
                  f"in {time.monotonic() - start:.1f} s")
    except BuildError as exc:
        print(f"msgs/build.py: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
