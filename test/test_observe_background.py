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

import math

import numpy as np
import pytest

from hppf_ros.config import ObserveConfig
from hppf_ros.observe.background import (
    ZERO_VARIANCE,
    GaussianBackground,
    log10_risk_for,
    remove_small_blobs,
)
from hppf_ros.observe.errors import ObserveError


def _blob(mask, r0, c0, n):
    """An n-pixel 4-connected blob: a horizontal run of n pixels."""
    mask[r0, c0:c0 + n] = 1


def test_blob_removal_keeps_10_px_and_drops_9_px():
    mask = np.zeros((40, 60), np.uint8)
    _blob(mask, 5, 5, 9)
    _blob(mask, 15, 5, 10)
    mask[25:28, 30:33] = 1  # a 3x3 speck: 9 px
    mask[30:33, 40:45] = 1  # 3x5: 15 px, the largest
    for k in range(12):  # a diagonal chain: 8-connected, but 12 separate 4-components
        mask[k + 20, k] = 1
    out = remove_small_blobs(mask, 10)
    assert out.dtype == np.uint8
    assert out[5].sum() == 0 and out[15].sum() == 10
    assert out[25:28, 30:33].sum() == 0 and out[30:33, 40:45].sum() == 15
    assert out.sum() == 25
    largest = remove_small_blobs(mask, 1, keep_largest=True)
    assert largest.sum() == 15 and largest[30:33, 40:45].all()
    assert remove_small_blobs(np.zeros((5, 5), bool), 10).sum() == 0


