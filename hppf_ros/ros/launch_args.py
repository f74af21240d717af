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

"""The arguments of ``tracker.launch.py`` -> the nodes it starts, without ``launch``.

``launch`` / ``launch_ros`` have no pip wheel, so the decisions of the launch file (which
nodes, their parameters, remappings, namespace, the player's flags, ``use_sim_time`` for
every node) are made here, in plain Python a test runs anywhere; the launch file only turns
each ``NodeSpec`` into a ``launch_ros.actions.Node``. ``NodeSpec.command`` gives the same
node as a command line (``--ros-args``), which is how the pip-only set-up starts what the
launch file would: ``python -m hppf_ros.ros.launch_args bag:=BAG`` prints those commands.

Two modes: with ``bag`` the player replays it into the tracker (as before); with ``bag``
empty the tracker listens to live cameras (``cameras``, ``transport``, ``namespace``,
``remappings``). ``use_sim_time`` goes to every node (tracker, player, RViz); with a bag it
also makes the player publish ``/clock``. Without a bag, ``use_sim_time:=true`` expects
another ``/clock`` source (e.g. ``ros2 bag play --clock`` of a recorded rig).
"""

from __future__ import annotations

import dataclasses
import shlex
import sys
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from hppf_ros.errors import HppfError

PACKAGE = "hppf_ros"
TRACKER_NAME = "hppf_tracker"
PLAYER_NAME = "hppf_bag_player"
#: Topics of ``config/hppf.rviz`` are absolute under the tracker's default name.
RVIZ_TOPIC_PREFIX = f"/{TRACKER_NAME}/"
#: rviz_config's default names the shipped file in the package's share directory.
RVIZ_CONFIG = "config/hppf.rviz"
PARAMS_FILE = "config/tracker.yaml"

#: Every launch argument, its default and what it means (the launch file declares these).
ARGUMENTS: dict[str, tuple[str, str]] = {
    "bag": ("", "bag directory to replay (from hppf humaneva2bag); empty: live cameras"),
    "cameras": ("", "live cameras: YAML list of namespaces or image topics, e.g. "
                    "[/camera1/color/image_raw, /camera2/color/image_raw]; empty: the "
                    "params file's (by default every /<cam>/image_raw seen)"),
    "transport": ("", "YAML mapping camera -> raw|compressed, e.g. {camera2_color: compressed}"),
    "namespace": ("", "namespace of the tracker node (its ~/ outputs move with it)"),
    "remappings": ("", "tracker remappings 'from:=to' separated by spaces or commas"),
    "params_file": ("", "tracker parameters (default: the installed config/tracker.yaml)"),
    "use_sim_time": ("false", "every node follows /clock (with a bag the player publishes it)"),
    "rviz": ("false", "start RViz with rviz_config"),
    "rviz_config": ("", "RViz configuration (default: the installed config/hppf.rviz)"),
    "rate": ("1.0", "bag playback rate (> 0)"),
    "lockstep": ("true", "bag: wait for the tracker's answer after each frame set"),
    "loop": ("false", "bag: replay until shut down"),
}


class LaunchArgError(ValueError, HppfError):
    """A launch argument's value is unusable; the message names the argument."""


@dataclasses.dataclass(frozen=True)
class NodeSpec:
    """One node of the launch: what ``launch_ros.actions.Node`` takes, as plain data.

    ``parameters``: params-file paths and one dict of single values, in that order (later
    wins, as ROS 2 applies them); ``remappings``: ``(from, to)`` pairs.
    """

    package: str
    executable: str
    name: str
    namespace: str = ""
    arguments: tuple[str, ...] = ()
    parameters: tuple[str | dict[str, Any], ...] = ()
    remappings: tuple[tuple[str, str], ...] = ()

    def command(self, prefix: Sequence[str] | None = None) -> list[str]:
        """The node as a command line; ``prefix`` replaces ``ros2 run <package> <executable>``."""
        cmd = list(prefix) if prefix is not None else ["ros2", "run", self.package,
                                                       self.executable]
        cmd += list(self.arguments)
        cmd += ["--ros-args", "-r", f"__node:={self.name}"]
        if self.namespace:
            cmd += ["-r", f"__ns:={self.namespace}"]
        for p in self.parameters:
            if isinstance(p, str):
                cmd += ["--params-file", p]
            else:
                for key, value in p.items():
                    cmd += ["-p", f"{key}:={_yaml_value(value)}"]
        for src, dst in self.remappings:
            cmd += ["-r", f"{src}:={dst}"]
        return cmd


