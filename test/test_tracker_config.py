"""config/tracker.yaml is the default configuration, complete, as a ROS params file."""

from __future__ import annotations

from pathlib import Path

import yaml

from hppf_ros.config import TrackerConfig, flatten, load_yaml
from hppf_ros.ros.params import NODE_PARAMETERS

YAML = Path(__file__).resolve().parents[1] / "config" / "tracker.yaml"


def _leaves(tree: dict, prefix: str = "") -> set[str]:
    out = set()
    for k, v in tree.items():
        out |= _leaves(v, f"{prefix}{k}.") if isinstance(v, dict) else {prefix + k}
    return out


def test_tracker_yaml_has_every_key_with_the_default_values():
    doc = yaml.safe_load(YAML.read_text())
    params = doc["hppf_tracker"]["ros__parameters"]
    # every key of the configuration tree, plus the tracker node's own parameters
    assert _leaves(params) == set(flatten(TrackerConfig())) | set(NODE_PARAMETERS)
    assert load_yaml(YAML, "hppf_tracker") == TrackerConfig()
