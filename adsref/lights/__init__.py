"""Lights: incident light at surface points (:mod:`adsref.lights.incident`), distance attenuation models, and the engines' spot falloff curves."""
