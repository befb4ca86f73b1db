"""Fitting the classic parameters to physics or to any engine's image: ``adsref fit`` and :func:`adsref.fit`
(:mod:`adsref.fitting.run`)."""

from adsref.fitting.run import FitResult, fit  # noqa: F401
