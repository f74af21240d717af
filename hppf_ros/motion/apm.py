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

"""The action primitive model (APM) of hppf.md section 3, in scikit-learn estimator shape.

The constructor only stores the hyper-parameters; :meth:`ActionPrimitiveModel.fit` learns
the 14 BFV kinds from fitted ``(T, 24)`` parameter sequences sampled at the tracking rate;
:meth:`~ActionPrimitiveModel.match` and :meth:`~ActionPrimitiveModel.predict` use it,
batched over particles; :meth:`~ActionPrimitiveModel.save` / :meth:`~ActionPrimitiveModel.load`
keep it in an npz (:mod:`hppf_ros.motion.io`). Inputs are validated here, once.

``load_default()`` gives the model shipped in ``hppf_ros/resources/apm/default.npz``, trained
by ``hppf train-apm`` on every shipped CMU clip at 20 fps with C = 80, D = 3, seed 0 (the
file records its training clips and settings; ``test/test_motion_io.py`` checks them).
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np

from hppf_ros import __version__
from hppf_ros.model.params import BFVS, N_PARAMS
from hppf_ros.motion import predict as _predict
from hppf_ros.motion.bfv import action_primitives, bfv_columns
from hppf_ros.motion.io import read_model, write_model
from hppf_ros.motion.stats import APMError, KindModel, fit_kind

#: Predictions: equation (6) only, equation (7) only, or a per-particle mix of the two.
MODES = ("nbfv", "difference", "mix")


def default_model_path() -> Path:
    """Path of the shipped model file."""
    return Path(str(resources.files("hppf_ros") / "resources" / "apm" / "default.npz"))


class ActionPrimitiveModel:
    """Action primitive clusters for the 14 BFV kinds.

    Parameters: ``clusters`` C (per kind; fewer when a kind has fewer APs), ``length`` D
    (an AP is D + 1 BFVs: D to match on, the next one to predict), ``pca_components`` (an
    int count, or a float fraction of the variance to keep; the paper gives no number,
    0.999 keeps the small velocity directions that tell a rising limb from a falling one),
    ``seed`` (the EM initialisation), ``prior_count`` (pseudo-members of the covariance
    shrinkage, see :mod:`hppf_ros.motion.stats`).

    Fitted attributes: ``kinds_`` (BFV name -> :class:`KindModel`), ``n_aps_`` (name ->
    training APs), ``training_names_``, ``rate_hz_``, ``package_version_``.
    """

    def __init__(self, clusters: int = 80, length: int = 3,
                 pca_components: int | float = 0.999, seed: int = 0,
                 prior_count: float = 4.0) -> None:
        self.clusters = clusters
        self.length = length
        self.pca_components = pca_components
        self.seed = seed
        self.prior_count = prior_count

    # -- learning -------------------------------------------------------------------------

    def fit(self, sequences: list[np.ndarray], rate_hz: float = 20.0,
            names: list[str] | None = None) -> ActionPrimitiveModel:
        """Train all 14 BFV kinds on parameter sequences ``(T, 24)`` sampled at ``rate_hz``.

        APs are cut inside each sequence (never across two); ``names`` (one per sequence,
        e.g. clip names) are recorded in the model.
        """
        if isinstance(self.clusters, bool) or not isinstance(self.clusters, int) \
                or self.clusters < 1:
            raise APMError(f"clusters: expected an integer >= 1, got {self.clusters!r}")
        if isinstance(self.length, bool) or not isinstance(self.length, int) or self.length < 1:
            raise APMError(f"length: expected an integer D >= 1, got {self.length!r}")
        if not rate_hz > 0:
            raise APMError(f"rate_hz: expected a positive rate, got {rate_hz!r}")
        if self.prior_count < 0:
            raise APMError(f"prior_count: expected >= 0, got {self.prior_count!r}")
        seqs = [self._check_sequence(s, i) for i, s in enumerate(sequences)]
        if names is None:
            names = [f"sequence_{i}" for i in range(len(seqs))]
        if len(names) != len(seqs):
            raise APMError(f"fit: {len(names)} names for {len(seqs)} sequences")
        kinds: dict[str, KindModel] = {}
        n_aps: dict[str, int] = {}
        for name in BFVS:
            cols = bfv_columns(name)
            parts = [action_primitives(s[:, cols], self.length) for s in seqs]
            first = np.concatenate([f for f, _ in parts])
            nbfv = np.concatenate([n for _, n in parts])
            if len(first) == 0:
                raise APMError(f"fit: no action primitives: every sequence is shorter than "
                               f"D + 1 = {self.length + 1} frames")
            n_aps[name] = len(first)
            kinds[name] = fit_kind(name, cols, first, nbfv, self.clusters,
                                   self.pca_components, self.seed, self.prior_count)
        self.kinds_ = kinds
        self.n_aps_ = n_aps
        self.training_names_ = [str(n) for n in names]
        self.rate_hz_ = float(rate_hz)
        self.package_version_ = __version__
        return self

    @staticmethod
    def _check_sequence(seq: np.ndarray, i: int) -> np.ndarray:
        arr = np.asarray(seq, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != N_PARAMS:
            raise APMError(f"fit: sequence {i}: expected (T, {N_PARAMS}) parameters, "
                           f"got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise APMError(f"fit: sequence {i}: contains non-finite values")
        return arr

    # -- using ----------------------------------------------------------------------------

    def _fitted(self) -> dict[str, KindModel]:
        kinds = getattr(self, "kinds_", None)
        if kinds is None:
            raise APMError("action primitive model is not fitted: call fit() or load()")
        return kinds

    @property
    def fitted(self) -> bool:
        """True once :meth:`fit` or :meth:`load` has given the model its clusters."""
        return getattr(self, "kinds_", None) is not None

    def kind(self, bfv_name: str) -> KindModel:
        """The trained clusters of one BFV kind."""
        kinds = self._fitted()
        if bfv_name not in kinds:
            raise APMError(f"unknown BFV {bfv_name!r}; this model has {list(kinds)}")
        return kinds[bfv_name]

    def n_clusters(self, bfv_name: str) -> int:
        """Clusters actually used for one BFV kind (``<= clusters``)."""
        return self.kind(bfv_name).n_clusters

    def _check_query(self, history: np.ndarray | None,
                     current: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        cur = np.asarray(current)
        if cur.ndim != 2 or cur.shape[1] != N_PARAMS:
            raise APMError(f"current: expected (P, {N_PARAMS}) particles, got {cur.shape}")
        need = self.length - 1
        hist = np.zeros((0, N_PARAMS)) if history is None else np.asarray(history)
        if hist.ndim not in (2, 3) or hist.shape[-1] != N_PARAMS or hist.shape[-2] < need \
                or (hist.ndim == 3 and hist.shape[0] != cur.shape[0]):
            raise APMError(f"history: expected ({need}+, {N_PARAMS}) tracker estimates or "
                           f"(P={cur.shape[0]}, {need}+, {N_PARAMS}), oldest first, "
                           f"got {hist.shape}")
        return hist, cur

    def match(self, history: np.ndarray | None, current: np.ndarray,
              bfv_names: tuple[str, ...] | None = None
              ) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Best-matching cluster per particle, per BFV kind.

        The particle's current AP is the previous ``D - 1`` frames of ``history``
        (``(H, 24)`` shared, or ``(P, H, 24)``, oldest first; the last ``D - 1`` rows are
        used) followed by the particle's own BFV from ``current (P, 24)``. Returns
        ``{bfv: (cluster_ids (P,) int, similarity (P,))}`` for ``bfv_names`` (default all).
        """
        hist, cur = self._check_query(history, current)
        names = tuple(self._fitted()) if bfv_names is None else bfv_names
        return {n: _predict.match(self.kind(n), hist, cur) for n in names}

    def predict(self, bfv_name: str, history: np.ndarray | None, current: np.ndarray,
                rng: np.random.Generator, heating: float = 1.0, mode: str = "mix",
                difference_probability: float = 0.5) -> np.ndarray:
        """Draw each particle's next BFV ``(P, k)`` from its best-matching cluster.

        ``mode`` ``"nbfv"``: equation (6), ``mean_NBFV + H L_NBFV e``; ``"difference"``:
        equation (7), ``p + mean_diff + H L_diff e``; ``"mix"``: per particle, equation (7)
        with ``difference_probability``, else (6) (see :mod:`hppf_ros.motion.switching` for
        why both). ``heating`` H = 0 gives the cluster means. Draws, in this order:
        ``rng.standard_normal((P, k))``, then in ``"mix"`` mode ``rng.random(P)``.
        """
        if mode not in MODES:
            raise APMError(f"mode: expected one of {MODES}, got {mode!r}")
        hist, cur = self._check_query(history, current)
        kind = self.kind(bfv_name)
        ids, _sim = _predict.match(kind, hist, cur)
        p, k = cur.shape[0], len(kind.columns)
        noise = rng.standard_normal((p, k))
        if mode == "mix":
            use_diff = rng.random(p) < difference_probability
        else:
            use_diff = np.full(p, mode == "difference")
        out = _predict.draw(kind, ids, cur[:, kind.columns].astype(float), noise, use_diff,
                            float(heating))
        return out.astype(cur.dtype if np.issubdtype(cur.dtype, np.floating) else float)

    # -- storage --------------------------------------------------------------------------

    def metadata(self) -> dict[str, Any]:
        """Hyper-parameters and training record (what the model file stores besides arrays)."""
        kinds = self._fitted()
        return {
            "clusters": self.clusters, "length": self.length,
            "pca_components": self.pca_components, "seed": self.seed,
            "prior_count": float(self.prior_count), "rate_hz": self.rate_hz_,
            "package_version": self.package_version_,
            "training_names": list(self.training_names_),
            "n_aps": [self.n_aps_[n] for n in kinds],
        }

    def save(self, path: str | Path) -> None:
        """Write the fitted model to an npz (no pickle; see :mod:`hppf_ros.motion.io`)."""
        write_model(path, self._fitted(), self.metadata())

    @classmethod
    def load(cls, path: str | Path) -> ActionPrimitiveModel:
        """Read a model written by :meth:`save`; errors name the file."""
        kinds, meta = read_model(path)
        model = cls(clusters=meta["clusters"], length=meta["length"],
                    pca_components=meta["pca_components"], seed=meta["seed"],
                    prior_count=meta["prior_count"])
        bad = [n for n, k in kinds.items() if k.length != model.length]
        if bad:
            raise APMError(f"{path}: BFV kinds {bad} do not have the file's D={model.length}")
        if len(meta["n_aps"]) != len(kinds):
            raise APMError(f"{path}: n_aps has {len(meta['n_aps'])} entries for "
                           f"{len(kinds)} BFV kinds")
        model.kinds_ = kinds
        model.n_aps_ = dict(zip(kinds, meta["n_aps"], strict=True))
        model.training_names_ = meta["training_names"]
        model.rate_hz_ = meta["rate_hz"]
        model.package_version_ = meta["package_version"]
        return model


def load_default() -> ActionPrimitiveModel:
    """The shipped model (every shipped CMU clip, 20 fps, C = 80, D = 3, seed 0)."""
    path = default_model_path()
    if not path.is_file():
        raise APMError(f"{path}: the shipped action primitive model is missing; "
                       f"rebuild it with `hppf train-apm --shipped --out {path} --force`")
    return ActionPrimitiveModel.load(path)
