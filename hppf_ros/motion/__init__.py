"""Motion models: the action primitive model (APM) and the switching motion update.

* :mod:`.bfv`: body feature vectors (BFVs), the parameter subsets the motion models see;
* :mod:`.apm`: :class:`ActionPrimitiveModel`, trained from fitted parameter sequences
  (``fit``), queried per particle (``match``, ``predict``), stored as npz (``save``/``load``);
* :mod:`.switching`: :class:`MotionModel`, the per-particle switch between Gaussian
  diffusion and the APM prediction that the filters call level by level.
"""

from hppf_ros.motion.apm import ActionPrimitiveModel, APMError, default_model_path, load_default
from hppf_ros.motion.stats import KindModel
from hppf_ros.motion.switching import MotionModel, diffusion_sigma

__all__ = ["APMError", "ActionPrimitiveModel", "KindModel", "MotionModel",
           "default_model_path", "diffusion_sigma", "load_default"]
