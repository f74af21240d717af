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

"""Per-camera observations for the likelihoods: foreground, edges, colour.

Computed once per frame and camera (``Observer.observe``), never per particle; the
likelihood reads them through the batched look-ups in ``sampling`` and ``colour``.
"""

from hppf_ros.observe.background import (
    ZERO_VARIANCE,
    AdaptiveBackground,
    GaussianBackground,
    log10_risk_for,
    remove_small_blobs,
)
from hppf_ros.observe.colour import (
    NO_LABEL,
    ColourQuantiser,
    bhattacharyya_coefficient,
    bhattacharyya_distance,
    histograms,
)
from hppf_ros.observe.edges import SOBEL_NORMALISER, edge_mask, gradient_magnitude, proximity
from hppf_ros.observe.errors import ObserveError
from hppf_ros.observe.observation import (
    Observation,
    Observer,
    Region,
    observe_frame_set,
    region_around,
)
from hppf_ros.observe.sampling import box_sums, pixel_index, sample, take

__all__ = [
    "NO_LABEL",
    "SOBEL_NORMALISER",
    "ZERO_VARIANCE",
    "AdaptiveBackground",
    "ColourQuantiser",
    "GaussianBackground",
    "Observation",
    "ObserveError",
    "Observer",
    "Region",
    "bhattacharyya_coefficient",
    "bhattacharyya_distance",
    "box_sums",
    "edge_mask",
    "gradient_magnitude",
    "histograms",
    "log10_risk_for",
    "observe_frame_set",
    "pixel_index",
    "proximity",
    "region_around",
    "remove_small_blobs",
    "sample",
    "take",
]
