"""hppf_ros: markerless multi-camera 3D body tracking with the HPPF (Husz et al., 2007)."""

__version__ = "0.1.0"
