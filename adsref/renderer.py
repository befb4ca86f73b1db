"""The ADS rasterizer pipeline: geometry -> clip -> raster (visibility buffer) -> shade -> resolve.

Shading is deferred: after the z-buffer has picked one triangle per sample,
each visible sample is shaded exactly once (flat: per triangle, Gouraud: per
vertex then interpolated, Phong: per sample).  Samples are processed in image
bands and shading chunks, so memory is bounded by the output image.
"""

from __future__ import annotations

import os
import warnings
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Callable
from time import perf_counter

import numpy as np

from .cameras import CameraFrame, camera_frame, image_plane
from .geometry import Geometry, cached_geometry
from .rasterization import Triangles, attribute_planes, plane_origin, prepare_raster, rasterize, setup_triangles
from .scene import Scene
from .shading import Layers, shade
from .textures import sample_bilinear
from .vectors import normalize

BAND_SAMPLES = 1 << 21   # samples rasterized at once (bounds the z-buffer and band buffers)
SHADE_CHUNK = 1 << 15    # samples shaded at once (keeps temporaries in cache)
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


def render(scene: Scene, layers: bool = True, progress: Callable[[int, int], None] | None = None) -> RenderResult:
    """Render ``scene`` with the classic ADS model (SPEC sections 2 and 3).

    ``layers=False`` skips writing the ambient/diffuse/specular images
    (``result.layers`` is then empty), for callers that need only ``rgb``.
    Image bands are rendered by a pool of threads (``ADSREF_THREADS``, default
    one per CPU); ``timings`` of the raster/shade/resolve stages add up the
    threads' times, ``total`` is wall-clock.  ``progress(done, total)`` is
    called as image bands complete.  The world-space geometry of the last few
    object sets is cached (keyed by the identity of ``scene.objects``), so
    re-rendering a scene with another camera, lights or settings skips it.
    """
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
    timings["setup"] = perf_counter() - t

    n_out = 4 if layers else 1            # rgb, then ambient, diffuse, specular
    out = np.zeros((n_out, rs.height * rs.width, 3), dtype=np.float32)
    out_cov = np.zeros(rs.height * rs.width, dtype=np.float32)
    out_obj = np.full(rs.height * rs.width, -1, dtype=np.int16 if len(scene.objects) < 32767 else np.int32)
    workers = _thread_count()
    band_rows = max(k, (BAND_SAMPLES // W) // k * k)
    if workers > 1:  # at least two bands per worker, so the threads share the work evenly
        band_rows = max(k, min(band_rows, -(-H // (2 * workers * k)) * k))
    bands = [(r0, min(H, r0 + band_rows)) for r0 in range(0, H, band_rows)]
    stage = {"raster": 0.0, "shade": 0.0, "resolve": 0.0}
    nonfinite: list[bool] = []   # set by any band that produced a non-finite value
    obj_of = np.concatenate([[-1], shader.tri_object]).astype(out_obj.dtype)   # entry vis + 1: object of a sample

    def run_band(band):
        r0, r1 = band
        t = perf_counter()
        vis2 = rasterize(tris, W, H, (r0, r1))
        vis = vis2.ravel()
        t_raster = perf_counter() - t

        t = perf_counter()
        rows, cols = np.nonzero(vis2 >= 0)
        idx = rows * W + cols
        rows += r0
        if k == 1:
            target, base = out, r0 * W
        else:
            target, base = np.zeros((n_out, (r1 - r0) * W, 3), dtype=np.float32), 0
        for s in range(0, len(idx), SHADE_CHUNK):
            chunk = idx[s:s + SHADE_CHUNK]
            part = shader.shade(rows[s:s + SHADE_CHUNK], cols[s:s + SHADE_CHUNK], vis[chunk])
            dst = chunk + base
            total = part.total
            if not np.isfinite(total).all():
                nonfinite.append(True)
            for c in range(3):  # per-channel scatter: the fastest numpy form for AoS images
                target[0, dst, c] = total[c]
                if layers:
                    target[1, dst, c] = part.ambient[c]
                    target[2, dst, c] = part.diffuse[c]
                    target[3, dst, c] = part.specular[c]
        t_shade = perf_counter() - t

        t = perf_counter()
        covered = (vis >= 0).astype(np.float32)
        if k == 1:
            out_cov[r0 * W:r1 * W] = covered
            np.take(obj_of, vis + 1, out=out_obj[r0 * W:r1 * W])
        else:
            obj = np.take(obj_of, vis + 1)
            o0, o1 = r0 // k * rs.width, r1 // k * rs.width
            out_cov[o0:o1] = _box(covered.reshape(r1 - r0, W, 1), k).ravel()
            blocks = obj.reshape((r1 - r0) // k, k, W // k, k)
            lo, hi = blocks.min(axis=(1, 3)), blocks.max(axis=(1, 3))
            out_obj[o0:o1] = np.where(lo == hi, lo, -2).ravel()   # -2: samples of several objects
            if any(rs.background):  # background fills the uncovered samples before filtering
                target[0, vis < 0] = rs.background
            for li in range(n_out):
                out[li, o0:o1] = _box(target[li].reshape(r1 - r0, W, 3), k).reshape(-1, 3)
        return t_raster, t_shade, perf_counter() - t

    results = []
    if workers > 1 and len(bands) > 1:
        with ThreadPoolExecutor(max_workers=workers) as pool:  # numpy releases the GIL in its array loops
            for res in pool.map(run_band, bands):
                results.append(res)
                if progress is not None:
                    progress(len(results), len(bands))
    else:
        for b in bands:
            results.append(run_band(b))
            if progress is not None:
                progress(len(results), len(bands))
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
        finite = np.isfinite(out)
        # a result beyond float32 (e.g. a 1e30 light 1e-9 from a surface): clamp to the largest float32 and say so
        overflow = int(np.count_nonzero(~finite.all(axis=-1)))
        np.nan_to_num(out, copy=False, nan=0.0, posinf=np.finfo(np.float32).max, neginf=0.0)
        warnings.warn(f"adsref: {overflow} pixel values exceeded float32 and were clamped to its maximum "
                      f"({np.finfo(np.float32).max:.3g})", RuntimeWarning, stacklevel=2)
    if k == 1 and any(rs.background):
        out[0, out_cov == 0] = rs.background
    timings.update(stage)
    timings["resolve"] += perf_counter() - t
    timings["total"] = perf_counter() - t_start
    stats = {"triangles": len(geo.faces), "raster_triangles": len(tris),
             "clipped_pieces": len(tris) - tris.n_direct, "specular_pass": shader.with_specular,
             "near": frame.near, "far": frame.far, "overflow_values": overflow,
             "clamped_vertices": shader.clamped_vertices}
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
    h, w, c = img.shape
    return img.reshape(h // k, k, w // k, k, c).mean(axis=(1, 3), dtype=np.float64).astype(np.float32)


class _Shader:
    """Everything shading needs, precomputed once per render; :meth:`shade` handles one chunk of samples.

    Per raster triangle, the attributes a mode needs are stored as screen-space
    planes (:func:`adsref.rasterization.attribute_planes`): with perspective,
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
        if self.mode == "phong":
            attrs.append(("normal", (geo.normals, -geo.normals if self.two_sided else None)))
            if not frame.perspective:
                attrs.append(("depth", None))
        if self.mode in ("phong", "none"):
            for name in ("ka", "kd", "ks") if self.mode == "phong" else ("kd",):
                if geo.varying[name]:
                    attrs.append((name, (getattr(geo, name), None)))
        if self.any_texture:
            attrs.append(("uv", (geo.uv, None)))
        self.perspective = perspective
        self.slots, self.planes = self._build_planes(attrs, perspective)
        self.geometry64 = self.mode == "phong" and rs.geometry_precision == "float64"
        if self.geometry64:  # the depth plane again, in float64, for positions and light vectors
            depth = tris.z[:, :, None] if not frame.perspective else np.zeros((len(tris), 3, 0))
            planes = attribute_planes(tris, depth, frame.perspective, dtype=np.float64)
            self.depth64 = np.ascontiguousarray(planes[:, 0 if not frame.perspective else -1, :])
            self.X0_64, self.Y0_64 = plane_origin(tris)

    # -- precomputation ----------------------------------------------------------------------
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
        return slots, np.ascontiguousarray(attribute_planes(self.tris, values, perspective).transpose(0, 2, 1))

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
    def _object_value(self, name: str, r: np.ndarray):
        table = self.obj_shininess if name == "shininess" else self.obj_tables[name]
        if len(table) == 1:
            return table[0] if name == "shininess" else table[0][:, None]
        vals = np.take(table, np.take(self.tri_object, r), axis=0)
        return vals if name == "shininess" else vals.T

    def shade(self, i: np.ndarray, j: np.ndarray, r: np.ndarray) -> Layers:
        f32 = np.float32
        if self.mode == "flat":
            g = np.take(self.flat, r, axis=0).T
            return Layers(g[0:3], g[3:6], g[6:9])
        x = j.astype(f32) + f32(0.5)                          # sample centres (exact in float32)
        y = i.astype(f32) + f32(0.5)
        dx = x - np.take(self.X0, r)
        dy = y - np.take(self.Y0, r)
        g = np.take(self.planes, r, axis=0).transpose(1, 2, 0)   # (3 [a, b, c], K + 1, N)
        g = np.ascontiguousarray(g)
        num = g[0] * dx                                        # (K + 1, N), last row the denominator
        num += g[1] * dy
        num += g[2]
        den = num[-1]
        slots = self.slots
        inv_den = (1.0 / den) if self.perspective else None
        attr = (lambda nm: num[slots[nm]] * inv_den) if self.perspective else (lambda nm: num[slots[nm]])  # noqa: E731
        N = len(r)
        kd = np.maximum(attr("kd"), 0) if "kd" in slots else self._object_value("kd", r)
        if self.any_texture:
            tex = np.take(self.tri_textured, r)
            if np.any(tex):
                kd = np.broadcast_to(kd, (3, N)).astype(f32, copy=True)
                kd[:, tex] = self._texture_kd(np.take(self.tri_object, r)[tex], attr("uv")[:, tex])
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

        # phong: renormalize the interpolated normal, reconstruct the position on the primary ray
        n, n2 = normalize(num[slots["normal"]])
        degenerate = n2 <= (1e-6 * den) ** 2 if self.perspective else n2 <= 1e-12
        if np.any(degenerate):  # opposite vertex normals cancel: fall back to the triangle's own normal
            fn = self.geo.face_normals[self.tris.parent[r[degenerate]]]
            flip = np.where(self.tris.back[r[degenerate]] & self.two_sided, -1.0, 1.0)
            n[:, degenerate] = (fn * flip[:, None]).T
        fr = self.frame
        gt = np.float64 if self.geometry64 else f32
        if self.geometry64:
            x, y = j + 0.5, i + 0.5                            # float64 sample centres
            pl = np.take(self.depth64, r, axis=0)
            depth = pl[:, 0] * (x - np.take(self.X0_64, r)) + pl[:, 1] * (y - np.take(self.Y0_64, r)) + pl[:, 2]
            if fr.perspective:
                depth = 1.0 / depth                            # w = 1 / (1/w)
        else:
            depth = inv_den if fr.perspective else num[slots["depth"]][0]
        sx, sy = image_plane(fr, x, y, gt)
        R, U, F = (a.astype(gt)[:, None] for a in (fr.right, fr.up, fr.forward))
        if fr.perspective:
            d = R * sx + U * sy + F
            P = d * depth                                      # camera-relative: eye + w d
            v, _ = normalize(-d.astype(f32))
        else:
            P = R * sx + U * sy + F * depth
            v = np.broadcast_to(-F.astype(f32), P.shape)
        ka = np.maximum(attr("ka"), 0) if "ka" in slots else self._object_value("ka", r)
        ks = np.maximum(attr("ks"), 0) if "ks" in slots else self._object_value("ks", r)
        return shade(P, n, v, ka, kd, ks, self._object_value("shininess", r), self.scene.ambient,
                     self.scene.lights, self.scene.render.specular_model, self.with_specular, origin=fr.eye)
