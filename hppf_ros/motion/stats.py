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

"""Training of one BFV kind: PCA of the AP heads, EM clustering, per-cluster statistics.

This is step 1-4 of hppf.md section 3 for one BFV kind, as a pure function of the APs
(:func:`fit_kind`), and the :class:`KindModel` that holds the result. The paper computes the
cluster statistics from the *member* APs of each cluster (hard assignment after EM), not
from the mixture's own soft estimates, and so does this module; the Gaussian mixture only
decides who belongs where.

Regularisation (the paper says nothing about it; it is needed): a cluster with few members
has a singular sample covariance (one member: zero), which would make the similarity a
delta and the NBFV draw deterministic. Every covariance is therefore shrunk toward the pooled
within-cluster covariance of its quantity with ``prior_count`` pseudo-members,
``S = (n S_members + n0 S_pooled) / (n + n0)``, plus a floor of ``1e-6`` times the mean
variance of the data (and ``1e-12`` absolute) on the diagonal, so every stored covariance has
a Cholesky factor. Clusters that receive no member are dropped.
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from hppf_ros.errors import HppfError

#: Relative and absolute diagonal floors of every covariance (see module docstring).
_REL_FLOOR = 1e-6
_ABS_FLOOR = 1e-12


class APMError(ValueError, HppfError):
    """Bad input to the action primitive model, or a malformed model file."""


@dataclasses.dataclass(frozen=True)
class KindModel:
    """The trained action primitive clusters of one BFV kind.

    ``k`` BFV dimensions, ``D`` AP length (BFVs before the next one), ``q`` PCA components,
    ``C`` clusters. All angles in radians.

    * ``columns (k,)``: the BFV's parameter columns;
    * ``pca_mean (D*k,)``, ``pca_components (q, D*k)``: the PCA of the flattened first ``D``
      BFVs of an AP (frame-major: frame 0's ``k`` values first);
    * ``members (C,)``: training APs per cluster;
    * ``mean (C, q)``, ``cov (C, q, q)``: ``M_c`` and ``S_c`` of the compressed first-D part;
    * ``nbfv_mean (C, k)``, ``nbfv_cov (C, k, k)``: the next BFV;
    * ``diff_mean (C, k)``, ``diff_cov (C, k, k)``: next BFV minus the BFV before it.

    The Cholesky factors the prediction needs are derived once here (not stored on disk):
    ``precision_chol`` ``W`` with ``S_c^-1 = W^T W``, ``nbfv_chol`` and ``diff_chol`` lower
    factors ``L`` with ``L L^T = cov``.
    """

    name: str
    columns: np.ndarray
    pca_mean: np.ndarray
    pca_components: np.ndarray
    members: np.ndarray
    mean: np.ndarray
    cov: np.ndarray
    nbfv_mean: np.ndarray
    nbfv_cov: np.ndarray
    diff_mean: np.ndarray
    diff_cov: np.ndarray
    precision_chol: np.ndarray = dataclasses.field(init=False, repr=False)
    nbfv_chol: np.ndarray = dataclasses.field(init=False, repr=False)
    diff_chol: np.ndarray = dataclasses.field(init=False, repr=False)

    #: Array fields stored in a model file, in order.
    STORED = ("columns", "pca_mean", "pca_components", "members", "mean", "cov",
              "nbfv_mean", "nbfv_cov", "diff_mean", "diff_cov")

    def __post_init__(self) -> None:
        k, c = len(self.columns), len(self.members)
        q = self.pca_components.shape[0] if self.pca_components.ndim == 2 else -1
        dk = self.pca_mean.shape[0] if self.pca_mean.ndim == 1 else -1
        expected = {
            "pca_components": (q, dk), "members": (c,), "mean": (c, q), "cov": (c, q, q),
            "nbfv_mean": (c, k), "nbfv_cov": (c, k, k), "diff_mean": (c, k),
            "diff_cov": (c, k, k),
        }
        if k < 1 or q < 1 or dk < k or dk % k:
            raise APMError(f"BFV kind {self.name!r}: inconsistent sizes k={k}, q={q}, "
                           f"D*k={dk} (pca_mean {np.shape(self.pca_mean)}, pca_components "
                           f"{np.shape(self.pca_components)})")
        for field, shape in expected.items():
            if np.shape(getattr(self, field)) != shape:
                raise APMError(f"BFV kind {self.name!r}: field {field!r} has shape "
                               f"{np.shape(getattr(self, field))}, expected {shape} "
                               f"(k={k}, C={c}, q={q}, D*k={dk})")
        try:
            chol = np.linalg.cholesky(self.cov)
            eye = np.broadcast_to(np.eye(q), self.cov.shape)
            # S^-1 = (L L^T)^-1 = L^-T L^-1, so W = L^-1.
            object.__setattr__(self, "precision_chol", np.linalg.solve(chol, eye))
            object.__setattr__(self, "nbfv_chol", np.linalg.cholesky(self.nbfv_cov))
            object.__setattr__(self, "diff_chol", np.linalg.cholesky(self.diff_cov))
        except np.linalg.LinAlgError as exc:
            raise APMError(f"BFV kind {self.name!r}: a cluster covariance is not positive "
                           f"definite ({exc})") from None

    @property
    def n_clusters(self) -> int:
        """Number of clusters ``C`` actually used."""
        return len(self.members)

    @property
    def length(self) -> int:
        """AP length ``D`` (BFVs before the predicted one)."""
        return len(self.pca_mean) // len(self.columns)

    def arrays(self) -> dict[str, np.ndarray]:
        """The stored arrays by field name (what a model file holds)."""
        return {f: getattr(self, f) for f in self.STORED}


def _n_components(variance: np.ndarray, pca_components: int | float) -> int:
    """Number of PCA components: an int is a count, a float in (0, 1] a variance fraction."""
    available = len(variance)
    total = float(variance.sum())
    if isinstance(pca_components, bool) or not isinstance(pca_components, int | float):
        raise APMError(f"pca_components: expected an int count or a float fraction, "
                       f"got {pca_components!r}")
    if isinstance(pca_components, int):
        if pca_components < 1:
            raise APMError(f"pca_components: a count must be >= 1, got {pca_components}")
        return min(pca_components, available)
    if not 0.0 < pca_components <= 1.0:
        raise APMError(f"pca_components: a fraction must be in (0, 1], got {pca_components}")
    if total <= 0.0:
        return 1          # constant data: one (arbitrary) direction carries nothing anyway
    ratio = np.cumsum(variance) / total
    return min(int(np.searchsorted(ratio, pca_components - 1e-12) + 1), available)


def _shrunk(values: np.ndarray, labels: np.ndarray, n_clusters: int,
            prior_count: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-cluster mean ``(C, m)`` and regularised covariance ``(C, m, m)`` of ``values``."""
    m = values.shape[1]
    counts = np.bincount(labels, minlength=n_clusters).astype(float)
    means = np.zeros((n_clusters, m))
    np.add.at(means, labels, values)
    means /= counts[:, None]
    centred = values - means[labels]
    scatter = np.zeros((n_clusters, m, m))
    np.add.at(scatter, labels, centred[:, :, None] * centred[:, None, :])
    pooled = scatter.sum(0) / len(values)
    floor = _REL_FLOOR * float(np.mean(np.var(values, axis=0))) + _ABS_FLOOR
    cov = (scatter + prior_count * pooled) / (counts + prior_count)[:, None, None]
    cov = 0.5 * (cov + np.swapaxes(cov, 1, 2)) + floor * np.eye(m)
    return means, cov


def fit_kind(name: str, columns: np.ndarray, first: np.ndarray, nbfv: np.ndarray,
             clusters: int, pca_components: int | float, seed: int,
             prior_count: float) -> KindModel:
    """Train one BFV kind from its APs: ``first (N, D, k)`` and ``nbfv (N, k)``.

    Uses ``min(clusters, N)`` mixture components (the caller reports it); clusters left
    without members after the hard assignment are dropped.
    """
    # scikit-learn only here: a process that loads a trained model (the node) does not
    # pay its import (34 MB resident, docs/throughput.md)
    from sklearn.decomposition import PCA
    from sklearn.exceptions import ConvergenceWarning
    from sklearn.mixture import GaussianMixture

    n, d, k = first.shape
    if n < 1:
        raise APMError(f"BFV kind {name!r}: no action primitives to train on")
    flat = first.reshape(n, d * k)
    pca = PCA(svd_solver="full").fit(flat)
    q = _n_components(pca.explained_variance_, pca_components)
    components = pca.components_[:q]
    z = (flat - pca.mean_) @ components.T
    n_mix = min(clusters, n)
    gmm = GaussianMixture(n_components=n_mix, covariance_type="full", random_state=seed,
                          max_iter=300, reg_covar=1e-6)
    with warnings.catch_warnings():
        # A mixture that stops at max_iter still gives a usable partition; the member
        # statistics below do not depend on EM having converged to 1e-3.
        warnings.simplefilter("ignore", ConvergenceWarning)
        labels = gmm.fit(z).predict(z)
    used = np.flatnonzero(np.bincount(labels, minlength=n_mix))
    labels = np.searchsorted(used, labels)
    n_c = len(used)
    mean, cov = _shrunk(z, labels, n_c, prior_count)
    nbfv_mean, nbfv_cov = _shrunk(nbfv, labels, n_c, prior_count)
    diff_mean, diff_cov = _shrunk(nbfv - first[:, -1], labels, n_c, prior_count)
    return KindModel(name=name, columns=np.asarray(columns, dtype=np.intp),
                     pca_mean=pca.mean_.copy(), pca_components=components.copy(),
                     members=np.bincount(labels, minlength=n_c), mean=mean, cov=cov,
                     nbfv_mean=nbfv_mean, nbfv_cov=nbfv_cov, diff_mean=diff_mean,
                     diff_cov=diff_cov)
