"""The studies' layout and the harness's single integrator (issue 11): guards that fail when a study grows a
long function again, or a module writes out its own copy of the issue-1861 integrator or edits sys.path."""

from __future__ import annotations

import ast
import importlib
from pathlib import Path

import pytest

from adsref.studies import STUDIES

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("name", STUDIES)
def test_each_study_is_theory_measure_writeup_and_a_short_run(name):
    """Every study has the three parts, and no function in its folder is longer than 60 lines."""
    name = name.replace("-", "_")
    pkg = importlib.import_module(f"adsref.studies.{name}")
    for part in ("theory", "measure", "writeup"):
        importlib.import_module(f"adsref.studies.{name}.{part}")
    assert callable(pkg.run) and pkg.__doc__
    for path in (ROOT / "adsref" / "studies" / name).glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.FunctionDef):
                assert node.end_lineno - node.lineno + 1 <= 60, f"{path.name}: {node.name}"


def test_the_direct_integrator_is_written_once():
    """Only adsref/harness/mitsuba.py spells out ``emitter_samples`` (Mitsuba issue 1861) in the package and in
    comparisons/; everyone else uses DIRECT_DELTA / DIRECT_MIS."""
    spelled = [p.relative_to(ROOT).as_posix() for d in ("adsref", "comparisons") for p in (ROOT / d).rglob("*.py")
               if '"emitter_samples"' in p.read_text()]
    assert spelled == ["adsref/harness/mitsuba.py"]


def test_tests_and_comparisons_do_not_edit_sys_path():
    """They import each other as packages (adsref.testing.analytic, comparisons.stability_cases)."""
    offenders = [p.relative_to(ROOT).as_posix() for d in ("tests", "comparisons") for p in (ROOT / d).rglob("*.py")
                 if any(f"sys.path.{op}(" in p.read_text() for op in ("insert", "append", "extend"))
                 and p.name != Path(__file__).name]
    assert offenders == []
