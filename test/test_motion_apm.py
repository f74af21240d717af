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

"""Action primitive model: training, matching and prediction on real fitted mocap."""

import numpy as np
import pytest

from hppf_ros.data.clips import load_clip
from hppf_ros.model.fit import fit_sequence
from hppf_ros.model.params import BFV_INDEX, BFVS, N_PARAMS
from hppf_ros.motion import ActionPrimitiveModel, APMError
from hppf_ros.motion.bfv import action_primitives, extract
from hppf_ros.motion.predict import mahalanobis

D = 3


def _fit(name):
    clip = load_clip(name)
    return fit_sequence(clip.joints15, clip.fps, sample_indices=clip.resampled_indices(20.0),
                        name=clip.name)


@pytest.fixture(scope="module")
def seqs():
    return {f.name: f.params for f in (_fit("07_01"), _fit("09_01"))}


@pytest.fixture(scope="module")
def model(seqs):
    return ActionPrimitiveModel(clusters=12, length=D, seed=0).fit(list(seqs.values()),
                                                                   names=list(seqs))


def _queries(params):
    """Every AP of a sequence: history (N, D-1, 24), current (N, 24), next (N, 24)."""
    ts = np.arange(D - 1, len(params) - 1)
    hist = np.stack([params[t - D + 1:t] for t in ts])
    return hist, params[ts], params[ts + 1]


def test_action_primitives_are_windows_of_one_sequence():
    seq = np.arange(12.0).reshape(6, 2)
    first, nbfv = action_primitives(seq, 3)
    assert first.shape == (3, 3, 2) and nbfv.shape == (3, 2)
    np.testing.assert_array_equal(first[1], seq[1:4])
    np.testing.assert_array_equal(nbfv[2], seq[5])
    assert action_primitives(seq[:3], 3)[0].shape == (0, 3, 2)
    assert extract(np.zeros((5, N_PARAMS)), "head").shape == (5, 2)


def test_fit_trains_all_fourteen_kinds(model, seqs):
    n_aps = sum(len(s) - D for s in seqs.values())
    assert list(model.kinds_) == list(BFVS)
    for name, kind in model.kinds_.items():
        assert model.n_aps_[name] == n_aps
        assert 1 <= kind.n_clusters <= 12
        assert kind.members.sum() == n_aps
        np.testing.assert_array_equal(kind.columns, BFV_INDEX[name])
        assert kind.length == D
        # Every covariance is positive definite (the Cholesky factors exist and reproduce it).
        np.testing.assert_allclose(kind.nbfv_chol @ np.swapaxes(kind.nbfv_chol, 1, 2),
                                   kind.nbfv_cov, atol=1e-12)
    assert model.training_names_ == ["cmu_07_01_walk", "cmu_09_01_run"]


def test_match_equals_per_particle_reference_loop(model, seqs):
    hist, cur, _ = _queries(seqs["cmu_07_01_walk"])
    rng = np.random.default_rng(1)
    cur = cur + rng.normal(0, 0.05, cur.shape)             # particles near the truth
    got = model.match(hist, cur)
    for name in ("left_leg", "head", "whole_body"):
        kind = model.kind(name)
        ids, sim = got[name]
        inv = np.linalg.inv(kind.cov)
        for p in range(len(cur)):
            ap = np.concatenate([hist[p][:, kind.columns].ravel(), cur[p, kind.columns]])
            z = kind.pca_components @ (ap - kind.pca_mean)
            m = np.array([(kind.mean[c] - z) @ inv[c] @ (kind.mean[c] - z)
                          for c in range(kind.n_clusters)])
            assert ids[p] == np.argmin(m)
            assert sim[p] == pytest.approx(np.exp(-m.min()), rel=1e-9, abs=1e-300)


def test_shared_history_equals_broadcast_history(model, seqs):
    hist, cur, _ = _queries(seqs["cmu_09_01_run"])
    one = model.match(hist[5], cur)                         # (D-1, 24) shared by all
    many = model.match(np.broadcast_to(hist[5], hist.shape), cur)
    longer = model.match(np.vstack([cur[:4], hist[5]]), cur)  # extra older rows ignored
    for name in BFVS:
        np.testing.assert_array_equal(one[name][0], many[name][0])
        np.testing.assert_array_equal(one[name][0], longer[name][0])


def test_similarity_is_one_and_maximal_at_a_cluster_mean(model):
    for name in ("right_arm", "left_thigh", "whole_body"):
        kind = model.kind(name)
        k = len(kind.columns)
        heads = kind.pca_mean + kind.mean @ kind.pca_components   # AP heads at each M_c
        frames = heads.reshape(kind.n_clusters, D, k)
        hist = np.zeros((kind.n_clusters, D - 1, N_PARAMS))
        cur = np.zeros((kind.n_clusters, N_PARAMS))
        hist[:, :, kind.columns] = frames[:, :-1]
        cur[:, kind.columns] = frames[:, -1]
        ids, sim = model.match(hist, cur, bfv_names=(name,))[name]
        np.testing.assert_array_equal(ids, np.arange(kind.n_clusters))
        np.testing.assert_allclose(sim, 1.0, atol=1e-9)
        dist = mahalanobis(kind, heads)
        off = dist[~np.eye(kind.n_clusters, dtype=bool)]
        assert np.all(np.exp(-off) < 1.0 - 1e-6)


