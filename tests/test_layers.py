"""The package's layers, in order, and no import cycle, function-level imports included.

Every module of ``adsref`` is parsed (``ast``) and every ``import`` in it collected, those inside
functions too (a lazy import is still a dependency: it only hides a cycle until the function runs); only
an ``if TYPE_CHECKING:`` block's imports are left out (a type for annotations, never imported at run
time).  The module graph
must be acyclic (networkx), and each module may import only modules of its own layer or a lower one
(:data:`LAYERS`, lowest first; a module belongs to the longest prefix that names it).  No function is longer
than :data:`MAX_FUNCTION_LINES` lines.
"""

from __future__ import annotations

import ast
from pathlib import Path

import networkx as nx

import adsref

ROOT = Path(adsref.__file__).parent
MAX_FUNCTION_LINES = 80

# lowest first; a module may import its own layer and those below it
LAYERS: list[tuple[str, ...]] = [
    # leaves: errors, output files and image files, the JSON schemas, sRGB, the array namespace the maths is
    # written over, the backends' interfaces and drjit's runtime
    ("errors", "files", "images", "schemas", "materials.colors", "backends.arrays", "backends.base",
     "backends.runtime"),
    ("scene",),                      # the scene's model and vocabulary (limits, built-in meshes, model specs)
    ("materials.textures",),         # texture images, read and fitted as geometry is built
    ("geometry",),
    ("materials", "lights"),
    ("pipeline", "shaders", "shadows"),
    ("backends",),
    ("pipeline.render",),            # render(): the composition root of the stages and their backend
    ("",),                           # the package itself (adsref/__init__.py: the public names)
    ("report", "export"),
    ("harness",),
    ("engines",),                    # the real engines (browsers, Blender) and their report, against harness and readings
    ("fitting",),                    # adsref fit: the classic parameters fitted to Mitsuba or an image
    ("sweep", "studies", "testing"),
    ("cli", "comparison", "mitsuba_bridge"),
]


def modules() -> dict[str, Path]:
    """``adsref``'s modules by dotted name (a package by its own name), without the ``adsref.`` prefix."""
    out = {}
    for path in ROOT.rglob("*.py"):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def _imported(name: str, path: Path, tree: ast.AST, known: dict) -> set[str]:
    """The adsref modules that module ``name`` imports anywhere in its ``tree``."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = set()
    for node in _walk(tree):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".") if package else []
                up = up[:len(up) - node.level + 1]
                base = ".".join(["adsref", *up, *([base] if base else [])])
            targets = [base] + [f"{base}.{a.name}" for a in node.names]
        else:
            continue
        for target in targets:
            if target != "adsref" and not target.startswith("adsref."):
                continue
            mod = target.removeprefix("adsref").removeprefix(".")
            while mod and mod not in known:
                mod = mod.rpartition(".")[0]
            if mod != name and (mod in known):
                found.add(mod)
    return found


def _walk(node: ast.AST):
    """``ast.walk`` without the bodies of ``if TYPE_CHECKING:`` blocks (their ``else`` kept)."""
    yield node
    for child in ast.iter_child_nodes(node):
        if isinstance(child, ast.If) and ast.unparse(child.test) in ("TYPE_CHECKING", "typing.TYPE_CHECKING"):
            for sub in child.orelse:
                yield from _walk(sub)
            continue
        yield from _walk(child)


def import_graph() -> nx.DiGraph:
    known = modules()
    graph = nx.DiGraph()
    for name, path in known.items():
        graph.add_node(name)
        tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
        graph.add_edges_from((name, dep) for dep in _imported(name, path, tree, known))
    return graph


def layer_of(module: str) -> int:
    """The index in :data:`LAYERS` of the longest prefix naming ``module``."""
    best, level = -1, None
    for i, prefixes in enumerate(LAYERS):
        for prefix in prefixes:
            if (module == prefix or module.startswith(prefix + ".") or prefix == "") and len(prefix) > best:
                best, level = len(prefix), i
    assert level is not None, f"adsref.{module} is in no layer of LAYERS"
    return level


def test_no_import_cycle():
    graph = import_graph()
    cycles = [sorted(c) for c in nx.strongly_connected_components(graph) if len(c) > 1]
    assert not cycles, f"import cycles (function-level imports included): {cycles}"


def test_layers_import_only_downwards():
    graph = import_graph()
    up = sorted(f"adsref.{a} -> adsref.{b}" for a, b in graph.edges if layer_of(b) > layer_of(a))
    assert not up, "imports of a higher layer:\n" + "\n".join(up)


def test_every_module_has_a_layer():
    for name in modules():
        layer_of(name)


def test_no_function_over_80_lines():
    long = []
    for name, path in modules().items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                lines = node.end_lineno - node.lineno + 1
                if lines > MAX_FUNCTION_LINES:
                    long.append(f"adsref.{name}.{node.name}: {lines} lines")
    assert not long, "functions over 80 lines:\n" + "\n".join(long)


def test_one_reader_of_the_backend_variable():
    """``ADSREF_BACKEND`` is read in one place, :mod:`adsref.backends.select`, which decides the backend once."""
    readers = sorted(name for name, path in modules().items()
                     if any(isinstance(node, ast.Constant) and node.value == "ADSREF_BACKEND"
                            for node in ast.walk(ast.parse(path.read_text(encoding="utf-8")))))
    assert readers == ["backends.select"]
