"""The scene's vocabulary of limits: byte counts and the memory budget, the built-in meshes' parameters (their
names, kinds and ranges, defaults) and the triangles they give, the mesh file suffixes, and the refusal of a
built-in whose generation would exceed the budget.

The loader (:mod:`adsref.scene.load`) validates against these, geometry (:mod:`adsref.geometry.meshes`) generates
from them, and the render's estimate (:mod:`adsref.pipeline.budget`) counts with them; the budget: ``render.max_memory``
(bytes), else ``ADSREF_MAX_MEMORY`` (``"8G"``, ``"512 MiB"``, ``3e9``), else :data:`SHARE` of the memory available
now: the smallest of ``MemAvailable``, the cgroup's ``memory.max - memory.current`` and the address-space limit
(``RLIMIT_AS``) less what the process has mapped.
"""

from __future__ import annotations

import os
import re
import resource

from adsref.errors import SceneError

SHARE = 0.8
MIB = 1 << 20
_UNITS = {"": 1, "b": 1, "k": 1e3, "kb": 1e3, "kib": 1 << 10, "m": 1e6, "mb": 1e6, "mib": 1 << 20,
          "g": 1e9, "gb": 1e9, "gib": 1 << 30, "t": 1e12, "tb": 1e12, "tib": 1 << 40}
# generation peak per triangle (VmHWM of trimesh.creation / numpy for 1-2M triangles, rounded up)
GENERATION_PER_TRIANGLE = {"plane": 100, "sphere": 160, "uv_sphere": 600, "box": 0, "cylinder": 400, "torus": 200}
BUILTIN_PARAMS: dict[str, dict[str, tuple[str, float, float]]] = {
    "plane": {"size": ("float", 0, 1e30), "subdivisions": ("int", 1, 4096)},
    "sphere": {"radius": ("float", 0, 1e30), "subdivisions": ("int", 0, 10)},
    "uv_sphere": {"radius": ("float", 0, 1e30), "rings": ("int", 2, 2048), "segments": ("int", 3, 2048)},
    "box": {"size": ("float", 0, 1e30)},
    "cylinder": {"radius": ("float", 0, 1e30), "height": ("float", 0, 1e30), "sections": ("int", 3, 1 << 22)},
    "torus": {"major_radius": ("float", 0, 1e30), "minor_radius": ("float", 0, 1e30),
              "major_sections": ("int", 3, 4096), "minor_sections": ("int", 3, 4096)},
}
BUILTIN_DEFAULTS = {"plane": {"subdivisions": 1}, "sphere": {"subdivisions": 4}, "uv_sphere": {"rings": 32, "segments": 64},
                    "box": {}, "cylinder": {"sections": 32}, "torus": {"major_sections": 48, "minor_sections": 24}}


MESH_SUFFIXES = {".obj", ".ply", ".stl", ".glb", ".gltf", ".off"}



class MemoryBudgetError(SceneError):
    """A render or mesh whose estimated peak memory exceeds the budget (exit 2: the scene asks for too much)."""


