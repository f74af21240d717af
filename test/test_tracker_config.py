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

"""The configuration: its constraints, checks, unknown keys, and config/tracker.yaml."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest
import yaml

from hppf_ros.config import (
    MAX_PARTICLES,
    ConfigError,
    Constraint,
    TrackerConfig,
    check_config,
    constraints,
    flatten,
    from_flat,
    from_mapping,
    load_yaml,
    reference_table,
    with_overrides,
)
from hppf_ros.errors import HppfError
from hppf_ros.node_params import NODE_PARAMETERS

ROOT = Path(__file__).resolve().parents[1]
YAML = ROOT / "config" / "tracker.yaml"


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


def test_every_leaf_has_a_constraint_that_its_default_satisfies():
    flat = flatten(TrackerConfig())
    rules = constraints()
    assert set(rules) == set(flat)
    for key, rule in rules.items():
        assert isinstance(rule, Constraint) and rule.description.endswith("."), key
        sample = flat[key][0] if isinstance(flat[key], list) and flat[key] else flat[key]
        numeric = isinstance(sample, int | float) and not isinstance(sample, bool)
        # every number has both ends: a typo is refused, and ROS gets a finite range
        assert not numeric or (rule.low is not None and rule.high is not None), key
        rule.check(key, flat[key])
    check_config(TrackerConfig())


@pytest.mark.parametrize(("flat", "message"), [
    ({"particles": 1}, r"^particles: got 1, expected a value in \[2, 100000\]$"),
    ({"particles": 100_000_000}, r"^particles: got 100000000, .*\[2, 100000\]"),
    ({"filter.survival": 0.0}, r"^filter\.survival: got 0\.0, expected a value in \(0, 1\]$"),
    ({"filter.survival": 1.5}, r"^filter\.survival: got 1\.5"),
    ({"algorithm": "foo"}, r"^algorithm: got 'foo', expected one of hppf, apf, sir$"),
    ({"likelihood.dtype": "float16"}, r"^likelihood\.dtype: got 'float16', .*float32, float64"),
    ({"observe.adaptive_method": "gmg"}, r"^observe\.adaptive_method: got 'gmg'"),
    ({"filter.nudge_by": "all"}, r"^filter\.nudge_by: got 'all', expected one of last, level"),
    ({"filter.level1_parts": ["head", "tail"]},
     r"^filter\.level1_parts\[1\]: got 'tail', expected one of head, "),
    ({"filter.level1_parts": ["torso"]}, r"^filter\.level1_parts\[0\]: got 'torso'"),
    ({"filter.level1_parts": ["head", "head"]}, r"^filter\.level1_parts: .*no repeated"),
    ({"filter.refine_columns": ["root_w"]}, r"^filter\.refine_columns\[0\]: got 'root_w'"),
    ({"observe.bg_log10_risk": [80.0]},
     r"^observe\.bg_risk_cameras: got 4 items, but observe\.bg_log10_risk has 1"),
    ({"observe.colour_bins": [8, 4]}, r"^observe\.colour_bins: got 2 items .*exactly 3"),
    ({"observe.colour_bins": [64, 64, 16]}, r"^observe\.colour_bins: .*65536 exceeds 32767"),
    ({"observe.colour_bins": [8, 0, 4]}, r"^observe\.colour_bins\[1\]: got 0, .*\[1, 256\]"),
    ({"observe.adaptive_warmup_frames": 0}, r"^observe\.adaptive_warmup_frames: got 0"),
    ({"observe.edge_distance_scale_px": 0.0}, r"^observe\.edge_distance_scale_px: got 0\.0, .*\(0"),
    ({"filter.refine_angle_rad": 0.0}, r"^filter\.refine_angle_rad: got 0\.0"),
    ({"likelihood.sharpness": float("nan")}, r"^likelihood\.sharpness: got nan"),
    ({"likelihood.silhouette": False, "likelihood.colour": False},
     r"expected at least one cue on"),
    ({"particles": "200"}, r"^particles: expected an integer, got '200'"),
    ({"particles": MAX_PARTICLES, "model.interior_points": 400},
     r"^particles: 100000 particles x 416 model\.interior_points \+ model\.outline_points "
     r"= 41600000 exceeds 4210752"),
    ({"particles": 50_000, "likelihood.global_samples_along": 100},
     r"^particles: 50000 particles x 400 likelihood\.global_samples_along"),
])
def test_each_kind_of_bad_value_is_refused_naming_the_key(flat, message):
    with pytest.raises(ConfigError, match=message) as err:
        with_overrides(TrackerConfig(), flat)
    assert isinstance(err.value, HppfError) and isinstance(err.value, ValueError)
    # the same check on every way in
    with pytest.raises(ConfigError, match=message):
        from_flat({**flatten(TrackerConfig()), **flat})


def test_check_config_refuses_a_directly_built_config():
    cfg = TrackerConfig()
    cfg.filter.survival = 0.0
    with pytest.raises(ConfigError, match=r"^filter\.survival: got 0\.0"):
        check_config(cfg)
    # the exclusive end only: the closed end and the interior are fine
    check_config(dataclasses.replace(cfg, filter=dataclasses.replace(cfg.filter, survival=1.0)))


@pytest.mark.parametrize(("data", "message"), [
    ({"particels": 500}, "unknown configuration key 'particels' (did you mean 'particles'?)"),
    ({"filter": {"survivl": 0.5}},
     "unknown configuration key 'filter.survivl' (did you mean 'filter.survival'?)"),
    ({"likelihood": {"dtyp": "float64"}},
     "unknown configuration key 'likelihood.dtyp' (did you mean 'likelihood.dtype'?)"),
    ({"filtre": {"survival": 0.5}},
     "unknown configuration key 'filtre' (did you mean 'filter'?)"),
    ({"zzz": 1}, "unknown configuration key 'zzz'"),
])
def test_unknown_keys_at_any_depth_suggest_the_nearest(data, message, tmp_path):
    with pytest.raises(ConfigError) as err:
        from_mapping(data)
    assert str(err.value) == message
    plain = tmp_path / "plain.yaml"
    plain.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError) as err:
        load_yaml(plain)
    assert str(err.value) == f"{plain}: {message}"


def test_a_bad_yaml_value_is_refused_at_load(tmp_path):
    path = tmp_path / "bad.yaml"
    path.write_text("filter: {survival: 0.0}\n")
    with pytest.raises(ConfigError, match=r"bad\.yaml: filter\.survival: got 0\.0, .*\(0, 1\]"):
        load_yaml(path, "hppf_tracker")


def test_ros_params_file_for_another_node_says_so(tmp_path):
    path = tmp_path / "other.yaml"
    path.write_text("foo:\n  ros__parameters:\n    particles: 100\n")
    with pytest.raises(ConfigError) as err:
        load_yaml(path, "hppf_tracker")
    assert str(err.value) == f"{path}: parameters for node 'foo', not 'hppf_tracker'"


def test_ros_params_file_allows_node_only_keys_and_refuses_others(tmp_path):
    path = tmp_path / "node.yaml"
    params = {"particles": 120, "use_sim_time": True, "cameras": ["C1"],
              "sync": {"mode": "approximate", "slop_s": 0.02},
              "extrinsics": {"C1": {"translation": [0.0, 1.0, 2.0]}},
              "qos_overrides": {"/C1/image_raw": {"subscription": {"depth": 5}}}}
    path.write_text(yaml.safe_dump({"/hppf_tracker": {"ros__parameters": params}}))
    assert load_yaml(path, "hppf_tracker") == TrackerConfig(particles=120)
    params["sync"]["mdoe"] = "exact"
    path.write_text(yaml.safe_dump({"hppf_tracker": {"ros__parameters": params}}))
    with pytest.raises(ConfigError) as err:
        load_yaml(path, "hppf_tracker")
    assert str(err.value) == (f"{path}: unknown configuration key 'sync.mdoe' "
                              "(did you mean 'sync.mode'?)")


def test_configuration_doc_embeds_the_generated_reference_table():
    doc = (ROOT / "docs" / "configuration.md").read_text()
    assert reference_table() in doc
