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

"""APM files: save/load round trip, bad files, and the shipped default model."""

import zipfile

import numpy as np
import pytest

import hppf_ros
from hppf_ros.data.clips import load_clip, shipped_clips
from hppf_ros.model.fit import fit_sequence
from hppf_ros.model.params import BFV_INDEX, BFVS
from hppf_ros.motion import ActionPrimitiveModel, APMError, load_default
from hppf_ros.motion.apm import default_model_path


@pytest.fixture(scope="module")
def walk():
    clip = load_clip("07_01")
    return fit_sequence(clip.joints15, clip.fps, sample_indices=clip.resampled_indices(20.0),
                        name=clip.name).params


def _assert_same(a, b):
    assert list(a.kinds_) == list(b.kinds_)
    assert a.metadata() == b.metadata()
    for name in a.kinds_:
        for field, value in a.kind(name).arrays().items():
            np.testing.assert_array_equal(getattr(b.kind(name), field), value, f"{name}.{field}")


def test_save_load_round_trip_is_identical(walk, tmp_path):
    model = ActionPrimitiveModel(clusters=6, length=2, pca_components=4, seed=2).fit(
        [walk[:30], walk[30:]], names=["a", "b"])
    path = tmp_path / "m.npz"
    model.save(path)
    back = ActionPrimitiveModel.load(path)
    _assert_same(model, back)
    assert back.pca_components == 4 and back.length == 2 and back.seed == 2
    assert back.training_names_ == ["a", "b"]
    cur = walk[10:40]
    a = model.predict("left_arm", walk[9:10], cur, np.random.default_rng(1), 1.0)
    b = back.predict("left_arm", walk[9:10], cur, np.random.default_rng(1), 1.0)
    np.testing.assert_array_equal(a, b)
    with zipfile.ZipFile(path) as z:                     # plain arrays, nothing pickled
        assert all(n.endswith(".npy") for n in z.namelist())
    np.load(path, allow_pickle=False).close()
    assert not list(tmp_path.glob(".*tmp"))              # no temporary left behind


def test_bad_files_are_named(tmp_path):
    missing = tmp_path / "none.npz"
    with pytest.raises(APMError, match="none.npz"):
        ActionPrimitiveModel.load(missing)
    other = tmp_path / "other.npz"
    np.savez(other, x=np.zeros(3))
    with pytest.raises(APMError, match="other.npz: not an action primitive model"):
        ActionPrimitiveModel.load(other)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    with pytest.raises(APMError, match="junk.npz: cannot read"):
        ActionPrimitiveModel.load(junk)


def test_truncated_model_file_names_the_missing_key(walk, tmp_path):
    path = tmp_path / "m.npz"
    ActionPrimitiveModel(clusters=3).fit([walk]).save(path)
    with np.load(path) as z:
        data = {k: z[k] for k in z.files if k != "head.diff_cov"}
    np.savez(tmp_path / "cut.npz", **data)
    with pytest.raises(APMError, match="cut.npz.*head.diff_cov"):
        ActionPrimitiveModel.load(tmp_path / "cut.npz")


def test_shipped_model_records_its_training_set():
    path = default_model_path()
    assert path.stat().st_size < 2_000_000
    model = load_default()
    meta = model.metadata()
    assert meta["training_names"] == [p.stem for p in shipped_clips()]
    assert (meta["clusters"], meta["length"], meta["seed"]) == (80, 3, 0)
    assert meta["rate_hz"] == 20.0 and meta["pca_components"] == 0.999

    def version(v):
        return tuple(int(x) for x in v.split("."))

    assert version(meta["package_version"]) <= version(hppf_ros.__version__)
    assert list(model.kinds_) == list(BFVS)
    for name in BFVS:
        kind = model.kind(name)
        assert 40 <= kind.n_clusters <= 80
        assert kind.members.sum() == model.n_aps_[name] > 1500
        np.testing.assert_array_equal(kind.columns, BFV_INDEX[name])


def test_shipped_model_predicts_a_shipped_walk_better_than_no_motion(walk):
    model = load_default()
    ts = np.arange(2, len(walk) - 1)
    hist = np.stack([walk[t - 2:t] for t in ts])
    cur, nxt = walk[ts], walk[ts + 1]
    cols = BFV_INDEX["whole_body"]
    still = np.abs(cur[:, cols] - nxt[:, cols]).mean()
    diff = np.abs(model.predict("whole_body", hist, cur, np.random.default_rng(0), 0.0,
                                mode="difference") - nxt[:, cols]).mean()
    assert diff < 0.7 * still, (diff, still)
    ids, sim = model.match(hist, cur)["left_leg"]
    assert ids.shape == sim.shape == (len(cur),) and np.all((sim > 0) & (sim <= 1))
