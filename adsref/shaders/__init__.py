"""Shading: the ADS lighting model (:mod:`adsref.shaders.ads`) and the shading modes."""
