"""The image as a function of the fitted parameters, with its Jacobian, on the fixed visibility buffer.

The ADS model is evaluated on the captured samples (:mod:`adsref.fitting.gbuffer`) by the renderer's one definition,
:func:`adsref.shaders.ads.shade`, over an ``ops`` namespace (:mod:`adsref.backends.arrays`):

- with drjit's LLVM backend, over ``drjit.llvm.ad`` arrays: the parameters are AD scalars put into the scene's
  lights and materials, and each column of the Jacobian is one forward-mode pass (``dr.forward_from``, Mitsuba 3's
  and drjit's automatic differentiation), about one shading pass of the samples each;
- without it (no LLVM 16+), or for a parameter whose constants the renderer derives on the host in a way AD
  cannot follow (the engines' glTF spot cones: Filament's float32 ``fast::cos``), by central differences of the
  same function on numpy.

Pixels are the box filter of their samples (``ssaa = k``: the mean of k x k), so the image and each Jacobian
column are sums over samples (``np.bincount``).
"""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import DrjitArrays
from adsref.backends.runtime import drjit_llvm
from adsref.fitting.gbuffer import GBuffer
from adsref.fitting.params import MATERIAL_COLOURS, Param, bounds, split, with_values
from adsref.lights.incident import in_frame
from adsref.lights.spot import GLTF_FALLOFFS
from adsref.scene.model import Scene
from adsref.shaders.ads import shade

PARTS = ("ambient", "diffuse", "specular")


def ad_capable(scene: Scene, p: Param) -> bool:
    """Whether drjit's AD follows ``p`` through the model: all but a glTF cone's angles, whose constants the
    engines' curves take on the host (:mod:`adsref.lights.cones`)."""
    return not (p.field in ("inner", "outer") and scene.lights[p.index].falloff in GLTF_FALLOFFS)


