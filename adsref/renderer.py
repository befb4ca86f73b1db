"""The ADS rasterizer pipeline: geometry -> clip -> raster (visibility buffer) -> shade -> resolve.

Shading is deferred: after the z-buffer has picked one triangle per sample,
each visible sample is shaded exactly once (flat: per triangle, Gouraud: per
vertex then interpolated, Phong: per sample).  Samples are processed in image
bands and shading chunks, so memory is bounded by the output image.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from time import perf_counter

import numpy as np

from .cameras import CameraFrame, camera_frame, primary_rays
from .geometry import Geometry, build_geometry
from .normals import safe_normalize
from .rasterization import Triangles, barycentric_planes, rasterize, setup_triangles
from .scene import Scene
from .shading import Layers, shade
from .textures import sample_bilinear

BAND_SAMPLES = 1 << 22   # samples rasterized at once (bounds the z-buffer and band buffers)
SHADE_CHUNK = 1 << 16    # samples shaded at once (keeps temporaries in cache)
LAYER_NAMES = ("ambient", "diffuse", "specular")


@dataclass
class RenderResult:
    """``rgb`` float32 (H, W, 3) linear; ``mask`` bool (H, W) covered pixels; ``layers`` the ambient, diffuse and
    specular parts (zero off coverage; with ``ssaa > 1`` each is the box-filtered mean of its samples);
    ``coverage`` the fraction of samples covered; ``timings`` seconds per stage."""

    rgb: np.ndarray
    mask: np.ndarray
    layers: dict[str, np.ndarray]
    timings: dict[str, float]
    coverage: np.ndarray
    stats: dict = field(default_factory=dict)


def render(scene: Scene) -> RenderResult:
    """Render ``scene`` with the classic ADS model (SPEC sections 2 and 3)."""
    timings: dict[str, float] = {}
    t_start = perf_counter()
    geo = build_geometry(scene)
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
    shader = _Shader(scene, geo, frame, tris)
    timings["setup"] = perf_counter() - t

    out_rgb = np.empty((rs.height, rs.width, 3), dtype=np.float32)
    out_layers = {name: np.empty((rs.height, rs.width, 3), dtype=np.float32) for name in LAYER_NAMES}
    out_cov = np.empty((rs.height, rs.width), dtype=np.float32)
    background = np.asarray(rs.background, dtype=np.float32)
    band_rows = max(k, (BAND_SAMPLES // W) // k * k)
    t_raster = t_shade = t_resolve = 0.0
    for r0 in range(0, H, band_rows):
        r1 = min(H, r0 + band_rows)
        t = perf_counter()
        vis = rasterize(tris, W, H, (r0, r1)).ravel()
        t_raster += perf_counter() - t

        t = perf_counter()
        band = np.zeros((3, (r1 - r0) * W, 3), dtype=np.float32)   # layer, sample, channel
        idx = np.flatnonzero(vis >= 0)
        for s in range(0, len(idx), SHADE_CHUNK):
            chunk = idx[s:s + SHADE_CHUNK]
            layers = shader.shade(chunk // W + r0, chunk % W, vis[chunk])
            for li, name in enumerate(LAYER_NAMES):
                band[li, chunk] = getattr(layers, name).T
        t_shade += perf_counter() - t

        t = perf_counter()
        covered = (vis >= 0).reshape(r1 - r0, W)
        rgb = band.sum(axis=0).reshape(r1 - r0, W, 3)
        rgb[~covered] = background
        o0, o1 = r0 // k, r1 // k
        out_rgb[o0:o1] = _box(rgb, k)
        for li, name in enumerate(LAYER_NAMES):
            out_layers[name][o0:o1] = _box(band[li].reshape(r1 - r0, W, 3), k)
        out_cov[o0:o1] = _box(covered.astype(np.float32)[..., None], k)[..., 0]
        t_resolve += perf_counter() - t
    timings["raster"] = t_raster
    timings["shade"] = t_shade
    timings["resolve"] = t_resolve
    timings["total"] = perf_counter() - t_start
    stats = {"triangles": len(geo.faces), "raster_triangles": len(tris),
             "clipped_pieces": len(tris) - tris.n_direct, "specular_pass": shader.with_specular,
             "near": frame.near, "far": frame.far}
    return RenderResult(rgb=out_rgb, mask=out_cov > 0, layers=out_layers, timings=timings, coverage=out_cov,
                        stats=stats)


def _box(img: np.ndarray, k: int) -> np.ndarray:
    """Box filter: the mean of each k x k block of samples (SPEC section 3, Mitsuba's ``box`` rfilter)."""
    if k == 1:
        return img
    h, w, c = img.shape
    return img.reshape(h // k, k, w // k, k, c).mean(axis=(1, 3), dtype=np.float64).astype(np.float32)


class _Shader:
    """Everything shading needs, precomputed once per render; :meth:`shade` handles one chunk of samples."""

    def __init__(self, scene: Scene, geo: Geometry, frame: CameraFrame, tris: Triangles):
        self.scene = scene
        self.geo = geo
        self.frame = frame
        self.tris = tris
        rs = scene.render
        self.mode = rs.shading
        self.two_sided = rs.cull == "none"
        self.with_specular = self.mode != "none" and bool(scene.lights) and geo.any_specular
        self.planes = barycentric_planes(tris.X, tris.Y)
        self.textured = np.array([t is not None for t in geo.textures], dtype=bool)
        if self.mode == "flat":
            self.face_layers = [self._flat_layers(False)] + ([self._flat_layers(True)] if self.two_sided else [])
        elif self.mode == "gouraud":
            self.vertex_layers = [self._vertex_layers(False)] + ([self._vertex_layers(True)] if self.two_sided else [])

    # -- per-triangle and per-vertex lighting ---------------------------------------------------
    def _view_vectors(self, P: np.ndarray) -> np.ndarray:
        """Unit vectors from points (3, N) to the viewer (the eye; for orthographic, against the view direction)."""
        if self.frame.perspective:
            return safe_normalize(self.frame.eye[:, None] - P, axis=0)
        return np.broadcast_to(-self.frame.forward[:, None], P.shape)

    def _kd_lit(self, kd: np.ndarray, textured_points: np.ndarray) -> np.ndarray:
        """kd for lighting at vertices: 1 where a texture modulates the result per fragment (GL_MODULATE)."""
        return np.where(textured_points[None, :], 1.0, kd)

    def _flat_layers(self, flip: bool) -> Layers:
        """Flat shading: the model once per triangle at its centroid with the triangle normal."""
        g = self.geo
        P = g.vertices[g.faces].mean(axis=1).T
        n = (-g.face_normals if flip else g.face_normals).T
        third = np.full((len(g.faces), 3), 1.0 / 3.0)
        ka, kd, ks, shin = (self._face_material(name, third) for name in ("ka", "kd", "ks", "shininess"))
        tex_obj = self.textured[g.face_object]
        if np.any(tex_obj):
            kd = np.broadcast_to(kd, (3, len(g.faces))).copy()
            kd[:, tex_obj] = self._texture_kd(np.nonzero(tex_obj)[0], third[tex_obj])
        return shade(P, n, self._view_vectors(P), ka, kd, ks, shin, self.scene.ambient, self.scene.lights,
                     self.scene.render.specular_model, self.with_specular)

    def _vertex_layers(self, flip: bool) -> Layers:
        """Gouraud shading: the model at every vertex with the vertex normal (kd = 1 under a texture)."""
        g = self.geo
        P = g.vertices.T
        n = (-g.normals if flip else g.normals).T
        textured_v = np.zeros(len(g.vertices), dtype=bool)
        if np.any(self.textured):
            textured_v[g.faces[self.textured[g.face_object]].ravel()] = True
        return shade(P, n, self._view_vectors(P), g.ka.T, self._kd_lit(g.kd.T, textured_v), g.ks.T, g.shininess,
                     self.scene.ambient, self.scene.lights, self.scene.render.specular_model, self.with_specular)

    # -- materials ------------------------------------------------------------------------------
    def _face_material(self, name: str, bary: np.ndarray, faces: np.ndarray | None = None):
        """Material value at barycentrics ``bary`` (N, 3) of triangles ``faces`` (all when None): (3, N) or (N,)."""
        g = self.geo
        fidx = slice(None) if faces is None else faces
        if name == "shininess":
            if len(g.object_shininess) == 1:
                return g.object_shininess[0]
            return g.object_shininess[g.face_object[fidx]]
        if g.varying[name]:
            vals = getattr(g, name)
            vids = g.faces[fidx]
            return np.einsum("nk,nkc->cn", bary, vals[vids])
        table = getattr(g, f"object_{name}")
        if len(table) == 1:
            return table[0][:, None]
        return table[g.face_object[fidx]].T

    def _texture_kd(self, faces: np.ndarray, bary: np.ndarray) -> np.ndarray:
        """kd from each face's object texture at the interpolated UV; (3, N)."""
        g = self.geo
        uv = np.einsum("nk,nkc->cn", bary, g.uv[g.faces[faces]])
        out = np.empty((3, len(faces)))
        objs = g.face_object[faces]
        for o in np.unique(objs):  # loop over textured objects, not pixels
            sel = objs == o
            out[:, sel] = sample_bilinear(g.textures[o], uv[:, sel])
        return out

    # -- per-sample -----------------------------------------------------------------------------
    def _barycentrics(self, i, j, r, perspective: bool):
        """Barycentrics (N, 3) in the *original* triangle at sample centres, and the screen-space ones of the raster triangle."""
        x = j + 0.5
        y = i + 0.5
        pl = self.planes[r]
        lam = pl[:, :, 0] * x[:, None] + pl[:, :, 1] * y[:, None] + pl[:, :, 2]
        if perspective:
            num = lam * self.tris.q[r]
            b = num / num.sum(axis=1, keepdims=True)
        else:
            b = lam
        pieces = r >= self.tris.n_direct
        if np.any(pieces):
            b = b.copy()
            b[pieces] = np.einsum("ni,nik->nk", b[pieces], self.tris.piece_bary[r[pieces] - self.tris.n_direct])
        return b, lam

    def _positions(self, i, j, r, lam) -> np.ndarray:
        """World positions (3, N) of the surface at sample centres, from the interpolated depth along the primary ray."""
        o, d = primary_rays(self.frame, i, j)
        if self.frame.perspective:
            depth = 1.0 / np.einsum("nk,nk->n", lam, self.tris.q[r])
        else:
            depth = np.einsum("nk,nk->n", lam, self.tris.z[r])
        return o + d * depth

    def shade(self, i: np.ndarray, j: np.ndarray, r: np.ndarray) -> Layers:
        g = self.geo
        p = self.tris.parent[r]
        back = self.tris.back[r]
        N = len(r)
        if self.mode == "flat":
            src = self.face_layers
            pick = (lambda a: a[:, p]) if not self.two_sided else \
                (lambda a0, a1: np.where(back[None, :], a1[:, p], a0[:, p]))
            if not self.two_sided:
                return Layers(*(pick(getattr(src[0], nm)) for nm in LAYER_NAMES))
            return Layers(*(pick(getattr(src[0], nm), getattr(src[1], nm)) for nm in LAYER_NAMES))

        persp = self.frame.perspective and not (self.mode == "gouraud" and self.scene.render.interpolation == "screen")
        b, lam = self._barycentrics(i, j, r, persp)
        vids = g.faces[p]
        tex = self.textured[g.face_object[p]] if np.any(self.textured) else None
        if self.mode == "gouraud":
            out = []
            for nm in LAYER_NAMES:
                vals = getattr(self.vertex_layers[0], nm)
                c = np.einsum("nk,cnk->cn", b, vals[:, vids])
                if self.two_sided and np.any(back):
                    vb = getattr(self.vertex_layers[1], nm)
                    c[:, back] = np.einsum("nk,cnk->cn", b[back], vb[:, vids[back]])
                out.append(c)
            if tex is not None and np.any(tex):
                out[1][:, tex] *= self._texture_kd(p[tex], b[tex])
            return Layers(*out)

        kd = self._face_material("kd", b, p)
        if tex is not None and np.any(tex):
            kd = np.broadcast_to(kd, (3, N)).copy()
            kd[:, tex] = self._texture_kd(p[tex], b[tex])
        if self.mode == "none":
            z = np.zeros((3, N))
            return Layers(ambient=z, diffuse=np.broadcast_to(kd, (3, N)).copy(), specular=z.copy())

        # phong: interpolate and renormalize the normal, evaluate the model per sample
        n = np.einsum("nk,nkc->cn", b, g.normals[vids])
        length = np.sqrt(np.einsum("cn,cn->n", n, n))
        degenerate = length < 1e-6
        n = n / np.where(degenerate, 1.0, length)
        if np.any(degenerate):  # opposite vertex normals cancel: fall back to the triangle's own normal
            n[:, degenerate] = g.face_normals[p[degenerate]].T
        if self.two_sided:
            n = np.where(back[None, :], -n, n)
        P = self._positions(i, j, r, lam)
        ka = self._face_material("ka", b, p)
        ks = self._face_material("ks", b, p)
        shin = self._face_material("shininess", b, p)
        return shade(P, n, self._view_vectors(P), ka, kd, ks, shin, self.scene.ambient, self.scene.lights,
                     self.scene.render.specular_model, self.with_specular)
