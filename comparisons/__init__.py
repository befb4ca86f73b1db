"""Benchmarks and reports run from a source checkout (``python comparisons/NAME.py``).

A package so that the tests can import the stability catalogue as ``comparisons.stability_cases`` (the
repository root is on pytest's ``pythonpath``); the scripts import their siblings by name, which works
because a script's own directory is the first entry of ``sys.path``.
"""