class ImageModel:
    """``image(x)`` and ``jacobian(x)`` of ``scene``'s render on ``gbuf`` for the flat parameter vector ``x``
    (``params`` in order, vectors as 3 numbers): the sum of the layers ``parts`` times ``scale`` at the pixels of
    ``region`` (a flat index array), as (len(region), 3) float64 and (len(region) * 3, len(x))."""

    def __init__(self, scene: Scene, gbuf: GBuffer, params: tuple[Param, ...], parts=PARTS, scale: float = 1.0,
                 region: np.ndarray | None = None, use_ad: bool | None = None):
        self.scene, self.gbuf, self.params, self.parts, self.scale = scene, gbuf, params, tuple(parts), scale
        n_pix = gbuf.shape[0] * gbuf.shape[1]
        self.region = np.flatnonzero(gbuf.mask.ravel()) if region is None else region
        dr, _ = drjit_llvm()
        self.use_ad = dr is not None if use_ad is None else (use_ad and dr is not None)
        self.ad_columns = [ad_capable(scene, p) and self.use_ad for p in params for _ in range(p.size)]
        self.with_specular = gbuf.with_specular or any(p.field in ("specular", "shininess") for p in params)
        self._n_pix = n_pix
        self._device = _Uploaded(gbuf) if self.use_ad else None
        self.passes = 0     # shading passes of the samples (a forward-mode column is one)

    @property
    def gradient(self) -> str:
        """How the Jacobian is taken: ``"drjit AD"``, ``"finite differences"`` or both."""
        kinds = {"drjit AD" if ad else "finite differences" for ad in self.ad_columns}
        return " and ".join(sorted(kinds))

    def image(self, x: np.ndarray) -> np.ndarray:
        """The model's pixels over the region, (R, 3) float64."""
        if self.use_ad:
            cols, _ = self._ad(x, ())
        else:
            cols = self._numpy(x)
        return self._resolve(cols)

    def jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(image, J)``: the region's pixels (R, 3) and ``d image / d x`` as (R * 3, len(x)), rows ordered
        pixel-major as ``image.ravel()``."""
        ad = [j for j, a in enumerate(self.ad_columns) if a]
        if self.use_ad:
            cols, grads = self._ad(x, ad)
        else:
            cols, grads = self._numpy(x), {}
        img = self._resolve(cols)
        J = np.empty((img.size, len(x)))
        for j in range(len(x)):
            if j in grads:
                J[:, j] = self._resolve(grads[j]).ravel()
            else:   # central differences of the same function, a step of 1e-3 of the value (1e-3 at 0)
                h = 1e-3 * max(abs(float(x[j])), 1.0)
                lo, hi = self._clamped(x, j, -h), self._clamped(x, j, h)
                J[:, j] = (self.image(hi) - self.image(lo)).ravel() / (hi[j] - lo[j])
        return img, J

    def _clamped(self, x, j, step):
        y = np.array(x, dtype=np.float64)
        lower, upper = bounds(self.params)
        y[j] = np.clip(y[j] + step, lower[j], upper[j])
        return y

    def _resolve(self, cols) -> np.ndarray:
        """Samples' colours (3 arrays of N) to the region's pixels: ``weight * sum`` of each pixel's samples."""
        g = self.gbuf
        out = np.stack([np.bincount(g.pixel, weights=c, minlength=self._n_pix) for c in cols], axis=-1)
        return out[self.region] * (g.weight * self.scale)

    def _lights(self, scene: Scene):
        g = self.gbuf
        return tuple(in_frame(light, g.rotation, g.eye) for light in scene.lights)

    def _numpy(self, x: np.ndarray) -> list[np.ndarray]:
        """The samples' colours on numpy (the renderer's reference arithmetic)."""
        self.passes += 1
        s = self.gbuf.surface
        fitted = with_values(self.scene, self.params, split(self.params, x))
        ka, kd, ks, shin = _materials_numpy(fitted, self.gbuf, self.params)
        out = shade(s.P, s.n, s.v, ka, kd, ks, shin, fitted.ambient, self._lights(fitted),
                    fitted.render.specular_model, self.with_specular, visibility=s.visibility)
        return [sum(getattr(out, p)[c].astype(np.float64) for p in self.parts) for c in range(3)]

    def _ad(self, x: np.ndarray, columns) -> tuple[list[np.ndarray], dict]:
        """The samples' colours on drjit, and forward-mode derivatives for ``columns`` of ``x``."""
        dev = self._device
        dr, A = dev.dr, dev.A
        theta = [dr.opaque(A.Float, float(v)) for v in x]   # kernel parameters: other values reuse the kernels
        for j in columns:
            dr.enable_grad(theta[j])
        values, at = [], 0
        for p in self.params:
            values.append(theta[at] if p.size == 1 else tuple(theta[at:at + 3]))
            at += p.size
        fitted = with_values(self.scene, self.params, values)
        ka, kd, ks, shin = dev.materials(fitted, self.params)
        out = shade(dev.P, dev.n, dev.v, ka, kd, ks, shin, fitted.ambient, self._lights(fitted),
                    fitted.render.specular_model, self.with_specular, ops=dev.ops, visibility=dev.visibility)
        cols = [sum((getattr(out, p)[c] for p in self.parts), A.Float(0.0)) for c in range(3)]
        cols = [c + dr.zeros(A.Float, len(self.gbuf)) if dr.width(c) == 1 else c for c in cols]
        dr.eval(cols)
        self.passes += 1
        primal = [np.asarray(dr.detach(c).numpy(), dtype=np.float64) for c in cols]
        grads = {}
        for j in columns:
            dr.forward_from(theta[j], flags=dr.ADFlag.ClearVertices)
            grads[j] = [np.asarray(dr.grad(c).numpy(), dtype=np.float64) for c in cols]
            for c in cols:
                dr.clear_grad(c)
            self.passes += 1
        return primal, grads


