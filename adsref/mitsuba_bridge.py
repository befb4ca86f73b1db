"""Public name of the Mitsuba bridge (:mod:`adsref.harness.mitsuba`): ``from adsref.mitsuba_bridge import render_mitsuba``."""

from adsref.harness.mitsuba import *  # noqa: F401,F403
from adsref.harness.mitsuba import __all__  # noqa: F401
