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

"""Which Fast DDS configuration the package's processes run with, chosen before ``rclpy.init``.

Why: Fast DDS's default shared-memory segment (512 KB) cannot hold one 656x490 rgb8 image
(964 KB), so with no set-up every image goes over fragmented UDP and, between two local
processes, practically none arrives whole: the node sees the cameras' ``camera_info`` but
never an image. The shipped profile (``resources/fastdds_profile.xml``) gives the
shared-memory transport a segment large enough for four such images per frame set.

Fast DDS reads ``FASTDDS_DEFAULT_PROFILES_FILE`` when the process creates its first
participant, so setting it in the process's own environment before ``rclpy.init`` is
enough: nobody has to export anything. The tracker node takes a profile of its own with a
smaller segment and readers that free a message's buffer once it is taken
(:data:`PROFILE_FILES`, :data:`PROFILE_VARIABLES`). The user's own configuration always
wins: any profile variable, a builtin-transport choice, a ``DEFAULT_FASTDDS_PROFILES.xml``
in the working directory (which Fast DDS loads by itself), or another RMW than Fast DDS
leaves the environment as it is.

A process that applied the shipped profile marks it (:data:`SHIPPED_MARK`), so its child
processes (``hppf demo`` starts the node and the player) report the profile as the
shipped one rather than as a user's.
"""

from __future__ import annotations

import dataclasses
import os
from collections.abc import Mapping, MutableMapping
from importlib import resources
from pathlib import Path

#: The variable Fast DDS (2.x and 3.x) reads the XML profiles file from.
PROFILE_VARIABLE = "FASTDDS_DEFAULT_PROFILES_FILE"
#: Set next to :data:`PROFILE_VARIABLE` when this module put the shipped profile there.
SHIPPED_MARK = "HPPF_DDS_SHIPPED_PROFILE"
#: Variables by which a user configures Fast DDS's transports or profiles themselves.
USER_VARIABLES = (PROFILE_VARIABLE, "FASTRTPS_DEFAULT_PROFILES_FILE",
                  "FASTDDS_BUILTIN_TRANSPORTS", "RMW_FASTRTPS_USE_QOS_FROM_XML")
#: Profile files Fast DDS loads from the working directory without any variable.
WORKING_DIRECTORY_PROFILES = ("DEFAULT_FASTDDS_PROFILES.xml", "DEFAULT_FASTRTPS_PROFILES.xml")
#: RMW implementations built on Fast DDS (the profile means nothing to the others).
FAST_DDS_RMWS = ("rmw_fastrtps_cpp", "rmw_fastrtps_dynamic_cpp")


#: The shipped profiles by the role of the process: ``images`` for the processes whose
#: writers carry camera images (players, rigs, recorders: a 32 MB shared-memory segment,
#: four 656x490 images per frame set with room for bursts such as the background frames),
#: ``tracker`` for the tracker node, whose writers carry small messages and, only while
#: someone subscribes, one overlay image per camera (8 MB). A process's own segment is
#: resident in full from its start (``RssShmem``): the node's at 32 MB was ~24 MB of its
#: peak memory it did not use.
PROFILE_FILES = {"images": "fastdds_profile.xml", "tracker": "fastdds_profile_tracker.xml"}
#: Variables a shipped profile needs beside it, by role. The tracker's profile sets its
#: readers' history memory policy (a message's buffer freed once taken), which
#: rmw_fastrtps reads from XML only with ``RMW_FASTRTPS_USE_QOS_FROM_XML=1``.
PROFILE_VARIABLES = {"images": {}, "tracker": {"RMW_FASTRTPS_USE_QOS_FROM_XML": "1"}}


def shipped_profile(role: str = "images") -> Path:
    """The Fast DDS profile installed with the package for ``role`` (``PROFILE_FILES``)."""
    return Path(str(resources.files("hppf_ros") / "resources" / PROFILE_FILES[role]))


