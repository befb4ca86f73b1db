"""The visibility buffer held fixed: every visible sample's shading inputs, captured once.

Shading is deferred (:mod:`adsref.pipeline.render`): once the z-buffer has picked a triangle per sample, the
image is the ADS model evaluated at those samples, a smooth function of the lights' and materials' values.  A fit
therefore rasterizes once and keeps, per covered sample, what Phong shading evaluates the model with (the
renderer's own :meth:`adsref.shaders.phong.PhongShader.surface`: camera-frame position, normal and view vector,
``ka``/``kd``/``ks``, shininess, the shadows' visibility of each light), the object it lies on and the pixel it
is filtered into (``ssaa = k``: the mean of k x k samples).  :mod:`adsref.fitting.shading` evaluates the model on it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adsref.errors import SceneError
from adsref.geometry.world import cached_geometry
from adsref.pipeline import raster
from adsref.pipeline.raster import rasterize_spans, span_fragments
from adsref.pipeline.render import setup
from adsref.pipeline.schedule import plan_bands
from adsref.scene.model import Scene
from adsref.scene.validate import validate
from adsref.shaders.context import ShadingContext
from adsref.shaders.phong import PhongShader, SurfaceSamples

MAX_SAMPLES = 1 << 24    # covered samples a fit holds (about 1.5 GB of inputs at the most)
CHUNK = 1 << 16


@dataclass
class GBuffer:
    """The covered samples of one render: :class:`~adsref.shaders.phong.SurfaceSamples` ``surface`` (arrays of N
    samples), each sample's ``object`` and ``pixel`` (flat index into the H x W image), ``weight`` 1 / k^2 (the box
    filter), the lights in the camera's frame (``rotation``, ``eye``), the image's ``shape`` and ``mask``
    (covered pixels), and ``vertex_colours``: the ``(object, "ka"|"kd"|"ks")`` pairs whose value varies across
    the object's vertices (not fittable as one colour)."""

    surface: SurfaceSamples
    object: np.ndarray
    pixel: np.ndarray
    weight: float
    rotation: np.ndarray
    eye: np.ndarray
    shape: tuple[int, int]
    mask: np.ndarray
    with_specular: bool
    vertex_colours: frozenset

    def __len__(self) -> int:
        return len(self.object)


def capture(scene: Scene) -> GBuffer:
    """Rasterize ``scene`` once (numpy's stages, the renderer's numbers) and keep every covered sample's shading
    inputs.  Only Phong shading evaluates the model per sample; other modes are refused here (the caller fits
    them by finite differences of whole renders)."""
    validate(scene)
    rs = scene.render
    if rs.shading != "phong":
        raise ValueError("the visibility buffer holds per-sample inputs of Phong shading only")
    W, H, k = rs.width * rs.ssaa, rs.height * rs.ssaa, rs.ssaa
    geo = cached_geometry(scene)
    frame, tris = setup(scene, geo, raster)
    ctx = ShadingContext.of(scene, geo, frame, tris)
    shader = PhongShader(ctx)
    parts, objects, samples = [], [], []
    count = 0
    for r0, r1 in plan_bands(W, H, k, 1, True)[0]:
        _, spans = rasterize_spans(tris, W, H, (r0, r1))
        count += int(spans.length.sum())
        if count > MAX_SAMPLES:
            raise SceneError(scene.source, "render", f"more than {MAX_SAMPLES} covered samples: too large an image "
                                                     "to fit (lower render.width/height or ssaa)")
        for frag, idx in span_fragments(spans, r0, W, CHUNK):
            parts.append(shader.surface(frag))
            objects.append(ctx.materials.tri_object[frag.triangles()])
            samples.append(idx + r0 * W)
    idx = np.concatenate(samples) if samples else np.zeros(0, np.int64)
    pixel = (idx // W // k) * rs.width + (idx % W) // k
    mask = np.zeros(rs.height * rs.width, dtype=bool)
    mask[pixel] = True
    return GBuffer(_joined(parts, len(scene.lights)), np.concatenate(objects) if objects else np.zeros(0, np.int32),
                   pixel, 1.0 / (k * k), frame.view[:3, :3].copy(), np.asarray(frame.eye, dtype=np.float64),
                   (rs.height, rs.width), mask.reshape(rs.height, rs.width), ctx.with_specular,
                   _vertex_colours(geo))


def _joined(parts: list[SurfaceSamples], n_lights: int) -> SurfaceSamples:
    """The chunks' samples as one :class:`SurfaceSamples`, every per-sample value as (3, N) or (N,)."""
    def cat(name, rows):
        arrays = [np.broadcast_to(getattr(p, name), (rows, p.n.shape[1]) if rows else (p.n.shape[1],))
                  for p in parts]
        return np.ascontiguousarray(np.concatenate(arrays, axis=-1), dtype=np.float32)

    if not parts:
        z3, z = np.zeros((3, 0), np.float32), np.zeros(0, np.float32)
        return SurfaceSamples(z3, z3, z3, z3, z3, z3, z, None)
    vis = None
    if parts[0].visibility is not None:
        vis = tuple(None if parts[0].visibility[i] is None else
                    np.concatenate([p.visibility[i] for p in parts]).astype(np.float32) for i in range(n_lights))
    return SurfaceSamples(cat("P", 3), cat("n", 3), cat("v", 3), cat("ka", 3), cat("kd", 3), cat("ks", 3),
                          cat("shininess", 0), vis)


def _vertex_colours(geo) -> frozenset:
    """``(object, "ka"|"kd"|"ks")`` where an object's colour differs across its vertices (vertex colours)."""
    out = set()
    for name in ("ka", "kd", "ks"):
        if not geo.varying[name]:
            continue
        values = getattr(geo, name)[geo.faces]                       # (F, 3 corners, 3)
        table = getattr(geo, f"object_{name}")[geo.face_object]      # (F, 3)
        differs = np.any(np.abs(values - table[:, None, :]) > 0, axis=(1, 2))
        out.update((int(o), name) for o in np.unique(geo.face_object[differs]))
    return frozenset(out)
