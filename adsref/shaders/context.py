"""What every shading mode shares: the scene, its geometry and camera, the raster triangles, their materials."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from adsref.geometry.vectors import normalize
from adsref.geometry.world import Geometry
from adsref.shaders.lookup import Materials
from adsref.pipeline.attributes import AttributePlanes
from adsref.pipeline.cameras import CameraFrame
from adsref.pipeline.raster import Fragments, Triangles
from adsref.scene.model import Scene
from adsref.shadows import caster_for_render


@dataclass(frozen=True)
class SampleInputs:
    """What a mode lit on the host (Gouraud, flat, unlit) leaves to each sample, for a backend's sample kernel
    (:mod:`adsref.backends.drjit_modes`): the attribute planes (None where nothing is interpolated), the
    per-triangle layers (flat: (R, 9), else None), the materials and the camera frame."""

    mode: str
    planes: AttributePlanes | None
    table: np.ndarray | None
    materials: Materials
    frame: CameraFrame


@dataclass
class ShadingContext:
    """``two_sided``: back faces lit with flipped normals (``cull = "none"``); ``with_specular``: some ``ks > 0``
    and a light (otherwise no specular pass runs)."""

    scene: Scene
    geo: Geometry
    frame: CameraFrame
    tris: Triangles
    materials: Materials
    two_sided: bool
    with_specular: bool
    shadows: object = None      # adsref.shadows.ShadowCaster where the scene has shadows (else None)

    @classmethod
    def of(cls, scene: Scene, geo: Geometry, frame: CameraFrame, tris: Triangles,
           drawing=None) -> "ShadingContext":
        """``drawing``: who draws the shadow maps (the render backend's
        :class:`adsref.backends.base.DepthDrawing`; default numpy's)."""
        mode = scene.render.shading
        shadows = caster_for_render(scene, geo, frame, drawing) if mode != "none" else None
        return cls(scene, geo, frame, tris, Materials(geo, tris), scene.render.cull == "none",
                   mode != "none" and bool(scene.lights) and geo.any_specular, shadows)

    def view_vectors_world(self, P: np.ndarray) -> np.ndarray:
        """Unit vectors (3, N) from world points to the viewer (the camera's -forward for orthographic)."""
        if self.frame.perspective:
            v, _ = normalize(self.frame.eye[:, None] - P)
            return v
        return np.broadcast_to(-self.frame.forward[:, None], P.shape)

    def material_at(self, planes: AttributePlanes, num: np.ndarray, frag: Fragments, name: str):
        """``ka``, ``kd`` or ``ks`` at the samples: interpolated (clamped at 0: float32 plane rounding) where it
        varies per vertex, else the object's."""
        if name in planes.slots:
            return np.maximum(planes.attribute(num, name), 0)
        return self.materials.object_value(name, frag)

    def kd_at(self, planes: AttributePlanes, num: np.ndarray, frag: Fragments):
        """``kd`` at the samples, the texture's colour on textured objects."""
        kd = self.material_at(planes, num, frag, "kd")
        tex = self.materials.textured_samples(frag)
        if tex is None:
            return kd
        return self.materials.apply_texture(kd, frag, tex, planes.attribute(num, "uv"))

    def uv_attribute(self) -> list:
        """The ``uv`` plane, where some object is textured."""
        return [("uv", self.geo.uv, None)] if self.materials.any_texture else []
