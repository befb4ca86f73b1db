"""The ADS rasterizer pipeline: geometry -> clip -> raster (visibility buffer) -> shade -> resolve.

Shading is deferred: after the z-buffer has picked one triangle per sample,
each visible sample is shaded exactly once (flat: per triangle, Gouraud: per
vertex then interpolated, Phong: per sample).  Samples are processed in image
bands and shading chunks, so memory is bounded by the output image.

The Phong pass runs on numpy (the reference, :class:`_Shader`) or as one drjit
kernel (:mod:`adsref.backends.drjit_phong`, with the span solver of
:mod:`adsref.backends.drjit_raster`); ``render(backend=...)`` chooses.
"""

from __future__ import annotations

import functools
import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable
from time import perf_counter

import numpy as np

from adsref.pipeline.cameras import CameraFrame, camera_frame, image_plane
from adsref.geometry.world import Geometry, cached_geometry
from adsref.backends import drjit_phong as phong_kernel
from adsref.lights.incident import extent, in_frame
from adsref.backends.drjit_raster import SpanKernel
from adsref.pipeline.raster import (Fragments, Triangles, attribute_planes, chunks, plane_origin, prepare_raster, rasterize_spans,
                            setup_triangles)
from adsref.scene.model import Scene
from adsref.shaders.ads import Layers, shade
from adsref.materials.textures import sample_bilinear
from adsref.geometry.vectors import normalize

BAND_SAMPLES = 1 << 21   # samples rasterized at once (bounds the z-buffer and band buffers)
KAPPA_FLOAT32 = 32.0     # geometry_precision "auto": float64 positions where the float32 error bound exceeds 32 ulp
SHADE_CHUNK = 1 << 16    # samples shaded at once by one thread (keeps temporaries in cache)
SHADE_CHUNK_THREADED = 1 << 17   # with several threads: fewer, longer numpy calls, fewer GIL hand-offs
BANDS_PER_WORKER = 2
KERNEL_SAMPLES = 1 << 22  # samples recorded into one Phong kernel launch (bounds its index and id buffers)
LAYER_NAMES = ("ambient", "diffuse", "specular")


@dataclass
class RenderResult:
    """``rgb`` float32 (H, W, 3) linear; ``mask`` bool (H, W) covered pixels; ``layers`` the ambient, diffuse and
    specular parts (zero off coverage; with ``ssaa > 1`` each is the box-filtered mean of its samples);
    ``coverage`` the fraction of samples covered; ``timings`` seconds per stage; ``object_id`` int32 (H, W) the
    index of the object seen (-1 background, -2 a pixel whose samples see several; int16 below 32767 objects)."""

    rgb: np.ndarray
    mask: np.ndarray
    layers: dict[str, np.ndarray]
    timings: dict[str, float]
    coverage: np.ndarray
    stats: dict = field(default_factory=dict)
    object_id: np.ndarray | None = None


