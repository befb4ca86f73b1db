"""Every exception class of adsref survives pickle (a sweep's process pool and Dask send errors that way).

The classes are discovered, not listed: every module of the package is imported and every BaseException
subclass defined in adsref is checked, so a new class cannot be forgotten."""

from __future__ import annotations

import ast
import importlib
import inspect
import pickle
import pkgutil
import sys
from pathlib import Path

import adsref


def _exception_classes() -> list[type]:
    for mod in pkgutil.walk_packages(adsref.__path__, "adsref."):
        if mod.name.rsplit(".", 1)[-1] != "__main__":   # a script: it would run on import
            importlib.import_module(mod.name)
    found = set()
    for name, module in list(sys.modules.items()):
        if name == "adsref" or name.startswith("adsref."):
            for _, obj in inspect.getmembers(module, inspect.isclass):
                if issubclass(obj, BaseException) and obj.__module__.startswith("adsref"):
                    found.add(obj)
    return sorted(found, key=lambda c: f"{c.__module__}.{c.__qualname__}")


def _class_names_in_source() -> set[str]:
    """Names of module-level classes in adsref's source whose bases name an exception (``...Error``,
    ``...Exception``, ``...Interrupt``, ``...Warning``), found with ast, independently of the import above."""
    names = set()
    for path in Path(adsref.__file__).parent.rglob("*.py"):
        for node in ast.parse(path.read_text()).body:
            if isinstance(node, ast.ClassDef):
                bases = [ast.unparse(b).rsplit(".", 1)[-1] for b in node.bases]
                if any(b.endswith(("Error", "Exception", "Interrupt", "Warning")) for b in bases):
                    names.add(node.name)
    return names


def _instance(cls: type) -> BaseException:
    """An instance made with a distinct string for each required argument of the class's constructor."""
    params = [p for p in inspect.signature(cls.__init__).parameters.values()][1:]
    args = [f"arg{i}" for i, p in enumerate(params)
            if p.default is p.empty and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    return cls(*args)


def test_every_exception_class_pickles():
    classes = _exception_classes()
    names = {c.__name__ for c in classes}
    # the discovery finds at least every class the source declares on an exception base, and the known ones
    assert _class_names_in_source() <= names
    assert {"SceneError", "MemoryBudgetError", "OutputError", "OutputWriteError"} <= names
    for cls in classes:
        exc = _instance(cls)
        again = pickle.loads(pickle.dumps(exc))
        assert type(again) is cls
        assert str(again) == str(exc) and again.args == exc.args, cls
        assert vars(again) == vars(exc), cls