def human(n: float) -> str:
    """Bytes in binary units: ``1.5 GiB``."""
    for unit, size in (("TiB", 1 << 40), ("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)):
        if abs(n) >= size:
            return f"{n / size:.3g} {unit}"
    return f"{int(n)} B"


def parse_bytes(value) -> int:
    """A byte count: a positive number, or a string such as ``"8G"``, ``"512 MiB"``, ``"3e9"`` (k/M/G/T decimal,
    KiB/MiB/GiB/TiB binary)."""
    if isinstance(value, bool):
        raise ValueError(f"expected a byte count (a number or a string such as \"8 GiB\"), got {value!r}")
    if isinstance(value, (int, float)):
        number, unit = float(value), ""
    elif isinstance(value, str):
        m = re.fullmatch(r"\s*([0-9.]+(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z]*)\s*", value)
        if not m or m.group(2).lower() not in _UNITS:
            raise ValueError(f"expected a byte count such as \"8 GiB\", \"512M\" or 3e9, got \"{value}\"")
        number, unit = float(m.group(1)), m.group(2).lower()
    else:
        raise ValueError(f"expected a byte count (a number or a string such as \"8 GiB\"), got {type(value).__name__}")
    n = number * _UNITS[unit]
    if not (n >= 1 and n < 2 ** 63):
        raise ValueError(f"expected a byte count between 1 and 2^63, got {value!r}")
    return int(n)


def available_memory() -> int:
    """Bytes this process can still get: min(MemAvailable, cgroup memory.max - memory.current, RLIMIT_AS - VmSize).

    Read on every render (the budget is checked before any allocation), so each file is read in one binary read and
    ``/proc/self/status`` only where an address-space limit is set."""
    limits = []
    meminfo = _read_kib("/proc/meminfo", b"MemAvailable:")
    if meminfo is not None:
        limits.append(meminfo)
    cg_max = _read_bytes("/sys/fs/cgroup/memory.max")
    if cg_max is not None and cg_max.strip() != b"max":
        current = _read_bytes("/sys/fs/cgroup/memory.current")
        try:
            limits.append(int(cg_max) - int(current))
        except (TypeError, ValueError):
            pass
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        vm_size = _read_kib("/proc/self/status", b"VmSize:")
        if vm_size is not None:
            limits.append(soft - vm_size)
    if not limits:   # not Linux: the physical memory
        limits.append(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    return max(0, min(limits))


def _read_bytes(path: str) -> bytes | None:
    try:
        with open(path, "rb") as fh:
            return fh.read()
    except OSError:
        return None


def _read_kib(path: str, key: bytes) -> int | None:
    """The value in kB of the line ``key`` of a ``/proc`` file (``MemAvailable:   123 kB``), in bytes."""
    for line in (_read_bytes(path) or b"").splitlines():
        if line.startswith(key):
            try:
                return int(line.split()[1]) * 1024
            except (ValueError, IndexError):
                return None
    return None


def budget(max_memory: int | None = None) -> tuple[int, str]:
    """The budget in bytes and where it comes from: ``max_memory``, else ``ADSREF_MAX_MEMORY``, else SHARE of
    :func:`available_memory`."""
    if max_memory is not None:
        return int(max_memory), "render.max_memory"
    env = os.environ.get("ADSREF_MAX_MEMORY")
    if env:
        try:
            return parse_bytes(env), "ADSREF_MAX_MEMORY"
        except ValueError as exc:
            raise SceneError("ADSREF_MAX_MEMORY", "", str(exc)) from None
    return int(SHARE * available_memory()), f"{SHARE:.0%} of the memory available"


def builtin_triangles(name: str, params: dict) -> int:
    """Triangles a built-in will have: plane ``2 n^2``, icosphere ``20 * 4^s``, uv_sphere ``2 s' (r' - 2)`` (trimesh's
    counts: ``r' = r`` rounded up to even, ``s' = 2 s`` rounded up to a multiple of 4), box 12, cylinder ``4 s``,
    torus ``2 M m``."""
    p = {**BUILTIN_DEFAULTS[name], **params}
    if name == "plane":
        return 2 * p["subdivisions"] ** 2
    if name == "sphere":
        return 20 * 4 ** p["subdivisions"]
    if name == "uv_sphere":   # trimesh rounds both counts up to even and doubles the segments; poles drop 2 s'
        rings, sections = p["rings"] + p["rings"] % 2, 2 * (p["segments"] + p["segments"] % 2)
        return 2 * sections * (rings - 2)
    if name == "cylinder":
        return 4 * p["sections"]
    if name == "torus":
        return 2 * p["major_sections"] * p["minor_sections"]
    return 12
def check_mesh_generation(name: str, params: dict, source: str, keypath: str, max_memory: int | None = None) -> None:
    """Refuse a built-in whose generation would exceed the budget, before it is generated."""
    tris = builtin_triangles(name, params)
    need = GENERATION_PER_TRIANGLE[name] * tris
    limit, where = budget(max_memory)
    if need > limit:
        raise MemoryBudgetError(source, keypath, f"built-in {name} {params} has {tris} triangles; making it needs "
                                f"about {human(need)}, over the memory budget of {human(limit)} ({where})")
