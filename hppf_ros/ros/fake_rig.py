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

"""``fake_rig``: a bag's cameras published the way a live rig's drivers publish them.

``python -m hppf_ros.ros.fake_rig BAG [--rate HZ] [--jitter-ms MS] [--topic-format F]
[--compressed CAM ...] [--compressed-format jpeg|png] [--ground-truth] [--backgrounds]
[--frames N] [--seed S]``

For trying the live-rig path (``tracker_node`` with ``cameras:=[...]``, no ``bag_player``)
without cameras. Unlike ``bag_player`` it keeps none of the bag's timing: every camera is
free-running at ``--rate`` on a steady timer, each image stamped with the wall clock at
its tick plus its own uniform jitter in ``[-MS, +MS]`` (drawn from a numpy Generator seeded
by ``--seed``), in shuffled order, on nested driver-style topics (``--topic-format``, default
``/rig/{cam}/color/image_raw``, ``{cam}`` the bag's camera name in lower case) with
``camera_info`` beside each (sensor-data QoS, as drivers offer). The frames cycle through
the bag, forth and back, for as long as it runs. Extrinsics are latched on
``<ns>/extrinsics`` (the package convention) and, when tf2_msgs imports, also on
``/tf_static`` as ``world -> <image's header.frame_id>``. ``--compressed CAM`` publishes
that camera as ``sensor_msgs/CompressedImage`` on ``<image topic>/compressed``
(image_transport's layout). ``--ground-truth`` publishes the bag's joints on
``/ground_truth/joints`` stamped like the first camera's image (the stamp a frame set
gets); ``--backgrounds`` latches the bag's empty-room frames on ``<ns>/background``
(a rig's drivers give none: record your empty room). At start it prints the ``cameras`` parameter
value that tracks its topics.

Exit 0 after ``--frames`` ticks or on SIGINT/SIGTERM; 2 with one line naming the bag or
the option when they are unusable.
"""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from hppf_ros.errors import HppfError
from hppf_ros.ros.shutdown import Spinner, program_args, refuse, ros_session

DEFAULT_RATE_HZ = 20.0
DEFAULT_JITTER_MS = 5.0
DEFAULT_TOPIC_FORMAT = "/rig/{cam}/color/image_raw"
COMPRESSED_FORMATS = ("jpeg", "png")
GROUND_TRUTH_TOPIC = "/ground_truth/joints"


class RigError(ValueError, HppfError):
    """The bag or an option cannot drive the rig; the message names which."""


def image_topic(topic_format: str, camera: str) -> str:
    """The image topic of bag camera ``camera`` (``{cam}``: its name in lower case)."""
    return topic_format.format(cam=camera.lower())


def stamps_ns(tick_ns: int, cameras: int, jitter_ns: int,
              rng: np.random.Generator) -> list[int]:
    """Each camera's image stamp [ns] at a tick: the tick plus its own uniform jitter."""
    if jitter_ns <= 0:
        return [tick_ns] * cameras
    return [tick_ns + int(j) for j in rng.integers(-jitter_ns, jitter_ns + 1, size=cameras)]


def frame_index(tick: int, frames: int) -> int:
    """The bag frame shown at ``tick``: forth and back through the bag.

    So the subject moves on continuously (a jump back to the first frame would look like
    a teleport to the tracker).
    """
    if frames < 2:
        return 0
    k = tick % (2 * frames - 2)
    return k if k < frames else 2 * frames - 2 - k


def compressed_fields(rgb: np.ndarray, stamp_ns: int, frame_id: str,
                      fmt: str) -> dict[str, Any]:
    """sensor_msgs/CompressedImage fields as image_transport's compressed plugin writes them."""
    import cv2

    from hppf_ros.data.messages import header_fields

    ok, data = cv2.imencode(f".{'jpg' if fmt == 'jpeg' else 'png'}",
                            cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR))
    if not ok:
        raise RigError(f"OpenCV cannot encode a {rgb.shape[1]}x{rgb.shape[0]} image as {fmt}")
    return {"header": header_fields(stamp_ns, frame_id),
            "format": f"rgb8; {fmt} compressed bgr8", "data": data.ravel()}


