"""Built-in meshes kept on disk between processes: what trimesh made once is read back, not made again.

A process's first render of a built-in icosphere, UV sphere, torus or cylinder pays trimesh's construction
(an icosphere of 20480 triangles takes about 12 ms, more than half a warm render of it at 1024^2; one of 1.3M
triangles about 0.8 s).  Like drjit's kernel cache (``~/.drjit``), adsref keeps what it made, one file per mesh
under ``meshes/`` of the cache directory: ``$ADSREF_CACHE_DIR`` (``off`` turns the cache off), else
``$XDG_CACHE_HOME/adsref``, else ``~/.cache/adsref``.  A file (``.npys``) is its arrays' names as a NumPy
``.npy`` record, then each array as one: read back in about 1 ms, where a ``.npz`` (a zip archive) took 5.

- A file's name is a hash of the built-in's name and parameters, the trimesh installed (its modules' sizes and
  times) and this package's mesh code (the source of :mod:`adsref.geometry.meshes`), so a new trimesh or a
  changed construction never reads an old file.
- A mesh is kept where making it took at least :data:`MIN_BUILD_SECONDS` (reading 20480 triangles back takes
  about 1 ms) and its arrays hold at most :data:`MAX_BYTES`.
- A file is read without pickles and checked (its arrays, their shapes and types, the face indices in range);
  anything else is made again and the file rewritten.  Files are written under a temporary name and renamed
  into place, so processes making the same mesh at once never read half a file.
- Beside each mesh, an object's world-space shape (:func:`object_path`): its vertices under the object's transform,
  faces, vertex normals and face normals, as :func:`adsref.geometry.world.build_geometry` makes them (some 10 ms
  for that icosphere in a fresh process, where the mesh itself is read in 1), named by the mesh, the transform,
  the normals mode and the source of the geometry modules too.
- All meshes together hold at most :data:`MESH_BYTES`, all object shapes :data:`OBJECT_BYTES`: past that the
  least recently used (written or read) go, so a sweep of a built-in's parameters or of an object's transform,
  which makes one file per value, never fills the disk.
- The cache is an optimisation only: a directory that cannot be made or written leaves the mesh made as
  before, silently.  The arrays read back are the ones written, bit for bit.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.util
import os
from pathlib import Path

import numpy as np

from adsref.files import atomic_path
from adsref.scene.model import MeshData

MIN_BUILD_SECONDS = 0.002
MAX_BYTES = 256 << 20
MESH_BYTES = 1 << 30       # all meshes together: past it the least recently used are removed
OBJECT_BYTES = 512 << 20   # all object shapes together, likewise
_FIELDS = ("vertices", "faces", "normals", "uv")
_OBJECT_FIELDS = _FIELDS + ("face_normals",)


def cache_dir() -> Path | None:
    """The directory of cached meshes, or None where ``ADSREF_CACHE_DIR=off``."""
    root = os.environ.get("ADSREF_CACHE_DIR")
    if root is not None and root.strip().lower() in ("off", "0", "no", "false"):
        return None
    if not root:
        root = os.path.join(os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache"),
                            "adsref")
    return Path(root) / "meshes"


@functools.cache
def _code_version() -> str | None:
    """A fingerprint of the code that makes the meshes, taken once per process without importing trimesh (under a
    millisecond): the name, size and modification time of trimesh's top-level modules (where its primitives are
    made; an upgrade rewrites them), and a hash of :mod:`adsref.geometry.meshes`' source; None (no cache) where
    either cannot be read (the sources of :mod:`adsref.geometry.normals` and :mod:`adsref.geometry.world` too: they
    make the objects' world-space shapes)."""
    spec = importlib.util.find_spec("trimesh")
    entries = []
    try:
        if spec is not None and spec.origin:   # its top-level modules (creation, remesh, grouping, ...)
            with os.scandir(Path(spec.origin).parent) as it:
                for e in it:
                    if e.name.endswith(".py"):
                        st = e.stat()
                        entries.append(f"{e.name}:{st.st_size}:{st.st_mtime_ns}")
        here = Path(__file__).parent
        source = b"".join((here / f).read_bytes() for f in ("meshes.py", "normals.py", "world.py"))
    except OSError:
        return None
    entries.sort()
    return hashlib.sha256("\n".join(entries).encode() + source).hexdigest()


def path_for(name: str, params: dict) -> Path | None:
    """Where the built-in ``name`` with ``params`` is kept (None: the cache is off)."""
    root, code = cache_dir(), _code_version()
    if root is None or code is None:
        return None
    key = repr((name, sorted((k, repr(v)) for k, v in params.items()), code))
    return root / f"{name}-{hashlib.sha256(key.encode()).hexdigest()[:24]}.npys"


def object_path(name: str, params: dict, matrix: np.ndarray, normals: str) -> Path | None:
    """Where the world-space shape of an object made of the built-in ``name`` (``params``) under the model
    ``matrix`` (4 x 4 float64, by its bytes) with vertex normals by ``normals`` is kept (None: the cache is off)."""
    base = path_for(name, params)
    if base is None:
        return None
    key = repr((base.name, np.ascontiguousarray(matrix, dtype=np.float64).tobytes().hex(), normals))
    return base.with_name(f"{name}-object-{hashlib.sha256(key.encode()).hexdigest()[:24]}.npys")


def load_object(path: Path | None) -> dict | None:
    """The world-space shape kept at ``path`` (``vertices``, ``faces``, ``normals``, ``face_normals`` and ``uv``
    where the mesh has them), or None where there is none or the file is not one :func:`store_object` wrote."""
    arrays = _read(path, _OBJECT_FIELDS)
    if arrays is None or not _valid({k: arrays[k] for k in _FIELDS if k in arrays}):
        return None
    fn = arrays.get("face_normals")
    if fn is None or fn.dtype != np.float64 or fn.shape != arrays["faces"].shape or "normals" not in arrays:
        return None
    _touch(path)
    return arrays


def store_object(path: Path | None, arrays: dict, seconds: float) -> bool:
    """Keep an object's world-space shape ``arrays`` (made in ``seconds``, as :func:`load_object` returns them) at
    ``path`` where it is worth it; True if it was written."""
    return _write(path, {k: a for k, a in arrays.items() if a is not None}, seconds, objects=True)


def _touch(path: Path) -> None:
    """Mark a file read back as recently used: the last to go (:func:`_trim`)."""
    try:
        os.utime(path)
    except OSError:
        pass


def _trim(root: Path, keep: Path, objects: bool) -> None:
    """Remove the least recently used object shapes (``objects``) or meshes (by modification time: written or
    read) until all of them hold at most :data:`OBJECT_BYTES` or :data:`MESH_BYTES` (a sweep of transforms, or
    of a built-in's parameters, would otherwise leave a file per value)."""
    budget = OBJECT_BYTES if objects else MESH_BYTES
    try:
        files = []
        with os.scandir(root) as it:
            for e in it:
                if e.name.endswith(".npys") and ("-object-" in e.name) == objects:
                    st = e.stat()
                    files.append((st.st_mtime_ns, st.st_size, Path(e.path)))
        total = sum(size for _, size, _ in files)
        for _, size, path in sorted(files, key=lambda f: f[0]):
            if total <= budget:
                break
            if path != keep:
                path.unlink(missing_ok=True)
                total -= size
    except OSError:
        pass


def _read(path: Path | None, fields: tuple) -> dict | None:
    if path is None:
        return None
    try:
        with open(path, "rb") as fh:
            names = np.load(fh, allow_pickle=False)
            if names.dtype.kind != "U" or names.ndim != 1 or len(names) > len(fields) \
                    or not set(map(str, names)) <= set(fields):
                return None
            return {str(k): np.load(fh, allow_pickle=False) for k in names}
    except (OSError, ValueError, EOFError):
        return None


def _write(path: Path | None, arrays: dict, seconds: float, objects: bool) -> bool:
    """Write ``arrays`` to ``path`` where making them took ``seconds`` or more, then keep the files of its kind
    (object shapes or meshes) within their budget (:func:`_trim`); True if it was written."""
    if path is None or seconds < MIN_BUILD_SECONDS or sum(a.nbytes for a in arrays.values()) > MAX_BYTES:
        return False
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:
            with open(tmp, "wb") as fh:
                write_arrays(fh, arrays)
    except Exception:   # noqa: BLE001  (an optimisation: an unwritable cache leaves the mesh as it was made)
        return False
    _trim(path.parent, path, objects)
    return True


def load(path: Path | None) -> MeshData | None:
    """The mesh kept at ``path``, or None where there is none or the file is not one this module wrote."""
    arrays = _read(path, _FIELDS)
    if arrays is None or not _valid(arrays):
        return None
    _touch(path)
    return MeshData(vertices=arrays["vertices"], faces=arrays["faces"], normals=arrays.get("normals"),
                    uv=arrays.get("uv"))


def _valid(a: dict) -> bool:
    """The arrays :func:`store` writes: float64 vertices (V, 3), int64 faces (F, 3) indexing them, float64 normals
    (V, 3) and UVs (V, 2) where present, nothing else."""
    if not {"vertices", "faces"} <= set(a) <= set(_FIELDS):
        return False
    v, f = a["vertices"], a["faces"]
    if v.dtype != np.float64 or v.ndim != 2 or v.shape[1] != 3 or f.dtype != np.int64 or f.ndim != 2 \
            or f.shape[1] != 3 or (f.size and (f.min() < 0 or f.max() >= len(v))):
        return False
    return all(a[k].dtype == np.float64 and a[k].shape == (len(v), width)
               for k, width in (("normals", 3), ("uv", 2)) if k in a)


def write_arrays(fh, arrays: dict) -> None:
    """The ``.npys`` layout :func:`load` reads: the names, then each array, as NumPy ``.npy`` records."""
    np.save(fh, np.array(list(arrays), dtype=str), allow_pickle=False)
    for a in arrays.values():
        np.save(fh, a, allow_pickle=False)


def store(path: Path | None, mesh: MeshData, seconds: float) -> bool:
    """Keep ``mesh`` (made in ``seconds``) at ``path`` where it is worth it; True if it was written."""
    arrays = {k: getattr(mesh, k) for k in _FIELDS if getattr(mesh, k) is not None}
    if mesh.ka is not None or mesh.kd is not None or mesh.ks is not None or mesh.colors is not None \
            or mesh.texture is not None:
        return False   # built-ins carry none: not a mesh this cache describes
    return _write(path, arrays, seconds, objects=False)
