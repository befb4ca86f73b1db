"""The Mitsuba 3 harness: the scene as a physically based Mitsuba scene, variant choice, and compare()."""
