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

"""``hppf train-apm``: the command reproduces a model trained directly on fitted clips."""

import numpy as np

from hppf_ros.cli import main
from hppf_ros.data.clips import load_clip
from hppf_ros.model.fit import fit_sequence
from hppf_ros.model.params import BFVS
from hppf_ros.motion import ActionPrimitiveModel


def _fitted(name):
    clip = load_clip(name)
    return fit_sequence(clip.joints15, clip.fps, sample_indices=clip.resampled_indices(20.0),
                        name=clip.name)


def test_train_apm_reproduces_a_directly_trained_model(tmp_path, capsys):
    out = tmp_path / "small.npz"
    assert main(["train-apm", "--clips", "07_01", "09_02", "--out", str(out),
                 "-C", "6", "-D", "3", "--seed", "4"]) == 0
    text = capsys.readouterr().out
    fits = [_fitted("07_01"), _fitted("09_02")]
    ref = ActionPrimitiveModel(clusters=6, length=3, seed=4).fit(
        [f.params for f in fits], names=[f.name for f in fits])
    got = ActionPrimitiveModel.load(out)
    assert got.training_names_ == ["cmu_07_01_walk", "cmu_09_02_run"]
    assert got.metadata() == ref.metadata()
    for name in BFVS:
        for field, value in ref.kind(name).arrays().items():
            np.testing.assert_allclose(getattr(got.kind(name), field), value, rtol=0,
                                       atol=1e-6, err_msg=f"{name}.{field}")
        n_aps = ref.n_aps_[name]
        assert f"{name:16s} {n_aps:6d} APs  {ref.n_clusters(name):4d} clusters" in text
    assert n_aps == (53 - 3) + (22 - 3)
    # An existing output is kept unless --force.
    assert main(["train-apm", "--clips", "07_01", "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    np.testing.assert_array_equal(ActionPrimitiveModel.load(out).kind("head").mean,
                                  got.kind("head").mean)


def test_train_apm_says_when_a_kind_has_fewer_aps_than_clusters(tmp_path, capsys):
    out = tmp_path / "tiny.npz"
    assert main(["train-apm", "--clips", "09_02", "--out", str(out), "-C", "40"]) == 0
    text = capsys.readouterr().out
    assert text.count("fewer APs than C=40: 19 mixture components") == len(BFVS)
    model = ActionPrimitiveModel.load(out)
    assert all(model.n_clusters(n) <= 19 for n in BFVS)


def test_train_apm_bad_clip_is_an_error_naming_it(tmp_path, capsys):
    assert main(["train-apm", "--clips", "no_such_clip", "--out",
                 str(tmp_path / "x.npz")]) == 2
    err = capsys.readouterr().err
    assert "no_such_clip" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.npz").exists()