SLOTS = {**MATERIAL_COLOURS, "shininess": "shininess"}


def fitted_materials(scene: Scene, params, base: dict, on, where) -> tuple:
    """``ka``, ``kd``, ``ks`` (three components each) and shininess at the samples, ``base`` with each fitted
    object's values put on its samples: ``on(i)`` the samples of object ``i``, ``where(mask, value, current)``
    the backend's select (numpy's ``where``, drjit's ``select``: then the values may be AD scalars)."""
    out = dict(base)
    for p in params:
        if p.kind != "material":
            continue
        name, value, mask = SLOTS[p.field], getattr(scene.objects[p.index].material, p.field), on(p.index)
        out[name] = (where(mask, value, out[name]) if name == "shininess" else
                     tuple(where(mask, value[c], out[name][c]) for c in range(3)))
    return out["ka"], out["kd"], out["ks"], out["shininess"]


def _materials_numpy(scene: Scene, gbuf: GBuffer, params) -> tuple:
    s = gbuf.surface
    base = {"ka": tuple(s.ka), "kd": tuple(s.kd), "ks": tuple(s.ks), "shininess": s.shininess}
    return fitted_materials(scene, params, base, lambda i: gbuf.object == i,
                            lambda m, v, cur: np.where(m, np.float32(v), cur))


class _Uploaded:
    """The captured samples as ``drjit.llvm.ad`` arrays, uploaded once."""

    def __init__(self, gbuf: GBuffer):
        import drjit as dr
        import drjit.llvm.ad as A

        self.dr, self.A, self.ops = dr, A, DrjitArrays(dr, A)
        s = gbuf.surface
        vec = lambda a: tuple(A.Float(np.ascontiguousarray(a[c])) for c in range(3))  # noqa: E731
        self.P, self.n, self.v = vec(s.P), vec(s.n), vec(s.v)
        self.ka, self.kd, self.ks = vec(s.ka), vec(s.kd), vec(s.ks)
        self.shininess = A.Float(np.ascontiguousarray(s.shininess))
        self.visibility = None if s.visibility is None else tuple(None if a is None else A.Float(a)
                                                                    for a in s.visibility)
        self.object = A.Int32(gbuf.object.astype(np.int32))

    def materials(self, scene: Scene, params) -> tuple:
        """``ka``, ``kd``, ``ks`` and shininess with each fitted object's (AD) values selected on its samples."""
        base = {"ka": self.ka, "kd": self.kd, "ks": self.ks, "shininess": self.shininess}
        return fitted_materials(scene, params, base, lambda i: self.object == i, self.dr.select)


class RenderedImageModel:
    """The same interface by whole renders (flat and Gouraud shading light per triangle or per vertex, not per
    sample): ``image(x)`` renders the scene, ``jacobian(x)`` takes forward differences, one render per number."""

    gradient = "finite differences of whole renders"

    def __init__(self, scene: Scene, params: tuple[Param, ...], parts, scale: float, region: np.ndarray):
        self.scene, self.params, self.parts, self.scale, self.region = scene, params, tuple(parts), scale, region
        self.passes = 0

    def image(self, x: np.ndarray) -> np.ndarray:
        from adsref.pipeline.render import render

        self.passes += 1
        res = render(with_values(self.scene, self.params, split(self.params, x)))
        img = sum(res.layers[p].astype(np.float64) for p in self.parts).reshape(-1, 3)
        return img[self.region] * self.scale

    def jacobian(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        img = self.image(x)
        upper = bounds(self.params)[1]
        J = np.empty((img.size, len(x)))
        for j in range(len(x)):
            h = 1e-4 * max(abs(float(x[j])), 1.0)
            y = np.array(x, dtype=np.float64)
            y[j] = y[j] + h if y[j] + h <= upper[j] else y[j] - h
            J[:, j] = (self.image(y) - img).ravel() / (y[j] - x[j])
        return img, J
