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

r"""``hppf track``: run the tracker over a bag offline; write a result bag and a JSON summary.

Example::

    hppf track data/s2_combo.bag --particles 200 --algorithm hppf --out result.bag \\
        --json summary.json

Frame sets are read from the bag (``hppf_ros.data.bag``). ``--init`` says where the
tracker starts: ``ground_truth`` (the frame set's ``/ground_truth/joints``), ``auto`` (the
ground truth when a frame set has it, else the person detected in the images by
``hppf_ros.detect``: frame sets where nobody is found are skipped and counted as
``detection.none``), or a ``.npy`` or ``.json`` file with 15 joints ``(15, 3)`` in metres
or 24 parameters. Default: ``ground_truth`` if the bag has ``/ground_truth/joints``, else
``auto``.

Background models (``resolve_backgrounds``, per camera, first found wins): the frames the
bag carries on ``/<cam>/background`` (``hppf humaneva2bag`` writes them), so the offline
run and the tracker node replaying the same bag learn the same Gaussian model; else the
HumanEva tree the bag was converted from: ``--background ROOT`` (a data set root holding
``<subject>/Background/...``), else the ``source_root`` that ``hppf humaneva2bag`` recorded
in the bag's metadata if it still exists. Subject, action and trial come from the bag's
metadata. Without background frames (or with ``--adaptive-background``) a camera uses the
adaptive OpenCV model, which needs ``observe.adaptive_warmup_frames`` frames to settle.
The summary's ``background_sources`` says which source each camera used.

The result bag (written atomically: no partial bag on error or Ctrl-C) has, per estimate,
stamped with its frame set's stamp: ``/hppf_tracker/joints`` (geometry_msgs/PoseArray, the
15 HumanEva joints in the world frame, the order of ``hppf_ros.joints.JOINT_NAMES``) and
``/humans/bodies/<id>/joint_states`` (sensor_msgs/JointState, REP-155 names, see
``hppf_ros.rep155``). The JSON summary holds the run's scores under the names every report
uses (``hppf_ros.evaluate.scores``: 3D absolute and relative errors in mm, 2D errors per
camera in px, per frame and as means, the time per stage and the likelihood evaluations),
the session's counters, and every step (event, body id, confidence, timings).

The bag goes through the same ``TrackSession`` and ``pipeline.run`` as the node and the
benchmarks; offline the filter keeps stepping after a loss (the loss is reported, not
hidden by a restart at the ground truth).
"""

from __future__ import annotations

import argparse
import itertools
import json
import logging
import math
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros.errors import HppfError

log = logging.getLogger(__name__)

JOINTS_TOPIC = "/hppf_tracker/joints"
JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"
DEFAULT_BODY_ID = "hppf0"


class TrackCommandError(ValueError, HppfError):
    """Bad input to ``hppf track`` (the message names the file or option)."""


