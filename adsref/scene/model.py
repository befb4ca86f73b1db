"""The scene model: typed, immutable dataclasses.

These are plain data.  Scene *files* are parsed and validated in
:mod:`adsref.scene.load` (the boundary); scenes built here in Python get the same
checks from :func:`adsref.scene.validate.validate`, which ``render`` calls first.
Colours are linear RGB triples, vectors are world-space triples (right-handed).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal, Union

import numpy as np

from adsref.scene.attenuation import AttenuationModel

Vec3 = tuple[float, float, float]

SHADING_MODES = ("none", "flat", "gouraud", "phong")
SPECULAR_MODELS = ("phong", "blinn", "phong_normalized", "blinn_normalized")
INTERPOLATIONS = ("perspective", "screen")
CULL_MODES = ("back", "none")
CAMERA_TYPES = ("perspective", "orthographic")
NORMAL_MODES = ("mean", "area", "angle", "mesh")
SPOT_FALLOFFS = ("linear_angle", "linear_cosine", "smoothstep", "d3d9",
                 "gltf", "threejs", "filament", "babylon", "blender")  # the last five: a glTF cone as each reads it
VERTEX_COLOR_TARGETS = ("ambient", "diffuse", "specular")
SHADOW_MODES = ("none", "exact", "map")
PCF_KERNELS = (1, 3, 5)


@dataclass(frozen=True)
class ShadowMapSettings:
    """``[render.shadow_map]`` (used with ``shadows = "map"``, :mod:`adsref.shadows.maps`).

    ``size``: texels per side of each map (a cube face for point lights); ``bias``, ``slope_bias`` and
    ``normal_offset`` are in texels (the world size of one texel at the shaded point), so they do not depend on
    the scene's scale: a point is lit where its depth ``<= D + tau (bias + slope_bias tan theta)``; ``pcf``: the
    k x k percentage-closer kernel (1, 3 or 5).
    """

    size: int = 2048
    bias: float = 1.0
    slope_bias: float = 1.0
    pcf: int = 1
    normal_offset: float = 0.0


@dataclass(frozen=True)
class RenderSettings:
    """``[render]``: image size, shading mode, specular model, anti-aliasing.

    ``geometry_precision``: the dtype of per-sample positions and light vectors
    in Phong shading.  ``auto`` (default): float32, and float64 for the
    triangles where a bound on the float32 error of ``L - P`` exceeds 32 ulp (a
    light close to a surface far from the camera, or a light touching a
    triangle's bounding ball) or where a light lies so nearly in a triangle's
    plane that float32 cannot decide the sign of ``n.l`` (then normals and the
    lighting run in float64 too, :mod:`adsref.pipeline.precision`);
    ``float64``: everywhere; ``float32``: nowhere (fastest, with ~1e-7 x
    distance position error).

    ``max_memory``: the memory budget in bytes (TOML also takes ``"4 GiB"``); ``None``
    uses ``ADSREF_MAX_MEMORY``, else a share of the memory available
    (:mod:`adsref.pipeline.budget`).

    ``shadows``: ``none`` (the lecture's model, no occlusion), ``exact`` (a shadow ray from
    every shaded point to every light that can light it, :mod:`adsref.shadows`) or ``map`` (classic shadow maps,
    ``shadow_map``).
    """

    width: int = 320
    height: int = 240
    shading: Literal["none", "flat", "gouraud", "phong"] = "phong"
    specular_model: Literal["phong", "blinn", "phong_normalized", "blinn_normalized"] = "phong"
    ssaa: int = 1
    background: Vec3 = (0.0, 0.0, 0.0)
    cull: Literal["back", "none"] = "back"
    interpolation: Literal["perspective", "screen"] = "perspective"
    geometry_precision: Literal["auto", "float64", "float32"] = "auto"
    max_memory: int | None = None
    shadows: Literal["none", "exact", "map"] = "none"
    shadow_map: ShadowMapSettings = field(default_factory=ShadowMapSettings)


@dataclass(frozen=True)
class Camera:
    """``[camera]``: look-at camera; ``fov`` is the vertical field of view in degrees.

    ``near``/``far`` default to ``None``: fitted to the scene's bounding sphere
    (see :func:`adsref.pipeline.cameras.clip_range`).  ``height`` is the world height of
    an orthographic view.
    """

    position: Vec3 = (0.0, 1.0, 4.0)
    target: Vec3 = (0.0, 0.0, 0.0)
    up: Vec3 = (0.0, 1.0, 0.0)
    fov: float = 45.0
    type: Literal["perspective", "orthographic"] = "perspective"
    height: float = 2.0
    near: float | None = None
    far: float | None = None


@dataclass(frozen=True)
class Material:
    """``[objects.material]``: the lecture's per-surface reflected colours.

    Unspecified ambient/diffuse colours are white, as the lecture advises
    ("if we want to leave one out, we give white (1,1,1)"); the specular colour
    defaults to black (a matte surface).  ``texture`` replaces ``kd`` by a
    bilinearly sampled image ("mesh" uses the texture carried by the mesh
    file).  ``vertex_colors`` names which of ka/kd/ks a mesh's per-vertex
    colours replace.  ``color_space`` says how 8-bit texture and vertex colours
    are encoded ("srgb" is decoded to linear).
    """

    ambient: Vec3 = (1.0, 1.0, 1.0)
    diffuse: Vec3 = (1.0, 1.0, 1.0)
    specular: Vec3 = (0.0, 0.0, 0.0)
    shininess: float = 32.0
    texture: str | None = None
    vertex_colors: tuple[str, ...] = ("diffuse",)
    color_space: Literal["srgb", "linear"] = "srgb"


@dataclass(frozen=True, eq=False)
class MeshData:
    """A triangle mesh given directly (Python API) or loaded from a file.

    ``vertices`` (V,3), ``faces`` (F,3) counter-clockwise = front.  Optional
    per-vertex ``normals`` (V,3), ``uv`` (V,2), linear colours ``ka``/``kd``/``ks``
    (V,3), a mesh file's single vertex-colour set ``colors`` (V,3, linear; it
    replaces the colours the material's ``vertex_colors`` names), and a linear
    ``texture`` (h,w,3) for kd.
    """

    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray | None = None
    uv: np.ndarray | None = None
    ka: np.ndarray | None = None
    kd: np.ndarray | None = None
    ks: np.ndarray | None = None
    colors: np.ndarray | None = None
    texture: np.ndarray | None = None


@dataclass(frozen=True)
class SceneObject:
    """``[[objects]]``: a mesh (built-in name, file path or :class:`MeshData`), its transform and material.

    The transform applies scale, then rotation (x, then y, then z, degrees),
    then translation: ``M = T * Rz * Ry * Rx * S``.
    """

    mesh: Union[str, MeshData] = "plane"
    params: dict = field(default_factory=dict)
    translate: Vec3 = (0.0, 0.0, 0.0)
    rotate: Vec3 = (0.0, 0.0, 0.0)
    scale: Vec3 = (1.0, 1.0, 1.0)
    material: Material = field(default_factory=Material)
    normals: Literal["mean", "area", "angle", "mesh"] = "mean"
    name: str = ""


@dataclass(frozen=True)
class DirectionalLight:
    """Parallel rays travelling along ``direction``; ``f = 1``."""

    direction: Vec3 = (0.0, -1.0, 0.0)
    color: Vec3 = (1.0, 1.0, 1.0)
    specular: Vec3 | None = None
    shadows: bool = True
    type: Literal["directional"] = "directional"


@dataclass(frozen=True)
class PointLight:
    """Omnidirectional light at ``position``; ``f = att(r)``: ``[a0, a1, a2]`` or an engine
    :class:`~adsref.scene.attenuation.AttenuationModel`."""

    position: Vec3 = (0.0, 1.0, 0.0)
    color: Vec3 = (1.0, 1.0, 1.0)
    specular: Vec3 | None = None
    attenuation: "Vec3 | AttenuationModel" = (0.0, 0.0, 1.0)
    shadows: bool = True
    type: Literal["point"] = "point"


@dataclass(frozen=True)
class SpotLight:
    """Point light limited to a cone about ``direction``; ``f = att(r) * spot(theta)``.

    ``inner``/``outer`` are half-angles in degrees; ``exponent`` is the
    Direct3D 9 ``Falloff`` power used by ``falloff = "d3d9"``.
    """

    position: Vec3 = (0.0, 2.0, 0.0)
    direction: Vec3 = (0.0, -1.0, 0.0)
    color: Vec3 = (1.0, 1.0, 1.0)
    specular: Vec3 | None = None
    attenuation: "Vec3 | AttenuationModel" = (0.0, 0.0, 1.0)
    inner: float = 20.0
    outer: float = 30.0
    falloff: Literal["linear_angle", "linear_cosine", "smoothstep", "d3d9",
                     "gltf", "threejs", "filament", "babylon", "blender"] = "linear_angle"
    exponent: float = 1.0
    shadows: bool = True
    type: Literal["spot"] = "spot"


@dataclass(frozen=True)
class AreaLight:
    """The lecture's area light: directional rays passing through a parallelogram.

    Corners are ``center +- edge1/2 +- edge2/2``.  ``f = 1`` where the ray from
    the shaded point back towards the light (along ``-direction``) crosses the
    rectangle, else 0.
    """

    direction: Vec3 = (0.0, -1.0, 0.0)
    center: Vec3 = (0.0, 2.0, 0.0)
    edge1: Vec3 = (1.0, 0.0, 0.0)
    edge2: Vec3 = (0.0, 0.0, 1.0)
    color: Vec3 = (1.0, 1.0, 1.0)
    specular: Vec3 | None = None
    shadows: bool = True
    type: Literal["area"] = "area"


@dataclass(frozen=True)
class RectangleLight:
    """A rectangular Lambertian emitter of uniform radiance ``color`` (a physical area light).

    Corners ``center +- edge1/2 +- edge2/2``; it emits on the side of
    ``edge1 x edge2`` only (as Mitsuba's ``area`` emitter on a ``rectangle``).
    Diffuse: ``kd * color * F`` with ``F`` the exact point-to-polygon form
    factor (Lambert's formula, clipped to the surface's horizon:
    :func:`adsref.lights.incident.rectangle_form_factor`).  Specular: the classic term
    along the rectangle's irradiance vector (a representative direction).  With ``[render] shadows = "exact"``
    both are scaled by the visible share of the rectangle, estimated from ``shadow_samples`` stratified points.
    """

    center: Vec3 = (0.0, 2.0, 0.0)
    edge1: Vec3 = (1.0, 0.0, 0.0)
    edge2: Vec3 = (0.0, 0.0, -1.0)
    color: Vec3 = (1.0, 1.0, 1.0)
    specular: Vec3 | None = None
    shadows: bool = True
    shadow_samples: int = 16
    type: Literal["rectangle"] = "rectangle"


# Every light type carries ``shadows`` (default True): with ``[render] shadows`` on, ``shadows = false`` makes that
# light cast none.
Light = Union[DirectionalLight, PointLight, SpotLight, AreaLight, RectangleLight]


@dataclass(frozen=True)
class Scene:
    """A whole scene; ``base_dir`` resolves relative mesh and texture paths."""

    render: RenderSettings = field(default_factory=RenderSettings)
    camera: Camera = field(default_factory=Camera)
    ambient: Vec3 = (0.0, 0.0, 0.0)
    objects: tuple[SceneObject, ...] = ()
    lights: tuple[Light, ...] = ()
    base_dir: Path | None = None
    source: str = "<scene>"


def specular_color(light: Light) -> Vec3:
    """``S_i``: the light's specular colour, defaulting to its colour ``D_i`` (the ADS model, docs/model.md)."""
    return light.color if light.specular is None else light.specular