def test_prediction_beats_no_motion_on_a_training_clip(model, seqs):
    """Cluster-mean predictions (heating 0) vs p' = p, mean |error| over the clip (rad)."""
    hist, cur, nxt = _queries(seqs["cmu_07_01_walk"])
    rng = np.random.default_rng(0)
    errors = {}
    for name in ("whole_body", "left_leg", "right_leg", "left_arm"):
        cols = BFV_INDEX[name]
        still = np.abs(cur[:, cols] - nxt[:, cols]).mean()
        diff = np.abs(model.predict(name, hist, cur, rng, 0.0, mode="difference")
                      - nxt[:, cols]).mean()
        nbfv = np.abs(model.predict(name, hist, cur, rng, 0.0, mode="nbfv")
                      - nxt[:, cols]).mean()
        errors[name] = (still, diff, nbfv)
        assert diff < 0.75 * still, (name, still, diff)
    # The whole-body NBFV draw (absolute, cluster mean) also beats standing still here.
    assert errors["whole_body"][2] < errors["whole_body"][0], errors
    print({k: tuple(round(float(x), 4) for x in v) for k, v in errors.items()})


def test_predict_draws_follow_equations_6_and_7(model, seqs):
    hist, cur, _ = _queries(seqs["cmu_07_01_walk"])
    name, heating = "right_leg", 0.7
    kind = model.kind(name)
    out = model.predict(name, hist, cur, np.random.default_rng(9), heating, mode="mix",
                        difference_probability=0.5)
    rng = np.random.default_rng(9)                          # documented draw order
    noise = rng.standard_normal((len(cur), len(kind.columns)))
    use_diff = rng.random(len(cur)) < 0.5
    ids, _ = model.match(hist, cur)[name]
    assert 0 < use_diff.sum() < len(cur)
    for p in range(len(cur)):
        c = ids[p]
        if use_diff[p]:
            ref = (cur[p, kind.columns] + kind.diff_mean[c]
                   + heating * np.linalg.cholesky(kind.diff_cov[c]) @ noise[p])
        else:
            ref = kind.nbfv_mean[c] + heating * np.linalg.cholesky(kind.nbfv_cov[c]) @ noise[p]
        np.testing.assert_allclose(out[p], ref, atol=1e-12)


def test_predict_is_deterministic_for_a_seed_and_keeps_float32(model, seqs):
    hist, cur, _ = _queries(seqs["cmu_09_01_run"])
    a = model.predict("head", hist, cur, np.random.default_rng(3), 1.0)
    b = model.predict("head", hist, cur, np.random.default_rng(3), 1.0)
    c = model.predict("head", hist, cur, np.random.default_rng(4), 1.0)
    np.testing.assert_array_equal(a, b)
    assert not np.allclose(a, c)
    f32 = model.predict("left_arm", hist.astype(np.float32), cur.astype(np.float32),
                        np.random.default_rng(3), 1.0)
    assert f32.dtype == np.float32 and f32.shape == (len(cur), 4)
    f64 = model.predict("left_arm", hist, cur, np.random.default_rng(3), 1.0)
    np.testing.assert_allclose(f32, f64, atol=1e-4)


def test_fit_is_deterministic(seqs, model):
    again = ActionPrimitiveModel(clusters=12, length=D, seed=0).fit(list(seqs.values()))
    for name in BFVS:
        for field, value in model.kind(name).arrays().items():
            np.testing.assert_array_equal(getattr(again.kind(name), field), value, field)


def test_fewer_aps_than_clusters(seqs):
    short = seqs["cmu_09_01_run"][:10]                      # 7 APs
    model = ActionPrimitiveModel(clusters=20, length=D).fit([short])
    for name in BFVS:
        assert model.n_aps_[name] == 7
        assert 1 <= model.n_clusters(name) <= 7
    hist, cur, _ = _queries(short)
    out = model.predict("whole_body", hist, cur, np.random.default_rng(0), 1.0)
    assert out.shape == (len(cur), 18) and np.all(np.isfinite(out))


def test_bad_input_is_named():
    with pytest.raises(APMError, match="sequence 1: expected"):
        ActionPrimitiveModel().fit([np.zeros((10, N_PARAMS)), np.zeros((10, 23))])
    with pytest.raises(APMError, match="shorter than D"):
        ActionPrimitiveModel(length=3).fit([np.zeros((3, N_PARAMS))])
    with pytest.raises(APMError, match="not fitted"):
        ActionPrimitiveModel().match(np.zeros((2, N_PARAMS)), np.zeros((1, N_PARAMS)))
    with pytest.raises(APMError, match="clusters"):
        ActionPrimitiveModel(clusters=0).fit([np.zeros((10, N_PARAMS))])


def test_bad_query_is_named(model):
    with pytest.raises(APMError, match="history"):
        model.match(np.zeros((1, N_PARAMS)), np.zeros((4, N_PARAMS)))   # D-1 = 2 rows needed
    with pytest.raises(APMError, match="current"):
        model.match(np.zeros((2, N_PARAMS)), np.zeros((4, 20)))
    with pytest.raises(APMError, match="unknown BFV"):
        model.predict("tail", np.zeros((2, N_PARAMS)), np.zeros((4, N_PARAMS)),
                      np.random.default_rng(0))
    with pytest.raises(APMError, match="mode"):
        model.predict("head", np.zeros((2, N_PARAMS)), np.zeros((4, N_PARAMS)),
                      np.random.default_rng(0), mode="both")
