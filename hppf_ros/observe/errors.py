"""The observation layer's own exception type."""

from __future__ import annotations


class ObserveError(ValueError):
    """An image, background set or setting is unusable; the message names the camera."""
