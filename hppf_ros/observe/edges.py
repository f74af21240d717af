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

"""Sobel edge mask and a smoothed edge-proximity map.

Normalisation. The paper uses "Sobel edge images with a 0.02 threshold"; its code is
MATLAB, whose ``edge(I, 'sobel', 0.02)`` filters the [0, 1] grey image with the Sobel
kernel divided by 8 and marks pixels whose gradient magnitude exceeds the threshold
(strictly). We keep that fixed normalisation: magnitude = |Sobel 3x3 of grey in [0, 1]| / 8,
i.e. grey-level change per pixel, so a step of height ``h`` reads ``h / 2`` on the two
pixels either side of it and 0.02 means a step of more than 0.04 (about 10 grey levels)
in every frame, independent of the image content. (Dividing by the maximum possible
magnitude, sqrt(20) for this kernel on [0, 1], would be equally frame-independent but
lowers the effective threshold 1.8 times: with independent sensor noise of 5 grey levels
per channel, 15 % of flat pixels would become edges, against 0.2 % here.) MATLAB's
optional edge thinning is not done: the likelihood reads the smoothed proximity map
below, which does not need one-pixel-wide edges. Borders are replicated, as MATLAB's
``imfilter(..., 'replicate')``.

Proximity. Counting outline points that land exactly on an edge pixel is brittle (a
one-pixel projection error flips the match), so each frame also gets
``exp(-d / scale)`` with ``d`` the Euclidean distance (pixels) to the nearest edge pixel:
1 on edges, 1/e at ``scale`` pixels, 0 when the frame has no edges at all.
"""

from __future__ import annotations

import cv2
import numpy as np

#: Divisor of the raw 3x3 Sobel response on a [0, 1] image (MATLAB ``edge`` convention).
SOBEL_NORMALISER = 8.0


def grey(image: np.ndarray) -> np.ndarray:
    """uint8 grey image of a uint8 RGB image (ITU-R 601 weights, as MATLAB ``rgb2gray``)."""
    return cv2.cvtColor(image, cv2.COLOR_RGB2GRAY)


def gradient_magnitude(grey_image: np.ndarray) -> np.ndarray:
    """Normalised Sobel gradient magnitude ``(H, W)`` float32 of a uint8 grey image."""
    scale = 1.0 / (SOBEL_NORMALISER * 255.0)
    gx = cv2.Sobel(grey_image, cv2.CV_32F, 1, 0, ksize=3, scale=scale,
                   borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(grey_image, cv2.CV_32F, 0, 1, ksize=3, scale=scale,
                   borderType=cv2.BORDER_REPLICATE)
    return cv2.magnitude(gx, gy)


def non_edges(grey_image: np.ndarray, threshold: float) -> np.ndarray:
    """uint8 mask, 255 where the normalised magnitude is <= ``threshold`` (not an edge).

    This polarity is what ``cv2.distanceTransform`` wants (distance to the nearest 0).
    """
    return cv2.compare(gradient_magnitude(grey_image), float(threshold), cv2.CMP_LE)


def edge_mask(image: np.ndarray, threshold: float) -> np.ndarray:
    """Edge mask ``(H, W)`` uint8 0/1 of a uint8 RGB image: magnitude > ``threshold``."""
    return (non_edges(grey(image), threshold) == 0).view(np.uint8)


def proximity(non_edge: np.ndarray, scale_px: float) -> np.ndarray:
    """``exp(-d / scale_px)`` ``(H, W)`` float32, ``d`` = distance to the nearest 0 pixel."""
    if cv2.countNonZero(non_edge) == non_edge.size:
        return np.zeros(non_edge.shape, np.float32)
    dist = cv2.distanceTransform(non_edge, cv2.DIST_L2, cv2.DIST_MASK_5)
    return cv2.exp(dist * np.float32(-1.0 / scale_px))