@dataclasses.dataclass(frozen=True)
class DdsChoice:
    """What :func:`choose_dds` decided: variables to set (may be empty) and the log line."""

    set_variables: dict[str, str]
    description: str


def choose_dds(env: Mapping[str, str], cwd: Path, profile: Path,
               variables: Mapping[str, str] | None = None) -> DdsChoice:
    """Decide, without side effects, whether ``profile`` should be applied in ``env``.

    ``cwd`` is the process's working directory (where Fast DDS looks for its default
    profile file); ``variables``: what the profile needs set beside it
    (``PROFILE_VARIABLES``).
    """
    rmw = env.get("RMW_IMPLEMENTATION", "")
    if rmw and rmw not in FAST_DDS_RMWS:
        return DdsChoice({}, f"DDS: RMW_IMPLEMENTATION={rmw}, profile not applied")
    if env.get(PROFILE_VARIABLE) and env.get(PROFILE_VARIABLE) == env.get(SHIPPED_MARK):
        return DdsChoice({}, f"DDS: shipped profile {env[PROFILE_VARIABLE]} "
                             f"(no user profile set)")
    for name in USER_VARIABLES:
        if env.get(name):
            what = "profile" if name.endswith("PROFILES_FILE") else "setting"
            return DdsChoice({}, f"DDS: user {what} from {name}={env[name]}")
    for name in WORKING_DIRECTORY_PROFILES:
        if (cwd / name).is_file():
            return DdsChoice({}, f"DDS: user profile {cwd / name} (working directory)")
    return DdsChoice({PROFILE_VARIABLE: str(profile), SHIPPED_MARK: str(profile),
                      **(variables or {})},
                     f"DDS: shipped profile {profile} (no user profile set)")


def _role_of(profile: Path) -> str | None:
    """The role whose shipped profile ``profile`` is, if it is one of this package's."""
    for role in PROFILE_FILES:
        if profile == shipped_profile(role):
            return role
    return None


def configure_dds(env: MutableMapping[str, str] | None = None, role: str = "images") -> str:
    """Apply the shipped profile to ``env`` (default: this process's) unless the user set one.

    ``role`` picks the profile (``PROFILE_FILES``); a shipped profile inherited from a
    parent process is the parent's choice, not the user's, so it is replaced by this
    process's own. Call before ``rclpy.init`` (Fast DDS reads the variable when the first
    participant is created). Returns the one line that says which configuration is in
    force, for the caller to log.
    """
    target = os.environ if env is None else env
    profile = shipped_profile(role)
    inherited = target.get(SHIPPED_MARK)
    if inherited and target.get(PROFILE_VARIABLE) == inherited \
            and Path(inherited).parent == profile.parent:
        del target[PROFILE_VARIABLE], target[SHIPPED_MARK]
        parent_role = _role_of(Path(inherited))
        for name, value in PROFILE_VARIABLES.get(parent_role or "", {}).items():
            if target.get(name) == value:  # set with the parent's profile, not by the user
                del target[name]
    choice = choose_dds(target, Path.cwd(), profile, PROFILE_VARIABLES[role])
    target.update(choice.set_variables)
    return choice.description


def in_force(env: Mapping[str, str] | None = None) -> str:
    """The configuration :func:`configure_dds` left in force, for messages about DDS."""
    target = os.environ if env is None else env
    return choose_dds(target, Path.cwd(), shipped_profile()).description.removeprefix("DDS: ")


def large_messages_text(topic: str, seconds: float) -> str:
    """The warning for an image topic that is silent while its camera_info arrives.

    Small messages getting through while large ones do not is what a transport that cannot
    carry an image whole looks like (a 512 KB shared-memory segment, a UDP-only transport),
    so the warning names that cause, the configuration in force and where the fix is.
    """
    return (f"{topic}: no image for {seconds:g} s while its camera_info arrives: large "
            f"messages are not getting through DDS (DDS config in force: {in_force()}); "
            f"see README 'DDS'")
