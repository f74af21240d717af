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

"""The tracker node's own parameter names, without ROS: ``hppf_ros.config`` needs them.

``load_yaml`` reads a ROS params file for the node and must tell the node-only entries
(allowed, left to the node) from unknown keys (errors); ``hppf_ros.ros.params`` declares
them. Importing rclpy here would make every ``hppf`` command pay for it.
"""

from __future__ import annotations

from typing import Any

from hppf_ros.joints import N_JOINTS

SYNC_MODES = ("exact", "approximate")

#: Node-only parameter names not in ``NODE_PARAMETERS`` (shell patterns): per-camera
#: extrinsics and transport, rclpy's QoS overrides and the standard sim-time switch.
NODE_ONLY_PATTERNS: tuple[str, ...] = ("extrinsics.*", "transport.*", "qos_overrides.*",
                                       "use_sim_time")

#: name -> (default, description, range or None); all read-only. Number arrays must be
#: written as floats (``[0.0, 1.0]``), as ROS types them by the YAML literal.
NODE_PARAMETERS: dict[str, tuple[Any, str, tuple[float, float] | None]] = {
    "cameras": ([], "Cameras: namespaces <cam> (inputs <cam>/image_raw, <cam>/camera_info) or "
                    "image topics (/camera1/color/image_raw, camera_info beside it); empty: "
                    "every /<cam>/image_raw seen within the first second", None),
    "world_frame": ("world", "Frame of every output and parent of the extrinsics", None),
    "sync.mode": ("approximate", "approximate (C++ message_filters ApproximateTime: "
                                 "free-running cameras) or exact (identical stamps only)", None),
    "sync.queue_size": (10, "Messages kept per input while a set is waiting", (1, 10_000)),
    "sync.slop_s": (0.05, "approximate: sets spanning more than this [s] are never formed",
                    (0.0, 10.0)),
    "sync.timeout_frames": (3.0, "A camera that lags the others this many frame intervals is "
                                 "left out of the sets until it delivers again (while two "
                                 "or more cameras deliver)", (0.5, 1000.0)),
    "body_id": ("", "REP-155 body id; empty: a fresh short random id per track", None),
    "initial_pose": ([], f"Initial pose: {N_JOINTS * 3} numbers, the {N_JOINTS} joints of "
                         "hppf_ros.joints.JOINT_NAMES (x y z, m, world frame); empty: none",
                     None),
    "init.source": ("auto", "Where (re)initial poses come from: auto (the frame set's ground "
                            "truth when it has one, else a given pose, else detection in the "
                            "images), ground_truth, pose (~/initial_pose or the initial_pose "
                            "parameter) or detect (detection only)", None),
    "init.use_ground_truth": (True, "Initialise from /ground_truth/joints of the first frame "
                                    "set when it is published", None),
    "init.wait_s": (2.0, "How long the first frame set waits for its ground truth or an "
                         "initial pose [s]", (0.0, 3600.0)),
    "skeleton2d_camera": ("", "Reference camera of /humans/bodies/<id>/skeleton2d (a name of "
                              "the cameras list or a discovered camera); empty: the first "
                              "camera", None),
    "diagnostics_period_s": (1.0, "Period of /diagnostics [s]", (0.01, 3600.0)),
    "warn_throttle_s": (5.0, "Minimum interval between repeated warnings of one kind [s]",
                        (0.0, 3600.0)),
}
