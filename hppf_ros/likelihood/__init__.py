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

"""Part, partition and global likelihoods of the HPPF, batched over particles.

``BodyLikelihood`` (``body``) is what the filters use; ``parts`` holds the per-part cue
terms and the partition-to-parts map, ``occlusion`` the depth-ordered relevance test,
``footprint`` the projected part quads (and an exact reference rasteriser), ``alignment``
the pixel counts of the global likelihood.
"""

from hppf_ros.likelihood.body import (
    MIN_REFERENCE_VISIBILITY,
    BodyLikelihood,
    CueTerms,
    EvaluationCounters,
    LikelihoodError,
    StageTimer,
)
from hppf_ros.likelihood.footprint import Footprints, footprints, rasterise_parts
from hppf_ros.likelihood.occlusion import covered
from hppf_ros.likelihood.parts import part_ids
from hppf_ros.model.shape import PARTITION_PARTS

__all__ = [
    "MIN_REFERENCE_VISIBILITY",
    "PARTITION_PARTS",
    "BodyLikelihood",
    "CueTerms",
    "EvaluationCounters",
    "Footprints",
    "LikelihoodError",
    "StageTimer",
    "covered",
    "footprints",
    "part_ids",
    "rasterise_parts",
]