def _parse_args(argv: Sequence[str]) -> argparse.Namespace:
    p = argparse.ArgumentParser(
        prog="fake_rig", description="Publish a bag's cameras as free-running live cameras.")
    p.add_argument("bag", help="bag directory (from hppf humaneva2bag)")
    p.add_argument("--rate", type=float, default=DEFAULT_RATE_HZ, metavar="HZ",
                   help=f"frames per second per camera (default {DEFAULT_RATE_HZ:g})")
    p.add_argument("--jitter-ms", type=float, default=DEFAULT_JITTER_MS, metavar="MS",
                   help=f"per-image stamp jitter, uniform +-MS (default {DEFAULT_JITTER_MS:g})")
    p.add_argument("--topic-format", default=DEFAULT_TOPIC_FORMAT, metavar="F",
                   help=f"image topic per camera (default {DEFAULT_TOPIC_FORMAT})")
    p.add_argument("--compressed", nargs="+", default=[], metavar="CAM",
                   help="publish these bag cameras as CompressedImage")
    p.add_argument("--compressed-format", choices=COMPRESSED_FORMATS, default="jpeg")
    p.add_argument("--ground-truth", action="store_true",
                   help=f"publish the bag's joints on {GROUND_TRUTH_TOPIC}")
    p.add_argument("--backgrounds", action="store_true",
                   help="latch the bag's empty-room frames on <ns>/background")
    p.add_argument("--frames", type=int, default=0, metavar="N",
                   help="stop after N ticks (default 0: run until stopped)")
    p.add_argument("--seed", type=int, default=0, help="jitter seed (default 0)")
    args = p.parse_args(list(argv))
    if not args.rate > 0:
        p.error(f"--rate must be > 0, got {args.rate}")
    if not args.jitter_ms >= 0 or args.jitter_ms * 2e-3 >= 1.0 / args.rate:
        p.error(f"--jitter-ms must be >= 0 and below half the frame interval, "
                f"got {args.jitter_ms}")
    if "{cam}" not in args.topic_format or not args.topic_format.startswith("/"):
        p.error(f"--topic-format must be an absolute topic containing {{cam}}, "
                f"got {args.topic_format!r}")
    return args


def _load(path: str, compressed: Sequence[str]) -> tuple[list[Any], dict[str, list]]:
    """The bag's frame sets (every camera in each) and its background frames."""
    from hppf_ros.data.bag.reader import BagReader

    with BagReader(path) as reader:
        cameras = reader.camera_names
        if unknown := sorted(set(compressed) - set(cameras)):
            raise RigError(f"--compressed: {path} has no camera {unknown[0]!r} "
                           f"(cameras: {', '.join(cameras)})")
        frame_sets = [fs for fs in reader.frame_sets()
                      if [v.name for v in fs.views] == cameras]
        backgrounds = reader.backgrounds()
    if not frame_sets:
        raise RigError(f"{path}: no frame set with all of its cameras {cameras}")
    return frame_sets, backgrounds