def render(scene: Scene, layers: bool = True, progress: Callable[[int, int], None] | None = None,
           backend: str | None = None) -> RenderResult:
    """Render ``scene`` with the classic ADS model (SPEC sections 2 and 3).

    ``layers=False`` skips writing the ambient/diffuse/specular images
    (``result.layers`` is then empty), for callers that need only ``rgb``.
    Image bands are rendered by a pool of threads (``ADSREF_THREADS``, default
    one per CPU); ``timings`` of the raster/shade/resolve stages add up the
    threads' times, ``total`` is wall-clock.  ``progress(done, total)`` is
    called as image bands complete.  The world-space geometry of the last few
    object sets is cached (keyed by the identity of ``scene.objects``), so
    re-rendering a scene with another camera, lights or settings skips it.

    ``backend`` (default ``ADSREF_BACKEND``, else ``"auto"``) picks who runs the
    per-sample Phong pass: ``"numpy"``, the reference shader; ``"drjit"``, the
    same equations as one fused LLVM kernel on every core
    (:mod:`adsref.backends.drjit_phong`; an error where the scene needs what it lacks);
    ``"auto"``, the kernel where drjit's LLVM backend works and the scene is
    supported, else numpy.  ``stats["backend"]`` says which ran and
    ``stats["backend_note"]`` why ``auto`` chose numpy.
    """
    choice = phong_kernel.backend_choice(backend)
    timings: dict[str, float] = {}
    t_start = perf_counter()
    geo = cached_geometry(scene)
    timings["geometry"] = perf_counter() - t_start

    t = perf_counter()
    rs = scene.render
    k = rs.ssaa
    W, H = rs.width * k, rs.height * k
    frame = camera_frame(scene.camera, W, H, geo.bounds)
    hom = np.concatenate([geo.vertices, np.ones((len(geo.vertices), 1))], axis=1)
    clip = hom @ frame.view_proj.T
    view_z = -(hom @ frame.view[2])
    tris = setup_triangles(clip, view_z, geo.faces, W, H, cull_back=rs.cull == "back",
                           perspective=frame.perspective)
    prepare_raster(tris, W, H)
    shader = _Shader(scene, geo, frame, tris)
    tris.release_vertices()  # the raster prep and the shader's planes hold all that is needed from here on
    kernel, backend_note, solver = None, "", None
    if shader.mode != "phong":
        backend_note = f"shading mode {shader.mode!r}: no per-sample lighting"
    elif choice != "numpy":
        dr, why = phong_kernel.drjit_llvm()
        reason = phong_kernel.unsupported(scene, shader) if dr is not None else why
        if reason is None:
            kernel = phong_kernel.PhongKernel(shader)
            shader.plane_table = None           # uploaded: the kernel has its own copy
            if SpanKernel.fits(tris.prep, H):   # with the Phong kernel, drjit solves the spans too
                solver = SpanKernel(tris.prep, dr).spans
                tris.prep.A = tris.prep.B = tris.prep.C = tris.prep.T = None   # the edge functions: uploaded too
        elif choice == "drjit":
            raise ValueError(f"backend 'drjit' cannot shade this scene: {reason}")
        else:
            backend_note = reason
            if dr is None:
                phong_kernel.tell_fallback(why)
    timings["setup"] = perf_counter() - t

    n_out = 4 if layers else 1            # rgb, then ambient, diffuse, specular
    out = None  # the output images (n_out of (h * w, 3)): numpy's, or the kernel's own (below)
    out_cov = np.empty(rs.height * rs.width, dtype=np.float32)    # every band writes all its pixels of both
    out_obj = np.empty(rs.height * rs.width, dtype=np.int16 if len(scene.objects) < 32767 else np.int32)
    workers = _thread_count()
    band_rows = max(k, (BAND_SAMPLES // W) // k * k)
    if kernel is not None:  # numpy rasterizes a band with the GIL mostly held: threads only for several bands
        workers = min(workers, -(-H // band_rows))
    elif workers > 1:  # a few bands per worker, so the threads share the work evenly
        band_rows = max(k, min(band_rows, -(-H // (BANDS_PER_WORKER * workers * k)) * k))
    bands = [(r0, min(H, r0 + band_rows)) for r0 in range(0, H, band_rows)]
    shade_chunk = SHADE_CHUNK_THREADED if workers > 1 and len(bands) > 1 else SHADE_CHUNK
    stage = {"raster": 0.0, "shade": 0.0, "resolve": 0.0}
    nonfinite: list[bool] = []   # set by any band that produced a non-finite value
    obj_of = np.append(shader.tri_object, -1).astype(out_obj.dtype)   # object of a sample; vis = -1: the last, -1

    if kernel is not None and k == 1:  # the kernel writes straight into its own images, returned without a copy
        images = kernel.images(H * W, layers)
    else:
        out = [np.zeros((rs.height * rs.width, 3), dtype=np.float32) for _ in range(n_out)]

    def raster_band(band):
        r0, r1 = band
        t = perf_counter()
        vis2, spans = rasterize_spans(tris, W, H, (r0, r1), with_spans=kernel is None, solver=solver)
        return vis2.ravel(), spans, perf_counter() - t

    def shade_spans(band, vis, spans):
        """The numpy shader over the band's visible spans: the band's images (n_out, n, 3)."""
        r0, r1 = band
        if k == 1:
            target, base = out, r0 * W
        else:
            target, base = [np.zeros(((r1 - r0) * W, 3), dtype=np.float32) for _ in range(n_out)], 0
        for s, e in chunks(spans.length, shade_chunk):
            begin = spans.begin[s:e]
            frag = Fragments(spans.tri[s:e], begin // W + r0, begin % W, spans.length[s:e])
            part = shader.shade(frag)
            dst = frag.per_sample(begin + base - frag.first)
            dst += np.arange(len(frag))
            total = part.total
            if not np.isfinite(total).all():
                nonfinite.append(True)
            for c in range(3):  # per-channel scatter through a 1-D view: the fastest numpy form for AoS images
                target[0][:, c][dst] = total[c]
                if layers:
                    target[1][:, c][dst] = part.ambient[c]
                    target[2][:, c][dst] = part.diffuse[c]
                    target[3][:, c][dst] = part.specular[c]
        return target

    def shade_kernel(band, vis):
        """ssaa: the kernel over one band of samples, its images (n_out of (n, 3)) for :func:`resolve`."""
        r0, r1 = band
        band_images = kernel.images(len(vis), layers)
        kernel.shade(vis, r0 * W, W, band_images, offset=r0 * W)
        target, bad = kernel.finish(band_images)
        if bad:
            nonfinite.append(True)
        return target

    def resolve(band, vis, target):
        """Coverage and object ids of the band; with ssaa, its samples box-filtered into ``out``."""
        r0, r1 = band
        if k == 1:
            np.greater_equal(vis, 0, out=out_cov[r0 * W:r1 * W], casting="unsafe")
            if len(scene.objects) == 1:   # object 0 or background -1: min(vis, 0), 4x faster than the gather
                np.minimum(vis, 0, out=out_obj[r0 * W:r1 * W], casting="unsafe")
            else:
                np.take(obj_of, vis, out=out_obj[r0 * W:r1 * W])
            return
        covered = (vis >= 0).astype(np.float32)
        obj = np.take(obj_of, vis)
        o0, o1 = r0 // k * rs.width, r1 // k * rs.width
        out_cov[o0:o1] = _box(covered.reshape(r1 - r0, W, 1), k).ravel()
        obj = obj.reshape(r1 - r0, W)
        lo, hi = obj[0::k, 0::k].copy(), obj[0::k, 0::k].copy()   # per block by strided slices, as _box
        for i in range(k):
            for j in range(k):
                np.minimum(lo, obj[i::k, j::k], out=lo)
                np.maximum(hi, obj[i::k, j::k], out=hi)
        out_obj[o0:o1] = np.where(lo == hi, lo, -2).ravel()   # -2: samples of several objects
        if any(rs.background):  # background fills the uncovered samples before filtering
            target[0][vis < 0] = rs.background
        for li in range(n_out):
            out[li][o0:o1] = _box(target[li].reshape(r1 - r0, W, 3), k).reshape(-1, 3)

    def numpy_band(band):  # the whole band on one worker thread
        vis, spans, t_raster = raster_band(band)
        t = perf_counter()
        target = shade_spans(band, vis, spans)
        t_shade = perf_counter() - t
        t = perf_counter()
        resolve(band, vis, target)
        return t_raster, t_shade, perf_counter() - t

    def kernel_band(band, rastered):  # on the calling thread: the kernel runs on every core itself
        vis, _, t_raster = rastered
        t = perf_counter()
        target = shade_kernel(band, vis)
        t_shade = perf_counter() - t
        t = perf_counter()
        resolve(band, vis, target)
        return t_raster, t_shade, perf_counter() - t

    def ids_band(band):  # k == 1 with the kernel: raster and ids on a worker, colours later in one kernel
        vis, _, t_raster = raster_band(band)
        t = perf_counter()
        resolve(band, vis, None)
        return vis, t_raster, perf_counter() - t

    results = []
    if kernel is not None and k == 1:
        pending: list[np.ndarray] = []   # rastered bands not yet recorded for shading

        def record(first_row):
            t = perf_counter()
            vis = pending[0] if len(pending) == 1 else np.concatenate(pending)
            kernel.shade(vis, first_row * W, W, images)
            pending.clear()
            return perf_counter() - t

        with ThreadPoolExecutor(max_workers=workers) as pool:
            first_row = 0
            for b, (vis, t_raster, t_ids) in zip(bands, pool.map(ids_band, bands)):
                pending.append(vis)
                t_shade = 0.0
                if sum(len(v) for v in pending) >= KERNEL_SAMPLES or b is bands[-1]:
                    t_shade = record(first_row)
                    first_row = b[1]
                results.append((t_raster, t_shade, t_ids))
                if progress is not None:
                    progress(len(results), len(bands))
    elif workers > 1 and len(bands) > 1:
        with ThreadPoolExecutor(max_workers=workers) as pool:  # numpy releases the GIL in its array loops
            done = pool.map(numpy_band, bands) if kernel is None else \
                (kernel_band(b, r) for b, r in zip(bands, pool.map(raster_band, bands)))
            for res in done:
                results.append(res)
                if progress is not None:
                    progress(len(results), len(bands))
    else:
        for b in bands:
            results.append(numpy_band(b) if kernel is None else kernel_band(b, raster_band(b)))
            if progress is not None:
                progress(len(results), len(bands))
    if kernel is not None and k == 1:  # run what was recorded: the kernel's images are the output
        t = perf_counter()
        out, bad = kernel.finish(images)
        if bad:
            nonfinite.append(True)
        stage["shade"] += perf_counter() - t
    for tr, ts, tv in results:
        stage["raster"] += tr
        stage["shade"] += ts
        stage["resolve"] += tv
    t = perf_counter()
    overflow = 0
    if shader.clamped_vertices:
        warnings.warn(f"adsref: {shader.clamped_vertices} vertex colours exceeded 1e37 (beyond float32 range once "
                      "interpolated) and were clamped", RuntimeWarning, stacklevel=2)
    if nonfinite:
        # a result beyond float32 (e.g. a 1e30 light 1e-9 from a surface): clamp to the largest float32 and say so
        overflow = int(np.count_nonzero(~np.isfinite(out[0]).all(axis=-1)))
        for img in out:
            np.nan_to_num(img, copy=False, nan=0.0, posinf=np.finfo(np.float32).max, neginf=0.0)
        warnings.warn(f"adsref: {overflow} pixel values exceeded float32 and were clamped to its maximum "
                      f"({np.finfo(np.float32).max:.3g})", RuntimeWarning, stacklevel=2)
    if k == 1 and any(rs.background):
        out[0][out_cov == 0] = rs.background
    timings.update(stage)
    timings["resolve"] += perf_counter() - t
    timings["total"] = perf_counter() - t_start
    stats = {"triangles": len(geo.faces), "raster_triangles": len(tris),
             "clipped_pieces": len(tris) - tris.n_direct, "specular_pass": shader.with_specular,
             "near": frame.near, "far": frame.far, "overflow_values": overflow,
             "clamped_vertices": shader.clamped_vertices, "backend": "numpy" if kernel is None else "drjit-llvm",
             "backend_note": backend_note,
             "float64_triangles": int(np.count_nonzero(shader.tri_precise)) if shader.tri_precise is not None else
             (len(tris) if shader.precision == "float64" else 0)}
    shape = (rs.height, rs.width, 3)
    cov = out_cov.reshape(rs.height, rs.width)
    layer_images = {name: out[li + 1].reshape(shape) for li, name in enumerate(LAYER_NAMES)} if layers else {}
    return RenderResult(rgb=out[0].reshape(shape), mask=cov > 0, layers=layer_images,
                        timings=timings, coverage=cov, stats=stats, object_id=out_obj.reshape(rs.height, rs.width))


def _thread_count() -> int:
    """Worker threads for bands: ``ADSREF_THREADS`` if set, else the CPUs this process may use."""
    env = os.environ.get("ADSREF_THREADS")
    if env:
        return max(1, int(env))
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def _box(img: np.ndarray, k: int) -> np.ndarray:
    """Box filter: the mean of each k x k block of samples (SPEC section 3, Mitsuba's ``box`` rfilter)."""
    acc = img[0::k, 0::k].astype(np.float64)   # summed by strided slices: 7x faster than mean over (1, 3)
    for i in range(k):
        for j in range(k):
            if i or j:
                acc += img[i::k, j::k]
    acc /= k * k
    return acc.astype(np.float32)


class _Shader:
    """Everything shading needs, precomputed once per render; :meth:`shade` handles one chunk of samples.

    Per raster triangle, the attributes a mode needs are stored as screen-space
    planes (:func:`adsref.pipeline.raster.attribute_planes`): with perspective,
    ``attr = plane(x, y) / den(x, y)`` is perspective-correct; normals need no
    division as they are renormalized.  Back faces of two-sided scenes get
    flipped normals (or back-lit vertex colours) in their planes, and clipped
    pieces get their vertices' values from the parent triangle.
    """

    def __init__(self, scene: Scene, geo: Geometry, frame: CameraFrame, tris: Triangles):
        self.scene = scene
        self.geo = geo
        self.frame = frame
        self.tris = tris
        rs = scene.render
        self.mode = rs.shading
        self.two_sided = rs.cull == "none"
        self.with_specular = self.mode != "none" and bool(scene.lights) and geo.any_specular
        self.clamped_vertices = 0
        self.precision, self.tri_precise = "float32", None   # per-sample positions: Phong only (below)
        self.textured = np.array([t is not None for t in geo.textures], dtype=bool)
        self.tri_object = geo.face_object[tris.parent].astype(np.int32)
        self.tri_textured = self.textured[self.tri_object] if len(self.textured) else np.zeros(0, bool)
        self.any_texture = bool(np.any(self.tri_textured))
        self.X0, self.Y0 = (a.astype(np.float32) for a in plane_origin(tris))
        f32 = np.float32
        self.obj_tables = {name: getattr(geo, f"object_{name}").astype(f32) for name in ("ka", "kd", "ks")}
        self.obj_shininess = geo.object_shininess.astype(f32)
        # which attributes are interpolated, in plane order
        attrs: list[tuple[str, np.ndarray]] = []
        perspective = frame.perspective
        if self.mode == "flat":
            self.flat = self._flat_table()
            return
        if self.mode == "gouraud":
            perspective = frame.perspective and rs.interpolation == "perspective"
            front = self._vertex_layers(False)
            back = self._vertex_layers(True) if self.two_sided and np.any(tris.back) else None
            attrs.append(("layers", (front, back)))
        if self.mode == "phong":  # shaded in the camera's frame: eye at the origin, x right, y up, looking down -z
            self.rotation = frame.view[:3, :3]
            self.lights = tuple(in_frame(light, self.rotation, frame.eye) for light in scene.lights)
            normals = geo.normals @ self.rotation.T
            attrs.append(("normal", (normals, -normals if self.two_sided else None)))
            if not frame.perspective:
                attrs.append(("depth", None))
        if self.mode in ("phong", "none"):
            for name in ("ka", "kd", "ks") if self.mode == "phong" else ("kd",):
                if geo.varying[name]:
                    attrs.append((name, (getattr(geo, name), None)))
        if self.any_texture:
            attrs.append(("uv", (geo.uv, None)))
        self.perspective = perspective
        self.slots, self.plane_table = self._build_planes(attrs, perspective)
        if self.mode == "phong":
            self.precision = rs.geometry_precision
        if self.precision == "auto":
            self.tri_precise = self._precise_triangles()
            if not np.any(self.tri_precise):
                self.precision, self.tri_precise = "float32", None
        if self.precision != "float32":  # the depth plane again, in float64, for positions and light vectors
            depth = tris.z[:, :, None] if not frame.perspective else np.zeros((len(tris), 3, 0))
            planes = attribute_planes(tris, depth, frame.perspective, dtype=np.float64)
            self.depth64 = np.ascontiguousarray(planes[:, 0 if not frame.perspective else -1, :].T)   # (3, R)
            self.X0_64, self.Y0_64 = plane_origin(tris)

    # -- precomputation ----------------------------------------------------------------------
    def _precise_triangles(self) -> np.ndarray:
        """Raster triangles whose samples need float64 positions (``geometry_precision = "auto"``).

        In float32 the reconstructed position ``P = w d`` carries an error of a
        few ulp of ``|P|``, times ``q_max / q_min`` (the spread of ``1/w`` over
        the triangle: its depth plane is evaluated from terms up to ``q_max``).
        ``L - P`` then has a relative error ``~ eps kappa`` with
        ``kappa = (q_max / q_min) |P| / |L - P|``.  With a bounding ball of each
        triangle (centre ``c``, radius ``rho``) and of each light (centre,
        radius ``rho_L``): ``|P| <= |c| + rho``, and ``|L - P|`` is at least the
        larger of ``|L - c| - rho`` and the light's distance to the triangle's
        plane, less ``rho_L``.  Triangles with ``kappa > KAPPA_FLOAT32`` (or a
        light touching them) get float64 positions.  Directional lights do not
        use ``P``.
        """
        tris, g, fr = self.tris, self.geo, self.frame
        balls = [b for b in (extent(light) for light in self.scene.lights) if b is not None]
        if not balls or len(tris) == 0:
            return np.zeros(len(tris), dtype=bool)
        # first the whole scene's bounding ball and the spread of 1/w over all triangles: usually no triangle can
        # come near the limit
        centre, radius = g.bounds
        reach = np.linalg.norm(centre - fr.eye) + radius
        gap = min(np.linalg.norm(centre - lc) - radius - lr for lc, lr in balls)
        q = tris.q
        spread_all = 1.0
        if fr.perspective:
            qmin_all = float(np.min(q))
            spread_all = float(np.max(q)) / qmin_all if qmin_all > 0 else np.inf
        if gap > 0 and spread_all * reach / gap <= KAPPA_FLOAT32:
            return np.zeros(len(tris), dtype=bool)
        spread = 1.0
        if fr.perspective:
            qmin = np.min(q, axis=1)
            with np.errstate(divide="ignore"):
                spread = np.where(qmin > 0, np.max(q, axis=1) / qmin, np.inf)
        V = g.vertices[g.faces[tris.parent]] - fr.eye             # parent triangles (clipped pieces lie inside)
        c = (V[:, 0] + V[:, 1] + V[:, 2]) / 3
        rho = np.sqrt(np.max(np.sum((V - c[:, None]) ** 2, axis=2), axis=1))
        reach = np.sqrt(np.sum(c * c, axis=1)) + rho
        fn = g.face_normals[tris.parent]                          # unit normals of the triangles' planes
        gap = np.full(len(tris), np.inf)
        for lc, lr in balls:
            rel = lc - fr.eye
            ball = np.sqrt(np.sum((c - rel) ** 2, axis=1)) - rho
            plane = np.abs(np.sum(fn * (rel - V[:, 0]), axis=1))
            gap = np.minimum(gap, np.maximum(ball, plane) - lr)
        with np.errstate(divide="ignore", invalid="ignore"):
            kappa = np.where(gap > 0, spread * reach / gap, np.inf)
        return ~(kappa <= KAPPA_FLOAT32)

    def _raster_values(self, per_vertex: np.ndarray) -> np.ndarray:
        """Per raster-triangle vertex values (R, 3, K) of a per-vertex attribute (V, K); clipped pieces
        take theirs from the parent triangle through their barycentrics."""
        tris = self.tris
        vals = per_vertex[self.geo.faces[tris.parent]]
        nd = tris.n_direct
        if nd < len(tris):
            bary = tris.piece_bary
            if not self.perspective and self.frame.perspective and np.all(tris.piece_w > 0):
                # screen-space interpolation of the whole triangle: a clip-space point with barycentrics b
                # projects to screen barycentrics b_i w_i / sum_j b_j w_j
                bw = bary * tris.piece_w[:, None, :]
                bary = bw / bw.sum(axis=2, keepdims=True)
            vals[nd:] = np.einsum("pij,pjk->pik", bary, vals[nd:])
        return vals

    def _build_planes(self, attrs, perspective: bool):
        blocks, slots, col = [], {}, 0
        back = self.tris.back
        for name, payload in attrs:
            if name == "depth":
                vals = self.tris.z[:, :, None]
            else:
                front, bk = payload
                vals = self._raster_values(front)
                if bk is not None and np.any(back):
                    vals[back] = self._raster_values(bk)[back]
            blocks.append(vals)
            slots[name] = slice(col, col + vals.shape[2])
            col += vals.shape[2]
        values = np.concatenate(blocks, axis=2) if blocks else np.zeros((len(self.tris), 3, 0))
        planes = attribute_planes(self.tris, values, perspective)          # (R, K + 1, 3 [a, b, c])
        return slots, planes

    @functools.cached_property
    def planes(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The attribute planes' ``a``, ``b``, ``c``, each (K + 1, R): the layout :meth:`_interpolate` gathers from
        (``plane_table`` is (R, K + 1, 3 [a, b, c]), the layout the Phong kernel uploads)."""
        return tuple(np.ascontiguousarray(self.plane_table[:, :, c].T) for c in range(3))

    def _view_vectors_world(self, P: np.ndarray) -> np.ndarray:
        if self.frame.perspective:
            v, _ = normalize(self.frame.eye[:, None] - P)
            return v
        return np.broadcast_to(-self.frame.forward[:, None], P.shape)

    def _flat_table(self) -> np.ndarray:
        """Flat shading: the model once per triangle at its centroid with the triangle normal; (R, 9) per raster triangle."""
        g = self.geo
        faces = np.unique(self.tris.parent)
        table = np.zeros((len(g.faces), 2 if self.two_sided else 1, 9), dtype=np.float32)
        if len(faces):
            P = g.vertices[g.faces[faces]].mean(axis=1).T
            third = np.full((len(faces), 3), 1.0 / 3.0)
            ka, kd, ks, shin = (self._face_material(nm, third, faces) for nm in ("ka", "kd", "ks", "shininess"))
            tex = self.textured[g.face_object[faces]]
            if np.any(tex):
                kd = np.broadcast_to(kd, (3, len(faces))).copy()
                uv = np.einsum("nk,nkc->cn", third[tex], g.uv[g.faces[faces[tex]]])
                kd[:, tex] = self._texture_kd(g.face_object[faces][tex], uv)
            for side in range(table.shape[1]):
                n = (g.face_normals[faces] * (1 - 2 * side)).T
                L = shade(P, n, self._view_vectors_world(P), ka, kd, ks, shin, self.scene.ambient, self.scene.lights,
                          self.scene.render.specular_model, self.with_specular)
                table[faces, side] = np.concatenate([L.ambient, L.diffuse, L.specular]).T
        side = self.tris.back.astype(np.int64) if self.two_sided else np.zeros(len(self.tris), np.int64)
        return table[self.tris.parent, side]

    def _vertex_layers(self, flip: bool) -> np.ndarray:
        """Gouraud shading: the model at every vertex with the vertex normal (kd = 1 under a texture); (V, 9)."""
        g = self.geo
        P = g.vertices.T
        n = (-g.normals if flip else g.normals).T
        kd = g.kd.T
        if np.any(self.textured):
            textured_v = np.zeros(len(g.vertices), dtype=bool)
            textured_v[g.faces[self.textured[g.face_object]].ravel()] = True
            kd = np.where(textured_v[None, :], 1.0, kd)  # the texture modulates per fragment (GL_MODULATE)
        L = shade(P, n, self._view_vectors_world(P), g.ka.T, kd, g.ks.T, g.shininess, self.scene.ambient,
                  self.scene.lights, self.scene.render.specular_model, self.with_specular)
        # keep the float32 planes finite: vertex values beyond 1e37 are clamped there (and reported)
        layers = np.concatenate([L.ambient, L.diffuse, L.specular]).T
        big = ~(layers <= 1e37)
        self.clamped_vertices += int(np.count_nonzero(big.any(axis=1)))
        return np.where(big, 1e37, layers)

    def _face_material(self, name: str, bary: np.ndarray, faces: np.ndarray):
        """Material value (3, N) or (N,) at barycentrics ``bary`` (N, 3) of original triangles ``faces``."""
        g = self.geo
        if name == "shininess":
            return g.object_shininess[g.face_object[faces]]
        if g.varying[name]:
            return np.einsum("nk,nkc->cn", bary, getattr(g, name)[g.faces[faces]])
        return getattr(g, f"object_{name}")[g.face_object[faces]].T

    def _texture_kd(self, objects: np.ndarray, uv: np.ndarray) -> np.ndarray:
        """kd (3, N) from each point's object texture at ``uv`` (2, N)."""
        out = np.empty((3, uv.shape[1]), dtype=uv.dtype)
        for o in np.unique(objects):  # loop over textured objects, not pixels
            sel = objects == o
            out[:, sel] = sample_bilinear(self.geo.textures[o], uv[:, sel])
        return out

    # -- per-sample -----------------------------------------------------------------------------
    def _object_value(self, name: str, frag: Fragments):
        """A per-object material value at the samples: (3, N) or (3, 1) colours, (N,) or scalar shininess."""
        table = self.obj_shininess if name == "shininess" else self.obj_tables[name]
        if len(table) == 1:
            return table[0] if name == "shininess" else table[0][:, None]
        vals = np.take(table, np.take(self.tri_object, frag.tri), axis=0)
        return frag.per_sample(vals if name == "shininess" else vals.T)

    def _interpolate(self, frag: Fragments) -> np.ndarray:
        """The attribute planes at the samples: (K + 1, N) numerators, the last row the denominator.

        Per span, the plane ``a (x - X0) + b (y - Y0) + c`` is evaluated at the
        first sample; per sample, ``a * offset`` is added (exact column offsets).
        """
        t = frag.tri
        a = np.take(self.planes[0], t, axis=1)                # (K + 1, S)
        v0 = np.take(self.planes[1], t, axis=1)
        v0 *= frag.row.astype(np.float32) + np.float32(0.5) - np.take(self.Y0, t)
        v0 += np.take(self.planes[2], t, axis=1)
        v0 += a * (frag.col.astype(np.float32) + np.float32(0.5) - np.take(self.X0, t))
        num = frag.per_sample(v0)
        num += frag.per_sample(a) * frag.offset
        return num

    def shade(self, frag: Fragments) -> Layers:
        f32 = np.float32
        N = len(frag)
        if self.mode == "flat":
            g = frag.per_sample(np.take(self.flat, frag.tri, axis=0).T)
            return Layers(g[0:3], g[3:6], g[6:9])
        num = self._interpolate(frag)
        den = num[-1]
        slots = self.slots
        inv_den = (1.0 / den) if self.perspective else None
        attr = (lambda nm: num[slots[nm]] * inv_den) if self.perspective else (lambda nm: num[slots[nm]])  # noqa: E731
        kd = np.maximum(attr("kd"), 0) if "kd" in slots else self._object_value("kd", frag)
        if self.any_texture:
            tex = frag.per_sample(np.take(self.tri_textured, frag.tri))
            if np.any(tex):
                kd = np.broadcast_to(kd, (3, N)).astype(f32, copy=True)
                objects = frag.per_sample(np.take(self.tri_object, frag.tri))
                kd[:, tex] = self._texture_kd(objects[tex], attr("uv")[:, tex])
        if self.mode == "gouraud":
            # interpolated non-negative vertex colours; float32 plane rounding can dip below 0 by ~1e-7 of the range
            c = np.maximum(attr("layers"), 0)
            dif = c[3:6]
            if self.any_texture and np.any(tex):
                dif = dif.copy()
                dif[:, tex] *= kd[:, tex]
            return Layers(c[0:3], dif, c[6:9])
        if self.mode == "none":
            z = np.zeros((3, N), dtype=f32)
            return Layers(z, np.broadcast_to(kd, (3, N)).astype(f32, copy=True), z.copy())

        # phong, in the camera's frame: renormalize the interpolated normal, reconstruct the position on the primary
        # ray d = (sx, sy, -1) (perspective: P = w d) or from (sx, sy) and the depth (orthographic)
        n, n2 = normalize(num[slots["normal"]])
        degenerate = n2 <= (1e-6 * den) ** 2 if self.perspective else n2 <= 1e-12
        if np.any(degenerate):  # opposite vertex normals cancel: fall back to the triangle's own normal
            r = frag.triangles()[degenerate]
            fn = self.geo.face_normals[self.tris.parent[r]] @ self.rotation.T
            flip = np.where(self.tris.back[r] & self.two_sided, -1.0, 1.0)
            n[:, degenerate] = (fn * flip[:, None]).T
        fr = self.frame
        sx, sy = image_plane(fr, frag.x(), frag.y(), f32)
        if fr.perspective:
            v = np.empty((3, N), dtype=f32)                    # v = -d / |d|
            inv = np.multiply(sx, sx, out=v[2])
            inv += sy * sy
            inv += 1
            np.sqrt(inv, out=inv)
            np.reciprocal(inv, out=inv)
            np.multiply(sx, inv, out=v[0])
            np.multiply(sy, inv, out=v[1])
            v[:2] *= -1
        else:
            v = np.array([[0.0], [0.0], [1.0]], dtype=f32)
        sel, all64 = None, self.precision == "float64"
        if self.tri_precise is not None:                       # "auto": float64 on the flagged triangles' samples
            precise = np.take(self.tri_precise, frag.tri)
            all64 = bool(np.all(precise))
            if not all64 and np.any(precise):
                sel = np.flatnonzero(frag.per_sample(precise))
        if all64:
            P = self._positions64(frag)
        else:
            P = np.empty((3, N), dtype=f32)
            if fr.perspective:
                np.multiply(sx, inv_den, out=P[0])
                np.multiply(sy, inv_den, out=P[1])
                np.negative(inv_den, out=P[2])
            else:
                P[0], P[1] = sx, sy
                np.negative(num[slots["depth"]][0], out=P[2])
        ka = np.maximum(attr("ka"), 0) if "ka" in slots else self._object_value("ka", frag)
        ks = np.maximum(attr("ks"), 0) if "ks" in slots else self._object_value("ks", frag)
        shin = self._object_value("shininess", frag)
        rs = self.scene.render
        out = shade(P, n, v, ka, kd, ks, shin, self.scene.ambient, self.lights, rs.specular_model, self.with_specular)
        if sel is not None:  # the samples float32 positions cannot resolve, again with float64 positions
            sub = lambda a: a[..., sel] if np.ndim(a) and np.shape(a)[-1] == N else a  # noqa: E731
            fix = shade(self._positions64(frag, sel), n[:, sel], sub(v), sub(ka), sub(kd), sub(ks), sub(shin),
                        self.scene.ambient, self.lights, rs.specular_model, self.with_specular)
            for name in ("ambient", "diffuse", "specular"):
                getattr(out, name)[:, sel] = getattr(fix, name)
        return out

    def _positions64(self, frag: Fragments, sel: np.ndarray | None = None) -> np.ndarray:
        """Camera-frame positions (3, M) float64 of the samples ``sel`` (all by default), from float64 depth planes."""
        fr = self.frame
        span = np.repeat(np.arange(len(frag.tri)), frag.length)
        off = frag.offset.astype(np.float64)
        if sel is not None:
            span, off = span[sel], off[sel]
        t = frag.tri[span]
        x = frag.col[span] + 0.5 + off
        y = frag.row[span] + 0.5
        pl = np.take(self.depth64, t, axis=1)                  # (3 [a, b, c], M)
        depth = pl[0] * (x - np.take(self.X0_64, t)) + pl[1] * (y - np.take(self.Y0_64, t)) + pl[2]
        sx, sy = image_plane(fr, x, y, np.float64)
        if fr.perspective:
            w = 1.0 / depth                                    # w = 1 / (1/w)
            return np.stack([sx * w, sy * w, -w])
        return np.stack([sx, sy, -depth])
