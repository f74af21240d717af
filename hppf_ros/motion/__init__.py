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
