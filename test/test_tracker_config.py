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