def _yaml_value(value: Any) -> str:
    """A parameter value in the ``-p name:=value`` syntax (YAML, one line)."""
    return yaml.safe_dump(value, default_flow_style=True, width=1 << 20).strip() \
        .removesuffix("...").strip()


def _flag(args: Mapping[str, str], key: str) -> bool:
    text = str(args[key]).strip().lower()
    if text in ("true", "1", "yes", "on"):
        return True
    if text in ("false", "0", "no", "off", ""):
        return False
    raise LaunchArgError(f"{key}: {args[key]!r} is not true or false")


def _yaml(args: Mapping[str, str], key: str, expected: type, example: str) -> Any:
    text = str(args[key]).strip()
    if not text:
        return expected()
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as err:
        raise LaunchArgError(f"{key}: {text!r} is not YAML ({str(err).splitlines()[0]}); "
                             f"expected e.g. {example}") from err
    if isinstance(value, str) and expected is list:
        value = [v for v in value.replace(",", " ").split() if v]
    if not isinstance(value, expected):
        raise LaunchArgError(f"{key}: {text!r} is not a YAML {expected.__name__}; "
                             f"expected e.g. {example}")
    return value


def _cameras(args: Mapping[str, str]) -> list[str]:
    from hppf_ros.ros.inputs import camera_inputs

    cameras = _yaml(args, "cameras", list, "[/camera1/color/image_raw, /camera2/color/image_raw]")
    if not all(isinstance(c, str) and c.strip() for c in cameras):
        raise LaunchArgError(f"cameras: {args['cameras']!r} holds an entry that is no topic "
                             f"or namespace")
    try:
        camera_inputs(cameras)  # the node's own reading of the entries
    except HppfError as err:
        raise LaunchArgError(str(err)) from err
    return [c.strip() for c in cameras]


def _transport(args: Mapping[str, str]) -> dict[str, str]:
    from hppf_ros.ros.inputs import TRANSPORTS

    mapping = _yaml(args, "transport", dict, "{camera2_color: compressed}")
    out = {}
    for cam, value in mapping.items():
        if str(value) not in TRANSPORTS:
            raise LaunchArgError(f"transport: camera {cam!r}: {value!r} is not one of "
                                 f"{sorted(TRANSPORTS)}")
        out[f"transport.{cam}"] = str(value)
    return out


def _remappings(args: Mapping[str, str]) -> list[tuple[str, str]]:
    pairs = []
    for item in str(args["remappings"]).replace(",", " ").split():
        src, sep, dst = item.partition(":=")
        if not sep or not src or not dst:
            raise LaunchArgError(f"remappings: {item!r} is not 'from:=to'")
        pairs.append((src, dst))
    return pairs


def _namespace(args: Mapping[str, str]) -> str:
    text = str(args["namespace"]).strip().strip("/")
    if not text:
        return ""
    if not all(part.replace("_", "a").isalnum() and not part[0].isdigit()
               for part in text.split("/")):
        raise LaunchArgError(f"namespace: {args['namespace']!r} is not a ROS namespace "
                             f"(letters, digits, '_' and '/')")
    return "/" + text


def _rate(args: Mapping[str, str]) -> float:
    try:
        rate = float(args["rate"])
    except ValueError:
        rate = float("nan")
    if not rate > 0:
        raise LaunchArgError(f"rate: {args['rate']!r} is not a number > 0")
    return rate


def share_dir() -> str:
    """The package's share directory: the installed one, else this source tree's root.

    On a colcon install ``config/`` is in ``share/hppf_ros``; on the pip-only (editable)
    set-up it is beside the ``hppf_ros`` package.
    """
    try:
        from ament_index_python.packages import get_package_share_directory

        return get_package_share_directory(PACKAGE)
    except (ImportError, LookupError, OSError):  # not installed, or no ament index at all
        return str(Path(__file__).resolve().parents[2])


