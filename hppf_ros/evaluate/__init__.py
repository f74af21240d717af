"""HumanEva error metrics (humaneva.md section 5): 3D in mm, 2D in pixels, paper or toolbox."""

from hppf_ros.evaluate.metrics import (
    MODES,
    Mode,
    PoseErrors,
    Projector,
    error_2d,
    error_3d,
    error_pixels,
    summarise_errors,
)

__all__ = [
    "MODES",
    "Mode",
    "PoseErrors",
    "Projector",
    "error_2d",
    "error_3d",
    "error_pixels",
    "summarise_errors",
]