class FakeRig:
    """The rig's node (``hppf_fake_rig``): publishers and one tick's messages."""

    def __init__(self, args: argparse.Namespace, frame_sets: list[Any],
                 backgrounds: dict[str, list]) -> None:
        from geometry_msgs.msg import PoseArray, TransformStamped
        from rclpy.node import Node
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image

        from hppf_ros.data.messages import fill_message, image_fields, transform_fields
        from hppf_ros.ros import qos
        from hppf_ros.ros.inputs import camera_input

        self.args = args
        self.frame_sets = frame_sets
        self.node = Node("hppf_fake_rig")
        self.rng = np.random.default_rng(args.seed)
        self.cameras = [v.name for v in frame_sets[0].views]
        self.inputs = [camera_input(image_topic(args.topic_format, c)) for c in self.cameras]
        self.frame_ids = [c.frame_id for c in self.inputs]
        self.image_pubs, self.info_pubs, latched = [], [], []
        for cam, inp, frame in zip(self.cameras, self.inputs, self.frame_ids, strict=True):
            if cam in args.compressed:
                pub = self.node.create_publisher(CompressedImage,
                                                 inp.transport_topic("compressed"),
                                                 qos.SENSOR_QOS)
            else:
                pub = self.node.create_publisher(Image, inp.image_topic, qos.SENSOR_QOS)
            self.image_pubs.append(pub)
            self.info_pubs.append(self.node.create_publisher(CameraInfo, inp.info_topic,
                                                             qos.SENSOR_QOS))
            ext = self.node.create_publisher(TransformStamped, inp.extrinsics_topic,
                                             qos.LATCHED_QOS)
            ext.publish(fill_message(TransformStamped(), transform_fields(
                frame_sets[0].view(cam).camera, time.time_ns(), "world", frame)))
            latched.append(ext)
        self._static_tf(latched)
        if args.backgrounds:
            stamp = time.time_ns()
            for cam, inp, frame in zip(self.cameras, self.inputs, self.frame_ids, strict=True):
                pub = self.node.create_publisher(Image, inp.background_topic,
                                                 qos.BACKGROUND_QOS)
                for rgb in backgrounds.get(cam, []):
                    pub.publish(fill_message(Image(), image_fields(rgb, stamp, frame)))
                latched.append(pub)
        self._latched = latched  # kept alive: late joiners get the latched messages
        self.gt_pub = (self.node.create_publisher(PoseArray, GROUND_TRUTH_TOPIC,
                                                  qos.OUTPUT_QOS)
                       if args.ground_truth else None)
        self.ticks = 0

    def _static_tf(self, latched: list) -> None:
        """``world -> <frame_id>`` of every camera on ``/tf_static`` when tf2_msgs imports."""
        try:
            from tf2_msgs.msg import TFMessage
        except ImportError:
            return
        from geometry_msgs.msg import TransformStamped

        from hppf_ros.data.messages import fill_message, transform_fields
        from hppf_ros.ros import qos

        msg = TFMessage()
        msg.transforms = [fill_message(TransformStamped(), transform_fields(
            self.frame_sets[0].view(cam).camera, time.time_ns(), "world", frame))
            for cam, frame in zip(self.cameras, self.frame_ids, strict=True)]
        pub = self.node.create_publisher(TFMessage, "/tf_static", qos.TF_STATIC_LISTENER_QOS)
        pub.publish(msg)
        latched.append(pub)

    def tick(self, tick_ns: int) -> list[int]:
        """Publish one frame of every camera (shuffled) at ``tick_ns``; their stamps [ns]."""
        from sensor_msgs.msg import CameraInfo, CompressedImage, Image

        from hppf_ros.data.messages import (
            camera_info_message_fields,
            fill_message,
            image_fields,
        )
        from hppf_ros.ros.outputs import joints_pose_array

        frame_set = self.frame_sets[frame_index(self.ticks, len(self.frame_sets))]
        stamps = stamps_ns(tick_ns, len(self.cameras), int(self.args.jitter_ms * 1e6),
                           self.rng)
        for i in self.rng.permutation(len(self.cameras)):
            cam, frame, stamp = self.cameras[i], self.frame_ids[i], stamps[i]
            view = frame_set.view(cam)
            if cam in self.args.compressed:
                image = fill_message(CompressedImage(), compressed_fields(
                    view.image, stamp, frame, self.args.compressed_format))
            else:
                image = fill_message(Image(), image_fields(view.image, stamp, frame))
            self.image_pubs[i].publish(image)
            self.info_pubs[i].publish(fill_message(CameraInfo(), camera_info_message_fields(
                view.camera, stamp, frame)))
        if self.gt_pub is not None and frame_set.ground_truth is not None:
            self.gt_pub.publish(joints_pose_array(frame_set.ground_truth, stamps[0], "world"))
        self.ticks += 1
        return stamps

    def run(self, stop: Any) -> None:
        """Tick at ``--rate`` on the steady clock (no drift) until ``--frames`` or a stop."""
        period_ns = int(round(1e9 / self.args.rate))
        start = time.monotonic_ns()
        while not self.args.frames or self.ticks < self.args.frames:
            due = start + self.ticks * period_ns
            if stop.sleep(max(0.0, (due - time.monotonic_ns()) / 1e9)):
                break
            self.tick(time.time_ns())


def main(argv: Sequence[str] | None = None) -> int:
    """Console entry point: 0 after ``--frames`` ticks or on a signal, 2 on bad input."""
    argv = list(sys.argv if argv is None else argv)
    try:
        args = _parse_args(program_args(argv)[1:])
        frame_sets, backgrounds = _load(args.bag, args.compressed)
        with ros_session(argv) as stop:
            rig = FakeRig(args, frame_sets, backgrounds)
            try:
                transports = {c.name: "compressed" for c, cam in zip(
                    rig.inputs, rig.cameras, strict=True) if cam in args.compressed}
                print("fake_rig: cameras:=[" + ", ".join(c.image_topic for c in rig.inputs)
                      + "]" + (f" transport:={transports}" if transports else "")
                      + f" at {args.rate:g} Hz", flush=True)
                with Spinner([rig.node], stop), contextlib.suppress(KeyboardInterrupt):
                    rig.run(stop)
            finally:
                rig.node.destroy_node()
    except HppfError as err:
        return refuse("fake_rig", err)
    return 0


if __name__ == "__main__":
    sys.exit(main())
