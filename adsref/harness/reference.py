"""Mitsuba references identified by content: what Mitsuba sees of a scene, hashed, and the render kept on disk.

Two scenes whose Mitsuba translation is the same (:mod:`adsref.harness.mitsuba`
reads the world-space geometry, the camera, the image size, culling, the
specular model, the ambient colour and each light without its attenuation model
or spot falloff curve) give the same Mitsuba render at the same ``spp``,
``mode``, ``variant`` and ``specular``: a sweep renders it once.  The adsref-only
settings are those the bridge never reads: ``render.ssaa``, ``shading``,
``interpolation``, ``geometry_precision``, ``background`` (Mitsuba hides its
emitters and the metrics cover covered pixels), ``max_memory``, ``shadows`` and
``shadow_map`` (Mitsuba always traces shadows; adsref's choice is a note and a
measured difference), a light's ``shadows``, and a point or spot light's
``attenuation``, ``falloff`` and ``exponent`` (Mitsuba's emitters are inverse
square and ``linear_angle``: the difference is the measurement).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path

import numpy as np

from adsref.files import atomic_path
from adsref.geometry.world import cached_geometry
from adsref.scene.model import MeshData, Scene

ADSREF_ONLY_RENDER = ("ssaa", "shading", "interpolation", "geometry_precision", "background", "max_memory",
                      "shadows", "shadow_map")
ADSREF_ONLY_LIGHT = ("attenuation", "falloff", "exponent")   # of point and spot lights
ADSREF_ONLY_ANY_LIGHT = ("shadows",)                          # Mitsuba shadows every light
_GEOMETRY_DIGESTS: dict[str, str] = {}


def geometry_digest(scene: Scene) -> str:
    """SHA-256 of the merged world-space geometry Mitsuba is given (vertices, faces, normals, colours, UVs,
    textures), memoized by the objects' description so a sweep that keeps its objects builds them once."""
    memo = None if any(isinstance(o.mesh, MeshData) for o in scene.objects) else repr((scene.objects, scene.base_dir))
    if memo is not None and memo in _GEOMETRY_DIGESTS:
        return _GEOMETRY_DIGESTS[memo]
    g = cached_geometry(scene)
    h = hashlib.sha256()
    for arr in (g.vertices, g.normals, g.faces, g.face_object, g.ka, g.kd, g.ks, g.shininess, g.uv,
                *g.textures, np.asarray(g.vertex_ranges)):
        a = np.ascontiguousarray(arr) if arr is not None else np.zeros(0)
        h.update(f"{a.dtype}{a.shape}".encode())
        h.update(a.tobytes())
    h.update(json.dumps(g.varying, sort_keys=True).encode())
    digest = h.hexdigest()
    if memo is not None:
        _GEOMETRY_DIGESTS[memo] = digest
    return digest


def mitsuba_view(scene: Scene) -> dict:
    """The scene as the Mitsuba bridge reads it: the adsref-only settings left out, geometry as its digest."""
    render = {k: v for k, v in dataclasses.asdict(scene.render).items() if k not in ADSREF_ONLY_RENDER}
    lights = []
    for light in scene.lights:
        d = {k: v for k, v in dataclasses.asdict(light).items()
             if not (k in ADSREF_ONLY_LIGHT and light.type in ("point", "spot")) and k not in ADSREF_ONLY_ANY_LIGHT}
        lights.append(d)
    return {"render": render, "camera": dataclasses.asdict(scene.camera), "ambient": list(scene.ambient),
            "lights": lights, "geometry": geometry_digest(scene)}


def reference_key(scene: Scene, spp: int, mode: str, variant: str, specular: bool) -> str:
    """The content hash naming a Mitsuba render: what Mitsuba sees, and the settings of ``compare()``."""
    blob = json.dumps({"scene": mitsuba_view(scene), "spp": spp, "mode": mode, "variant": variant,
                       "specular": specular}, sort_keys=True, default=str)
    return hashlib.sha256(blob.encode()).hexdigest()[:24]


_META = ("seconds", "variant", "spp", "mode", "passes", "notes", "includes_ambient", "includes_specular")


def save_reference(path: Path, mit) -> None:
    """Write a :class:`~adsref.harness.mitsuba.MitsubaRender` as ``.npz`` (float32 rgb, the finite mask, its
    settings), atomically (:func:`adsref.files.atomic_path`)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = json.dumps({k: getattr(mit, k) for k in _META})
    finite = mit.finite if mit.finite is not None else np.ones(mit.rgb.shape[:2], dtype=bool)
    with atomic_path(path) as tmp, tmp.open("wb") as fh:
        np.savez(fh, rgb=mit.rgb, finite=finite, meta=np.array(meta))


def load_reference(path: Path):
    """Read what :func:`save_reference` wrote: the same MitsubaRender, bit for bit."""
    from adsref.harness.mitsuba import MitsubaRender

    with np.load(path) as z:
        meta = json.loads(str(z["meta"]))
        return MitsubaRender(rgb=z["rgb"], finite=z["finite"], **meta)
