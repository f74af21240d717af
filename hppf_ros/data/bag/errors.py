"""The one exception type of the bag tools."""

from __future__ import annotations


class BagError(RuntimeError):
    """A bag cannot be written or read; the message names the bag (and topic, if any)."""