def register(subparsers: Any) -> None:
    """Add the ``track`` subcommand."""
    p = subparsers.add_parser("track", help="track a bag offline; result bag + JSON summary",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bag", type=Path, help="input bag (from hppf humaneva2bag)")
    p.add_argument("--config", type=Path, default=None,
                   help="tracker YAML (plain keys or a ROS params file, node hppf_tracker)")
    p.add_argument("--particles", type=int, default=None, help="particles (default 200)")
    p.add_argument("--algorithm", choices=("hppf", "apf", "sir"), default=None,
                   help="filter (default hppf)")
    p.add_argument("--cameras", default=None,
                   help="comma-separated camera names (default: all in the bag)")
    p.add_argument("--apm", type=Path, default=None,
                   help="action primitive model .npz (default: the shipped one)")
    p.add_argument("--no-apm", action="store_true", help="plain Gaussian diffusion")
    p.add_argument("--init", default=None,
                   help="auto | ground_truth | a .npy/.json initial pose: 15 joints (m) or 24 "
                        "parameters (default: ground_truth if the bag has it, else auto)")
    p.add_argument("--sync", choices=("approximate", "exact"), default="approximate",
                   help="how camera images are grouped: approximate stamps (free-running "
                        "cameras, default) or exact stamps")
    p.add_argument("--seed", type=int, default=None, help="random seed (default 0)")
    p.add_argument("--frames", type=int, default=None, help="track only the first N frame sets")
    p.add_argument("--background", type=Path, default=None,
                   help="HumanEva data set root with the sequence's background recordings "
                        "(for cameras whose frames the bag does not carry)")
    p.add_argument("--adaptive-background", action="store_true",
                   help="use the adaptive background model even if recordings exist")
    p.add_argument("--body-id", default=DEFAULT_BODY_ID, help="REP-155 body id")
    p.add_argument("--out", type=Path, default=None, help="result bag to write")
    p.add_argument("--force", action="store_true", help="replace an existing result bag")
    p.add_argument("--json", type=Path, default=None, help="JSON summary to write")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


# ------------------------------------------------------------------------------ inputs

def load_pose(path: Path) -> np.ndarray:
    """An initial pose from ``.npy`` or ``.json``: ``(15, 3)`` joints (m) or ``(24,)`` params."""
    try:
        if path.suffix == ".npy":
            pose = np.load(path, allow_pickle=False)
        elif path.suffix == ".json":
            data = json.loads(path.read_text())
            if isinstance(data, dict):
                data = data.get("joints15_m", data.get("params"))
            pose = np.asarray(data, dtype=float)
        else:
            raise TrackCommandError(f"{path}: --init must be a .npy or .json file")
    except (OSError, ValueError, TypeError) as exc:
        if isinstance(exc, TrackCommandError):
            raise
        raise TrackCommandError(f"{path}: cannot read the initial pose: {exc}") from exc
    pose = np.asarray(pose, dtype=float)
    if pose.shape not in ((15, 3), (24,)) or not np.all(np.isfinite(pose)):
        raise TrackCommandError(f"{path}: expected 15 joints (15, 3) in metres or 24 "
                                f"parameters, got shape {pose.shape}")
    return pose


def resolve_backgrounds(bag: Any, root: Path | None, cameras: list[str]
                        ) -> tuple[dict[str, Any], dict[str, str]]:
    """Background frames per camera, and where each came from: bag, --background, source_root.

    Cameras with none are absent from both dicts (they use the adaptive model). The bag's
    ``/<cam>/background`` frames come first: they are what the tracker node gets when the
    bag is replayed. Cameras the bag has none for are looked up in the HumanEva
    tree ``root``, else in the ``source_root`` the bag recorded, if it still exists. An
    explicit ``root`` without recordings for those cameras is a ``TrackCommandError``.
    """
    from hppf_ros.observe.background import check_background_size

    recorded = bag.backgrounds()
    frames = {cam: recorded[cam] for cam in cameras if cam in recorded}
    sources = dict.fromkeys(frames, "bag")
    missing = [cam for cam in cameras if cam not in frames]
    if missing:
        tree = _tree_backgrounds(bag, root, missing)
        frames.update(tree)
        sources.update(dict.fromkeys(tree, "source_root" if root is None else "--background"))
    where = {"bag": f"{bag.path} (/<cam>/background)", "--background": f"--background {root}",
             "source_root": f"the bag's source_root {bag.custom_data.get('source_root', '')}"}
    calibrated = bag.cameras
    for cam, recorded_frames in frames.items():
        camera = calibrated[cam]
        check_background_size(cam, recorded_frames, (camera.height, camera.width),
                              where[sources[cam]])
    return frames, sources


def background_frames(bag: Any, root: Path | None, cameras: list[str]) -> dict[str, Any]:
    """Background frames per camera (``{}`` if there are none): ``resolve_backgrounds``."""
    return resolve_backgrounds(bag, root, cameras)[0]


def _tree_backgrounds(bag: Any, root: Path | None, cameras: list[str]) -> dict[str, Any]:
    """Background frames of ``cameras`` from a HumanEva tree (``{}`` if there is none).

    ``root`` None: the ``source_root`` recorded in the bag, if it still exists.
    """
    from hppf_ros.data.humaneva import HumanEvaError, HumanEvaSequence

    explicit = root is not None
    if root is None:
        recorded = bag.custom_data.get("source_root", "")
        root = Path(recorded) if recorded else None
        if root is None or not root.is_dir():
            return {}
    meta = bag.custom_data
    try:
        seq = HumanEvaSequence(root, meta["subject"], meta["action"], meta["trial"],
                               cameras=cameras)
        return {cam: list(seq.background(cam)) for cam in cameras}
    except (KeyError, HumanEvaError, OSError) as exc:
        if explicit:
            raise TrackCommandError(f"--background {root}: no background recordings for "
                                    f"{cameras}: {exc}") from exc
        log.warning("%s: no background recordings (%s); using the adaptive model", root, exc)
        return {}


# ------------------------------------------------------------------------------ running

def summarise(result: Any, session: Any, extra: dict[str, Any]) -> dict[str, Any]:
    """The JSON summary: the run's scores (``hppf_ros.evaluate.scores``) and every step."""
    rows = []
    for step in result.steps:
        row: dict[str, Any] = {"frame": step.frame_set.frame, "stamp_ns": step.frame_set.stamp_ns,
                               "event": step.event, "body_id": step.body_id}
        est = step.estimate
        if est is None:
            row["reason"] = step.reason
        else:
            row.update({"confidence": est.confidence, "lost": est.lost,
                        "evaluations": est.evaluations, "timings_ms": est.timings_ms,
                        "action_primitives": est.action_primitives})
        rows.append(row)
    counters = session.counters
    return {
        **extra,
        "frame_sets": len(result.steps),
        **result.scores().as_dict(),
        "initialisations": counters.initialisations,
        "track_losses": counters.track_losses,
        "cameras_added": counters.cameras_added,
        "skipped": dict(counters.skipped),
        "steps": rows,
    }


def camera_outages(steps: list[Any], cameras: list[str]) -> dict[str, list[dict[str, int]]]:
    """Per camera, the runs of consecutive frame sets formed without it (it stopped or lagged).

    Each run: first and last stamp (ns) and frame, and its length in frame sets; a run that
    ends before the last frame set is one the camera came back from.
    """
    out: dict[str, list[dict[str, int]]] = {}
    for cam in cameras:
        runs: list[dict[str, int]] = []
        previous = -2
        for i, step in enumerate(steps):
            fs = step.frame_set
            if cam in fs.camera_names:
                continue
            if i != previous + 1:
                runs.append({"from_stamp_ns": fs.stamp_ns, "from_frame": fs.frame,
                             "frame_sets": 0})
            runs[-1].update(to_stamp_ns=fs.stamp_ns, to_frame=fs.frame)
            runs[-1]["frame_sets"] += 1
            previous = i
        if runs:
            out[cam] = runs
    return out


def _json_ready(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _json_ready(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_ready(v) for v in obj]
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


class ResultBag:
    """The result bag's connections and writes (inside an open ``AtomicBagWriter``)."""

    def __init__(self, writer: Any, body_id: str, world_frame: str) -> None:
        from hppf_ros import rep155
        from hppf_ros.data.bag import topics as tp

        self.writer = writer
        self.body_id = body_id
        self.world_frame = world_frame
        self.names = rep155.joint_names(body_id)
        self.joints = writer.add_connection(JOINTS_TOPIC, tp.POSE_ARRAY_TYPE, tp.STREAM_QOS)
        self.states = writer.add_connection(rep155.joint_states_topic(body_id),
                                            JOINT_STATE_TYPE, tp.STREAM_QOS)

    def write(self, est: Any) -> None:
        """Both messages of one estimate, at bag time = header stamp = the frame set's."""
        from hppf_ros import rep155
        from hppf_ros.data.messages import header_fields, joints_to_pose_array_fields

        self.writer.write_fields(self.joints, est.stamp_ns, joints_to_pose_array_fields(
            est.joints15, est.stamp_ns, self.world_frame))
        self.writer.write_fields(self.states, est.stamp_ns, {
            "header": header_fields(est.stamp_ns, self.world_frame),
            "name": self.names, "position": rep155.joint_state_values(est.params),
            "velocity": [], "effort": []})


def build_config(args: argparse.Namespace) -> Any:
    """The tracker configuration: YAML (if given), then the command-line overrides."""
    from hppf_ros.config import TrackerConfig, load_yaml, with_overrides

    cfg = load_yaml(args.config, "hppf_tracker") if args.config else TrackerConfig()
    overrides: dict[str, Any] = {}
    for key in ("particles", "algorithm", "seed"):
        if getattr(args, key) is not None:
            overrides[key] = getattr(args, key)
    if args.apm is not None:
        overrides["motion.apm_path"] = str(args.apm)
    if args.no_apm:
        overrides["motion.use_apm"] = False
    return with_overrides(cfg, overrides)


def run(args: argparse.Namespace) -> int:
    """Track the bag through ``pipeline.run``; write the result bag and summary; print errors.

    Every user-caused failure is an ``HppfError`` that ``hppf_ros.cli`` turns into one line.
    Outputs are checked before the bag is opened, so a bad ``--json`` costs nothing.
    """
    from hppf_ros import pipeline
    from hppf_ros.data.bag.progress import Progress
    from hppf_ros.data.bag.reader import BagReader
    from hppf_ros.data.bag.topics import GROUND_TRUTH_JOINTS, WORLD_FRAME, image_topic
    from hppf_ros.data.bag.writer import AtomicBagWriter
    from hppf_ros.data.outputs import atomic_write_json, check_output
    from hppf_ros.limits import check_frames
    from hppf_ros.session import TrackSession, check_body_id

    cfg = build_config(args)
    check_body_id(args.body_id)
    if args.frames is not None:
        check_frames(args.frames)
    if args.out is not None:
        check_output(args.out, inputs=[args.bag], force=args.force, what="--out")
    if args.json is not None:
        check_output(args.json, inputs=[args.bag], force=args.force, what="--json")
    init_sources = ("auto", "ground_truth")
    init = (load_pose(Path(args.init)) if args.init is not None
            and args.init not in init_sources else None)
    with BagReader(args.bag) as bag:
        cameras = (args.cameras.split(",") if args.cameras else bag.camera_names)
        missing = [c for c in cameras if c not in bag.camera_names]
        if missing:
            raise TrackCommandError(f"{args.bag}: no cameras {missing} "
                                    f"(has {bag.camera_names})")
        # Offline the filter keeps stepping after a loss: a restart at the ground truth
        # would hide the failure the summary is there to show.
        if init is not None:
            init_source = "pose"
        elif args.init is not None:
            init_source = args.init
        else:
            init_source = "ground_truth" if GROUND_TRUTH_JOINTS in bag.topics else "auto"
        session = TrackSession(cfg, init_source=init_source, reacquire=False,
                               body_id=args.body_id)
        if init is not None:
            session.set_initial_pose(init, str(args.init))
        backgrounds, sources = (({}, {}) if args.adaptive_background
                                else resolve_backgrounds(bag, args.background, cameras))
        for cam, frames in backgrounds.items():
            session.set_background(cam, frames)
        # A camera that stopped has fewer images: the longest stream counts the frame sets.
        n = max(bag.topics[image_topic(c)][1] for c in cameras)
        n = n if args.frames is None else min(n, args.frames)
        bar = None if args.quiet else Progress(n, f"track {args.bag.name}")
        frame_sets = itertools.islice(bag.frame_sets(cameras, sync=args.sync), n)
        world = bag.custom_data.get("world_frame", WORLD_FRAME)
        with _maybe_writer(args, AtomicBagWriter) as writer:
            out = ResultBag(writer, args.body_id, world) if writer else None

            def on_step(step: Any) -> None:
                if step.estimate is None and step.reason.startswith("detection."):
                    if bar is not None:   # searching: nobody found here (counted)
                        bar.update(1, note="searching")
                    return
                if step.estimate is None:
                    raise TrackCommandError(
                        f"{args.bag}: frame set {step.frame_set.stamp_ns} (frame "
                        f"{step.frame_set.frame}) has no ground truth to initialise from; "
                        f"pass --init auto or --init POSE")
                if out is not None:
                    out.write(step.estimate)
                if bar is not None:
                    est = step.estimate
                    bar.update(1, note=f"conf {est.confidence:.2f}"
                               + (" LOST" if est.lost else ""))

            result = pipeline.run(session, frame_sets, on_step)
            if not result.steps:
                raise TrackCommandError(f"{args.bag}: no complete frame sets of {cameras}")
            if writer is not None:
                writer.set_custom_data("source_bag", str(args.bag.resolve()))
                writer.set_custom_data("body_id", args.body_id)
        if bar is not None:
            bar.close()
        damage = bag.damage
    outages = camera_outages(result.steps, cameras)
    summary = summarise(result, session, {
        "bag": str(args.bag), "algorithm": cfg.algorithm, "particles": cfg.particles,
        "seed": cfg.seed, "cameras": cameras, "sync": args.sync,
        "missing_cameras": outages,
        "background": "recorded" if backgrounds else "adaptive",
        "background_sources": {c: sources.get(c, "adaptive") for c in cameras},
        "wall_seconds": result.seconds,
        "damaged_regions": [{"topics": list(r.topics), "start_ns": r.start_ns, "end_ns": r.end_ns,
                             "reason": r.reason} for r in damage.regions],
        "frame_sets_damaged": damage.frame_sets_skipped})
    if args.json is not None:
        atomic_write_json(args.json, _json_ready(summary))
    print(f"{summary['frame_sets']} frame sets, mean 3D error "
          f"{_fmt(summary['error_3d_abs_mm'])} mm (max {_fmt(summary['max_frame_3d_mm'])}), "
          f"relative {_fmt(summary['error_3d_rel_mm'])} mm, "
          f"{_fmt(summary['mean_timings_ms'].get('total'))} ms/frame, "
          f"{summary['tracker_lost_frames']} frames lost"
          + (f"; {damage.frame_sets_skipped} frame sets skipped in {len(damage.regions)} "
             f"damaged region(s) of {args.bag}" if damage.regions else "")
          + "".join(f"; camera {cam} missing from {sum(r['frame_sets'] for r in runs)} frame "
                    f"sets ({len(runs)} outage(s)), tracked with the others"
                    for cam, runs in outages.items()))
    return 0


def _fmt(v: float | None) -> str:
    return "n/a" if v is None else f"{v:.1f}"


class _NoWriter:
    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def _maybe_writer(args: argparse.Namespace, writer_cls: Any) -> Any:
    if args.out is None:
        return _NoWriter()
    return writer_cls(args.out, force=args.force, inputs=[args.bag])