def rviz_topics(config: str) -> list[str]:
    """The tracker topics an RViz configuration displays (``Value: /hppf_tracker/...``).

    ROS 2 remaps whole names only, so moving the tracker into a namespace needs one
    remapping per displayed topic; a file that cannot be read gives none.
    """
    try:
        text = Path(config).read_text()
    except OSError:
        return []
    found = []
    for line in text.splitlines():
        key, _, value = line.strip().partition(":")
        value = value.strip()
        if key == "Value" and value.startswith(RVIZ_TOPIC_PREFIX) and value not in found:
            found.append(value)
    return found


def plan(given: Mapping[str, str], share_dir: str) -> list[NodeSpec]:
    """The nodes ``tracker.launch.py`` starts for launch arguments ``given`` (strings).

    ``share_dir``: the package's installed share directory (defaults of ``params_file``
    and ``rviz_config``). Missing arguments take their ``ARGUMENTS`` default; an unknown
    one or an unusable value is a ``LaunchArgError`` naming it.
    """
    if unknown := sorted(set(given) - ARGUMENTS.keys()):
        raise LaunchArgError(f"{unknown[0]}: no such launch argument (known: "
                             f"{', '.join(ARGUMENTS)})")
    args = {key: str(given.get(key, default)) for key, (default, _) in ARGUMENTS.items()}
    sim_time = _flag(args, "use_sim_time")
    bag = args["bag"].strip()
    namespace = _namespace(args)
    cameras = _cameras(args)
    if bag and namespace and not cameras:
        raise LaunchArgError("namespace: with a bag the tracker finds the bag's cameras as "
                             "/<cam>/image_raw only in the root namespace; give cameras:= "
                             "their absolute image topics (e.g. [/C1/image_raw, /C2/image_raw]) "
                             "or leave namespace empty")
    overrides: dict[str, Any] = {"use_sim_time": sim_time}
    if cameras:
        overrides["cameras"] = cameras
    overrides.update(_transport(args))
    params_file = args["params_file"].strip() or f"{share_dir}/{PARAMS_FILE}"
    tracker = NodeSpec(PACKAGE, "tracker_node", TRACKER_NAME, namespace,
                       parameters=(params_file, overrides), remappings=tuple(_remappings(args)))
    nodes = [tracker]
    joints = f"{namespace}/{TRACKER_NAME}/joints"
    if bag:
        argv = [bag, "--rate", repr(_rate(args))]
        if sim_time:
            argv.append("--clock")
        if _flag(args, "lockstep"):
            argv += ["--lockstep", "--lockstep-topic", joints]
        if _flag(args, "loop"):
            argv.append("--loop")
        nodes.append(NodeSpec(PACKAGE, "bag_player", PLAYER_NAME, arguments=tuple(argv),
                              parameters=({"use_sim_time": sim_time},)))
    else:
        for key in ("rate", "lockstep", "loop"):
            if args[key] != ARGUMENTS[key][0]:
                raise LaunchArgError(f"{key}: only with a bag (bag:=...); live cameras run "
                                     f"at their own rate")
    if _flag(args, "rviz"):
        config = args["rviz_config"].strip() or f"{share_dir}/{RVIZ_CONFIG}"
        moved = tuple((t, namespace + t) for t in rviz_topics(config)) if namespace else ()
        nodes.append(NodeSpec("rviz2", "rviz2", "rviz2", arguments=("-d", config),
                              parameters=({"use_sim_time": sim_time},), remappings=moved))
    return nodes


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hppf_ros.ros.launch_args [name:=value ...]``: the launch's commands.

    Prints one shell command per node, what ``ros2 launch hppf_ros tracker.launch.py`` with
    the same arguments starts, for a set-up without ``launch``. Exit 2 on a bad argument.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    given = {}
    try:
        for item in argv:
            key, sep, value = item.partition(":=")
            if not sep:
                raise LaunchArgError(f"{item}: expected name:=value")
            given[key] = value
        nodes = plan(given, share_dir())
    except HppfError as err:
        print(f"launch_args: error: {err}", file=sys.stderr)
        return 2
    for node in nodes:
        print(shlex.join(node.command()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
