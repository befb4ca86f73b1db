"""The parameters a fit may move: key paths (as in sweeps: ``lights[0].attenuation``, ``objects[1].material.shininess``)
resolved against a scene, with their bounds from the scene schema, and the values put back into a scene.

Fittable are the values the shading stage reads and nothing that moves geometry, silhouettes or shadows (with the
visibility buffer held fixed, the image is a smooth function of these): a light's ``color`` and ``specular``, its
``attenuation`` (the lecture's three coefficients, one of them, or a named model's parameter:
``lights[0].attenuation.radius``), a spot's ``inner``, ``outer`` and ``exponent``, ``ambient.color``, and an
object's ``material.ambient``, ``diffuse``, ``specular`` and ``shininess``.  Everything else is refused with the
reason (:class:`~adsref.errors.SceneError`, exit 2).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from adsref.errors import SceneError
from adsref.scene.attenuation import MODEL_PARAMS, AttenuationModel
from adsref.scene.model import Scene, specular_color

COLOUR_LIMIT = math.inf
MAX_SHININESS = 1e6          # the scene loader's limit
LIGHT_GEOMETRY = ("position", "direction", "center", "edge1", "edge2")
MATERIAL_COLOURS = {"ambient": "ka", "diffuse": "kd", "specular": "ks"}
# model parameters with a hard cut-off or a table row: the image is a step function of them
STEPPED = {("d3d9", "range"), ("ogre", "range")}


@dataclass(frozen=True)
class Param:
    """One fitted key: ``kind`` (``"light"``, ``"ambient"``, ``"material"``), the light or object ``index``, the
    ``field`` (``color``, ``attenuation``, ``shininess``, ...), ``part`` (a coefficient's index or a model
    parameter's name, else None), its ``initial`` value (1 or 3 numbers) and the schema's ``lower`` and ``upper``
    bounds of each."""

    key: str
    kind: str
    index: int
    field: str
    part: int | str | None
    initial: tuple[float, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @property
    def size(self) -> int:
        return len(self.initial)

    def labels(self) -> list[str]:
        """The key of each number: ``key`` for a scalar, ``key[0..2]`` for a vector."""
        return [self.key] if self.size == 1 else [f"{self.key}[{i}]" for i in range(self.size)]


def _tokens(key: str, source: str) -> tuple:
    from adsref.scene.keys import parse_key

    tokens = parse_key(key)
    if tokens is None:
        raise SceneError(source, "--param", f"malformed key path {key!r} (e.g. lights[0].attenuation, "
                                            "objects[1].material.shininess)")
    return tokens


def resolve(scene: Scene, key: str, source: str = "--param") -> Param:
    """The :class:`Param` of ``key`` in ``scene``; an unknown or unfittable key is a SceneError saying why."""
    t = _tokens(key, source)
    fail = lambda msg: SceneError(source, key, msg)  # noqa: E731
    if t[0] == "ambient" and t[1:] in ((), ("color",)):
        return Param(key, "ambient", 0, "color", None, tuple(map(float, scene.ambient)), (0.0,) * 3,
                     (COLOUR_LIMIT,) * 3)
    if t[0] == "lights" and len(t) >= 3 and isinstance(t[1], int):
        if t[1] >= len(scene.lights):
            raise fail(f"index {t[1]} out of range: the scene has {len(scene.lights)} lights")
        return _light_param(scene.lights[t[1]], key, t[1], t[2:], fail)
    if t[0] == "objects" and len(t) >= 3 and isinstance(t[1], int):
        if t[1] >= len(scene.objects):
            raise fail(f"index {t[1]} out of range: the scene has {len(scene.objects)} objects")
        return _material_param(scene.objects[t[1]], key, t[1], t[2:], fail)
    if t[0] in ("camera", "objects", "render"):
        raise fail("not fittable: it moves the geometry or changes how the image is made; a fit holds the "
                   "visibility buffer fixed (fittable: lights' colour, attenuation and cone, ambient.color, "
                   "materials' colours and shininess)")
    raise fail("unknown key (fittable: lights[i].color|specular|attenuation|inner|outer|exponent, ambient.color, "
               "objects[i].material.ambient|diffuse|specular|shininess)")


def _light_param(light, key: str, i: int, rest: tuple, fail) -> Param:
    name = rest[0]
    if name in LIGHT_GEOMETRY:
        raise fail(f"not fittable: the light's {name} moves the light (its shadows and the renderer's precision "
                   "choices are made for the light where it is); fit its colour, attenuation or cone")
    if name in ("color", "specular") and len(rest) == 1:
        value = light.color if name == "color" else specular_color(light)
        return Param(key, "light", i, name, None, tuple(map(float, value)), (0.0,) * 3, (COLOUR_LIMIT,) * 3)
    if name == "attenuation" and hasattr(light, "attenuation"):
        return _attenuation_param(light.attenuation, key, i, rest[1:], fail)
    if name in ("inner", "outer") and light.type == "spot" and len(rest) == 1:
        return Param(key, "light", i, name, None, (float(getattr(light, name)),), (0.0,), (90.0,))
    if name == "exponent" and light.type == "spot" and len(rest) == 1:
        return Param(key, "light", i, name, None, (float(light.exponent),), (0.0,), (math.inf,))
    raise fail(f"not a fittable value of a {light.type} light (fittable: color, specular"
               f"{', attenuation' if hasattr(light, 'attenuation') else ''}"
               f"{', inner, outer, exponent' if light.type == 'spot' else ''})")


def _attenuation_param(att, key: str, i: int, rest: tuple, fail) -> Param:
    if isinstance(att, AttenuationModel):
        spec = MODEL_PARAMS[att.model]
        if not rest:
            raise fail(f"the attenuation is the {att.model!r} model: fit one of its parameters "
                       f"({', '.join(f'{key}.{p}' for p in spec)})")
        if len(rest) != 1 or rest[0] not in spec:
            raise fail(f"the {att.model!r} model has no parameter {rest[0]!r} ({', '.join(spec)})")
        if (att.model, rest[0]) in STEPPED:
            raise fail(f"not fittable: {att.model}'s {rest[0]} is a hard cut-off (the image is a step function "
                       "of it, with no gradient)")
        default, minimum, _exclusive = spec[rest[0]]
        value = float(dict(att.params).get(rest[0], default))
        if not math.isfinite(value):
            raise fail(f"the {rest[0]} is infinite (no window): give it a finite starting value in the scene")
        return Param(key, "light", i, "attenuation", rest[0], (value,), (float(minimum),), (math.inf,))
    coeffs = tuple(map(float, att))
    if not rest:
        return Param(key, "light", i, "attenuation", None, coeffs, (0.0,) * 3, (math.inf,) * 3)
    if len(rest) == 1 and isinstance(rest[0], int) and rest[0] < 3:
        return Param(key, "light", i, "attenuation", rest[0], (coeffs[rest[0]],), (0.0,), (math.inf,))
    raise fail("the attenuation is [a0, a1, a2]: fit it whole or one coefficient (attenuation[0..2])")


def _material_param(obj, key: str, i: int, rest: tuple, fail) -> Param:
    if rest[0] != "material" or len(rest) != 2:
        raise fail("not fittable: it moves or changes the object's geometry; a fit holds the visibility buffer "
                   "fixed (fittable: material.ambient, diffuse, specular, shininess)")
    m, name = obj.material, rest[1]
    if name in MATERIAL_COLOURS:
        if name == "diffuse" and m.texture is not None:
            raise fail("not fittable: the object's diffuse colour comes from its texture")
        return Param(key, "material", i, name, None, tuple(map(float, getattr(m, name))), (0.0,) * 3,
                     (COLOUR_LIMIT,) * 3)
    if name == "shininess":
        return Param(key, "material", i, name, None, (float(m.shininess),), (0.0,), (MAX_SHININESS,))
    raise fail(f"not a fittable material value (fittable: ambient, diffuse, specular, shininess), got {name!r}")


def resolve_all(scene: Scene, keys, source: str = "--param") -> tuple[Param, ...]:
    """Every key's :class:`Param`; a key given twice, or overlapping another (``attenuation`` and
    ``attenuation[1]``), is refused."""
    params = tuple(resolve(scene, k, source) for k in keys)
    if not params:
        raise SceneError(source, "--param", "no parameter to fit: name one or more with --param KEY")
    seen: dict = {}
    for p in params:
        slot = (p.kind, p.index, p.field)
        for other in seen.get(slot, []):
            if other.part is None or p.part is None or other.part == p.part:
                raise SceneError(source, p.key, f"fitted twice (it overlaps {other.key})")
        seen.setdefault(slot, []).append(p)
    return params


def spot_pairs(params: tuple[Param, ...]) -> list[tuple[int, int]]:
    """``(inner, outer)`` positions in ``params`` of the spots whose both angles are fitted (kept ``inner <=
    outer`` by the optimizer's parametrization)."""
    out = []
    for a, p in enumerate(params):
        if p.kind == "light" and p.field == "inner":
            for b, q in enumerate(params):
                if q.kind == "light" and q.field == "outer" and q.index == p.index:
                    out.append((a, b))
    return out


def with_values(scene: Scene, params: tuple[Param, ...], values: list) -> Scene:
    """``scene`` with each parameter set to its value (a float or a tuple of 3; host numbers or, in
    :mod:`adsref.fitting.shading`, drjit arrays), lights in the scene's own frame."""
    lights, objects, ambient = list(scene.lights), list(scene.objects), scene.ambient
    for p, v in zip(params, values):
        if p.kind == "ambient":
            ambient = tuple(v)
        elif p.kind == "light":
            lights[p.index] = light_with(lights[p.index], p, v)
        else:
            obj = objects[p.index]
            objects[p.index] = dataclasses.replace(obj, material=dataclasses.replace(
                obj.material, **{p.field: tuple(v) if p.size == 3 else v}))
    return dataclasses.replace(scene, lights=tuple(lights), objects=tuple(objects), ambient=ambient)


def light_with(light, p: Param, v):
    """One light with parameter ``p`` set to ``v``."""
    if p.field != "attenuation":
        return dataclasses.replace(light, **{p.field: tuple(v) if p.size == 3 else v})
    att = light.attenuation
    if isinstance(att, AttenuationModel):
        params = dict(att.params)
        params[p.part] = v
        return dataclasses.replace(light, attenuation=AttenuationModel(att.model, tuple(sorted(params.items()))))
    if p.part is None:
        return dataclasses.replace(light, attenuation=tuple(v))
    coeffs = list(att)
    coeffs[p.part] = v
    return dataclasses.replace(light, attenuation=tuple(coeffs))


def bounds(params: tuple[Param, ...]) -> tuple[np.ndarray, np.ndarray]:
    """``(lower, upper)``: the bounds of every number of the flat vector, float64."""
    return (np.array([b for p in params for b in p.lower], dtype=np.float64),
            np.array([b for p in params for b in p.upper], dtype=np.float64))


def split(params: tuple[Param, ...], x: np.ndarray) -> list:
    """The flat vector ``x`` as each parameter's value (a float, or a tuple of 3)."""
    out, at = [], 0
    for p in params:
        chunk = x[at:at + p.size]
        out.append(float(chunk[0]) if p.size == 1 else tuple(float(c) for c in chunk))
        at += p.size
    return out
