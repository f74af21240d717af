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
from hppf_ros.likelihood.parts import PARTITION_PARTS, part_ids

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