def test_blob_removal_with_more_labels_than_fit_in_uint8():
    """Over 256 components take the int32 path; both paths give the same masks."""
    rng = np.random.default_rng(3)
    mask = np.zeros((150, 160), np.uint8)
    sizes = {}
    for i in range(400):  # 400 separate runs of 1..18 px: 400 components
        r, c, n = 3 * (i // 8), 20 * (i % 8), int(rng.integers(1, 19))
        _blob(mask, r, c, n)
        sizes[(r, c)] = n
    out = remove_small_blobs(mask, 10)
    assert out.sum() == sum(n for n in sizes.values() if n >= 10)
    for (r, c), n in sizes.items():
        assert out[r, c:c + n].all() == (n >= 10)
    largest = remove_small_blobs(mask, 1, keep_largest=True)
    assert largest.sum() == max(sizes.values())
    few = mask[:30]  # 80 components: the uint8 path, same answer on the same pixels
    np.testing.assert_array_equal(remove_small_blobs(few, 10), out[:30])


def test_risk_lookup_by_camera_name():
    cfg = ObserveConfig()
    assert [log10_risk_for(c, cfg) for c in ("C1", "C2", "C3", "C4")] == [80, 60, 30, 80]
    assert log10_risk_for("cam_left", cfg) == cfg.bg_default_log10_risk == 0.0
    bad = ObserveConfig(bg_risk_cameras=["C1"], bg_log10_risk=[1.0, 2.0])
    with pytest.raises(ObserveError, match="bg_risk_cameras"):
        log10_risk_for("C1", bad)


def _direct_log_margin(x, means, variances, log10_risk):
    """log(sum_f 1/F prod_c N) - log(1 / (256^3 risk)), float64, one pixel at a time."""
    out = np.zeros(x.shape[:2])
    for r, c in np.ndindex(*x.shape[:2]):
        terms = []
        for m, v in zip(means, variances, strict=True):
            var = np.where(v[r, c] == 0, ZERO_VARIANCE, v[r, c])
            xr = x[r, c] / 255.0
            terms.append(
                math.log(1 / len(means))
                + sum(-0.5 * math.log(2 * math.pi * var[k]) - (xr[k] - m[r, c, k]) ** 2
                      / (2 * var[k]) for k in range(3))
            )
        top = max(terms)
        lse = top + math.log(sum(math.exp(t - top) for t in terms))
        out[r, c] = lse + math.log(256**3) + log10_risk * math.log(10)
    return out


def test_log_margin_matches_direct_mixture_formula():
    rng = np.random.default_rng(7)
    means = [rng.random((6, 7, 3)), rng.random((6, 7, 3))]
    variances = [rng.uniform(1e-4, 1e-2, (6, 7, 3)), rng.uniform(1e-4, 1e-2, (6, 7, 3))]
    variances[0][0, 0] = 0.0  # replaced by 1e-3
    x = rng.integers(0, 256, (6, 7, 3), dtype=np.uint8)
    x[1, 1] = np.round(means[1][1, 1] * 255)  # a pixel close to set 1 only
    model = GaussianBackground(means, variances, 30.0)
    got = model.log_margin(x)
    want = _direct_log_margin(x, means, variances, 30.0)
    np.testing.assert_allclose(got, want, rtol=1e-4, atol=1e-2)
    assert (want < 0).any() and (want > 0).any()  # both sides of the threshold occur
    np.testing.assert_array_equal(model.foreground(x), (want < 0).astype(np.uint8))
    single = GaussianBackground(means[:1], variances[:1], 30.0)
    want1 = _direct_log_margin(x, means[:1], variances[:1], 30.0)
    np.testing.assert_allclose(single.log_margin(x), want1, rtol=1e-4, atol=1e-2)
    np.testing.assert_array_equal(single.foreground(x), (want1 < 0).astype(np.uint8))


def test_fit_moments_and_zero_variance():
    rng = np.random.default_rng(8)
    frames = rng.integers(0, 256, (5, 4, 6, 3), dtype=np.uint8)
    frames[:, 0, 0] = 77  # constant pixel: variance 0 -> 1e-3
    model = GaussianBackground.fit(frames, 0.0)
    x = frames.astype(np.float64) / 255
    mean, var = x.mean(0), x.var(0, ddof=1)
    var[0, 0] = ZERO_VARIANCE
    probe = rng.integers(0, 256, (4, 6, 3), dtype=np.uint8)
    np.testing.assert_allclose(
        model.log_margin(probe), _direct_log_margin(probe, [mean], [var], 0.0),
        rtol=1e-4, atol=1e-2,
    )
    # A list of frames is one set; a list of sets is a mixture.
    assert GaussianBackground.fit(list(frames), 0.0).n_sets == 1
    assert GaussianBackground.fit([frames[:2], list(frames[2:])], 0.0).n_sets == 2


def test_mixture_of_two_background_sets():
    """Lights on / lights off: each set alone flags the other; the mixture flags neither."""
    rng = np.random.default_rng(9)
    base = rng.uniform(60, 160, (60, 80, 3))

    def shots(img, n):
        noisy = img + rng.normal(0, 3, (n, *img.shape))
        return np.clip(noisy, 0, 255).round().astype(np.uint8)

    dark, bright = shots(base, 8), shots(base + 70, 8)
    mixture = GaussianBackground.fit([dark, bright], 80.0)
    only_dark = GaussianBackground.fit(dark, 80.0)
    person = np.zeros((60, 80), bool)
    person[20:50, 30:45] = True
    for scene in (base, base + 70):
        img = scene.copy()
        img[person] = (230, 20, 200)
        frame = shots(img, 1)[0]
        fg = remove_small_blobs(mixture.foreground(frame), 10).astype(bool)
        iou = (fg & person).sum() / (fg | person).sum()
        assert iou > 0.98
    lit = shots(base + 70, 1)[0]
    assert mixture.foreground(lit).mean() < 1e-3
    assert only_dark.foreground(lit).mean() > 0.99


def test_background_input_errors_name_the_camera():
    good = np.zeros((4, 5, 3), np.uint8)
    with pytest.raises(ObserveError, match="camera C2: .*frame 1"):
        GaussianBackground.fit([good, np.zeros((4, 6, 3), np.uint8)], 0.0, "C2")
    with pytest.raises(ObserveError, match="camera C2: .*uint8"):
        GaussianBackground.fit([good.astype(np.float32)], 0.0, "C2")
    with pytest.raises(ObserveError, match="camera C3: expected background frames"):
        GaussianBackground.fit([], 0.0, "C3")
    with pytest.raises(ObserveError, match="camera C3: background set 1 has no frames"):
        GaussianBackground.fit([[good], []], 0.0, "C3")


def test_mixture_shortcut_is_exact_near_the_threshold():
    # Two identical sets are the same model as one set, but every pixel whose margin is in
    # [0, log 2) is "unsure" for the shortcut (each set alone says foreground).
    mean = np.full((3, 256, 3), 0.2)
    var = np.full((3, 256, 3), 0.01)
    ramp = np.broadcast_to(np.arange(256, dtype=np.uint8)[None, :, None], (3, 256, 3)).copy()
    single = GaussianBackground([mean], [var], 2.0)
    double = GaussianBackground([mean, mean], [var, var], 2.0)
    margin = single.log_margin(ramp)
    assert ((margin >= 0) & (margin < math.log(2))).sum() >= 3  # the window is exercised
    assert (margin < 0).any() and (margin >= 0).any()
    np.testing.assert_array_equal(double.foreground(ramp), single.foreground(ramp))
    np.testing.assert_allclose(double.log_margin(ramp), margin, atol=1e-4)
