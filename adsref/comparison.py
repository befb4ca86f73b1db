"""Public name of :mod:`adsref.harness.comparison`: ``from adsref.comparison import compare``."""

from adsref.harness.comparison import Comparison, compare  # noqa: F401

__all__ = ["Comparison", "compare"]
