"""Scene files (TOML): parsing and validation at the boundary.

Every problem is reported as one :class:`~adsref.errors.SceneError` naming the
file, the key path (``lights[1].inner``), what was expected and what was found.
Nothing past this module re-checks the scene.
"""

from __future__ import annotations

import dataclasses
import difflib
import errno
import math
import os
import stat
import tomllib
import weakref
from dataclasses import fields
from pathlib import Path
from typing import Any

from adsref.scene import model as S
from adsref.scene.attenuation import MODEL_PARAMS as ATT_MODELS
from adsref.scene.attenuation import OGRE_TABLE, AttenuationModel
from adsref.errors import SceneError
from adsref.scene.limits import BUILTIN_PARAMS, MESH_SUFFIXES
from adsref.scene.gltf import GLTF_SUFFIXES, LIGHT_READINGS


MAX_COLOR = 1e30       # the supported range of intensities: 1e-30 to 1e30 (float32's range, with headroom)
MAX_SHININESS = 1e6
MAX_COORD = 1e18       # positions and vectors: float32 shading squares distances (1e19^2 overflows float32)
MAX_DECAY = 75.0       # Godot's max(d, 1e-4)^-decay stays below float64's 1.8e308 up to decay 77
MAX_SHADOW_SAMPLES = 4096   # a rectangle light's shadow rays per shaded point

# the scenes this module built (by identity, while they live): checked here, so adsref.scene.validate.validate
# passes them without writing them back and checking them again (about 1 ms of a render's first call)
BUILT: "weakref.WeakValueDictionary[int, S.Scene]" = weakref.WeakValueDictionary()


def load_scene(path: str | Path, lights: str = "gltf") -> S.Scene:
    """Read and validate a TOML scene file, or a glTF 2.0 file (``.gltf``/``.glb``) whose
    KHR_lights_punctual lights follow ``lights``' formulas (:data:`adsref.scene.gltf.LIGHT_READINGS`).  A bare
    name that is not a file is a bundled scene (``load_scene("showcase")``, :mod:`adsref.scene.bundled`)."""
    from adsref.scene.bundled import resolve_scene

    path = resolve_scene(path)
    problem = path_problem(path)
    if problem:
        raise SceneError(str(path), "", f"scene {problem}")
    if path.suffix.lower() in GLTF_SUFFIXES:
        return scene_from_dict({"gltf": path.name}, base_dir=path.parent, source=str(path), lights=lights)
    try:
        with path.open("rb") as fh:
            data = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(str(path), "", f"invalid TOML: {exc}") from None
    except UnicodeDecodeError:
        raise SceneError(str(path), "", "invalid TOML: the file is not UTF-8 text") from None
    return scene_from_dict(data, base_dir=path.parent, source=str(path), lights=lights)


def scene_from_dict(data: dict, base_dir: str | Path | None = None, source: str = "<dict>",
                    lights: str = "gltf") -> S.Scene:
    """Validate a scene given as a dict (the parsed TOML) and build the dataclasses; ``lights`` applies to the
    lights of a wrapped glTF file (top-level ``gltf``)."""
    v = _Validator(source, Path(base_dir) if base_dir is not None else Path.cwd())
    v.gltf_lights = lights
    scene = v.scene(data)
    BUILT[id(scene)] = scene
    return scene


def path_problem(path: Path) -> str | None:
    """Why ``path`` cannot be read as a file ("file not found", "is a directory", a FIFO, a symbolic-link loop), or
    None.  FIFOs and devices are refused: reading one blocks or never ends."""
    try:
        st = path.stat()
    except FileNotFoundError:
        return f"file not found: {path}"
    except OSError as exc:
        if exc.errno == errno.ELOOP:
            return f"path is a symbolic-link loop: {path}"
        return f"path cannot be read ({exc.strerror}): {path}"
    if stat.S_ISDIR(st.st_mode):
        return f"path is a directory, not a file: {path}"
    if stat.S_ISFIFO(st.st_mode):
        return f"path is a FIFO (named pipe), not a file: {path}"
    if not stat.S_ISREG(st.st_mode):
        return f"path is not a regular file (a device or socket): {path}"
    if not os.access(path, os.R_OK):
        return f"file is not readable (permission denied): {path}"
    return None


def describe_value(value: Any) -> str:
    """A found value as the one-line errors name it: ``boolean true``, ``string "x"``, ``a table``, ..."""
    if isinstance(value, bool):
        return f"boolean {str(value).lower()}"
    if isinstance(value, str):
        return f'string "{value}"'
    if isinstance(value, dict):
        return "a table"
    if isinstance(value, list):
        return f"an array of {len(value)}"
    return repr(value)


_describe = describe_value


class _Validator:
    def __init__(self, source: str, base_dir: Path):
        self.source = source
        self.base_dir = base_dir
        self.gltf_lights = "gltf"

    def fail(self, path: str, message: str):
        raise SceneError(self.source, path, message)

    # -- primitives -----------------------------------------------------------------
    def table(self, value, path: str, allowed: set[str]) -> dict:
        if not isinstance(value, dict):
            self.fail(path, f"expected a table, got {_describe(value)}")
        for key in value:
            if key not in allowed:
                hint = difflib.get_close_matches(key, sorted(allowed), n=1)
                extra = f" (did you mean '{hint[0]}'?)" if hint else ""
                self.fail(f"{path}.{key}" if path else key,
                          f"unknown key{extra}; expected one of: {', '.join(sorted(allowed))}")
        return value

    def number(self, value, path: str, *, minimum=None, exclusive=False, maximum=None, integer=False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            kind = "an integer" if integer else "a number"
            self.fail(path, f"expected {kind}, got {_describe(value)}")
        if integer and not isinstance(value, int):
            self.fail(path, f"expected an integer, got {value!r}")
        try:
            finite = math.isfinite(value)
        except OverflowError:  # a Python int beyond float range (dict API)
            finite = False
        if not finite:
            self.fail(path, f"expected a finite number, got {value!r}")
        if minimum is not None and (value <= minimum if exclusive else value < minimum):
            self.fail(path, f"must be {'>' if exclusive else '>='} {minimum}, got {value!r}")
        if maximum is not None and value > maximum:
            self.fail(path, f"must be <= {maximum}, got {value!r}")
        return int(value) if integer else float(value)

    def vec3(self, value, path: str, *, nonnegative=False, nonzero=False) -> S.Vec3:
        if not isinstance(value, list) or len(value) != 3:
            self.fail(path, f"expected an array of 3 numbers, got {_describe(value)}")
        out = tuple(self.number(x, f"{path}[{i}]") for i, x in enumerate(value))
        if not nonnegative and max(map(abs, out)) > MAX_COORD:
            self.fail(path, f"components must lie in [-{MAX_COORD:g}, {MAX_COORD:g}] (float32 shading squares "
                            f"distances), got {list(value)}")
        if nonnegative and min(out) < 0:
            self.fail(path, f"colour components must be >= 0, got {list(value)}")
        if nonnegative and max(out) > MAX_COLOR:
            self.fail(path, f"colour components must be <= {MAX_COLOR:g} (the supported range 1e-30 to 1e30), got {list(value)}")
        if nonzero and math.hypot(*out) == 0.0:
            self.fail(path, f"expected a non-zero vector, got {list(value)}")
        return out

    def color(self, value, path: str) -> S.Vec3:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value] * 3
        return self.vec3(value, path, nonnegative=True)

    def choice(self, value, path: str, options) -> str:
        if not isinstance(value, str) or value not in options:
            self.fail(path, f"expected one of {', '.join(map(repr, options))}, got {_describe(value)}")
        return value

    def boolean(self, value, path: str) -> bool:
        if not isinstance(value, bool):
            self.fail(path, f"expected true or false, got {_describe(value)}")
        return value

    def string(self, value, path: str) -> str:
        if not isinstance(value, str):
            self.fail(path, f"expected a string, got {_describe(value)}")
        return value

    def file(self, value, path: str, suffixes) -> str:
        name = self.string(value, path)
        full = (self.base_dir / name)
        if full.suffix.lower() not in suffixes:
            self.fail(path, f"expected a file ending in {', '.join(sorted(suffixes))}, got \"{name}\"")
        problem = path_problem(full)
        if problem:
            self.fail(path, problem)
        return str(full.resolve())

    # -- sections -------------------------------------------------------------------
    def scene(self, data) -> S.Scene:
        top = self.table(data, "", {"render", "camera", "ambient", "objects", "lights", "gltf"})
        if "gltf" in top:
            return self.gltf_scene(top)
        render = self.render(top.get("render", {}))
        camera = self.camera(top.get("camera", {}))
        ambient = self.table(top.get("ambient", {}), "ambient", {"color"})
        amb = self.color(ambient.get("color", [0, 0, 0]), "ambient.color")
        objects = top.get("objects", [])
        if not isinstance(objects, list):
            self.fail("objects", f"expected an array of tables ([[objects]]), got {_describe(objects)}")
        lights = top.get("lights", [])
        if not isinstance(lights, list):
            self.fail("lights", f"expected an array of tables ([[lights]]), got {_describe(lights)}")
        return S.Scene(
            render=render,
            camera=camera,
            ambient=amb,
            objects=tuple(self.obj(o, f"objects[{i}]") for i, o in enumerate(objects)),
            lights=tuple(self.light(l, f"lights[{i}]") for i, l in enumerate(lights)),
            base_dir=self.base_dir,
            source=self.source,
        )

    def gltf_scene(self, top: dict) -> S.Scene:
        """A glTF file (``gltf = "file.glb"``) under the TOML's ``[render]``, ``[camera]``, ``[ambient]`` (key by key),
        with any ``[[objects]]`` and ``[[lights]]`` of the TOML added (:mod:`adsref.scene.gltf`)."""
        from adsref.scene.gltf import read_gltf

        if self.gltf_lights not in LIGHT_READINGS:
            self.fail("--lights", f"expected one of {', '.join(LIGHT_READINGS)}, got {self.gltf_lights!r}")
        g = read_gltf(self.file(top["gltf"], "gltf", GLTF_SUFFIXES), lights=self.gltf_lights)
        merged = {}
        for k in ("render", "camera", "ambient"):
            if not isinstance(top.get(k, {}), dict):
                self.fail(k, f"expected a table, got {_describe(top[k])}")
            merged[k] = {**getattr(g, k), **top.get(k, {})}
        own = self.scene({k: v for k, v in top.items() if k != "gltf"} | merged)
        objects = tuple(S.SceneObject(mesh=o["mesh"], name=o["name"], normals="mesh",
                                      material=self.material(o["material"], f"{o['keypath']}.material"))
                        for o in g.objects)
        lights = tuple(self.light(t, key) for key, t in g.lights)
        return dataclasses.replace(own, objects=objects + own.objects, lights=lights + own.lights)

    def render(self, t) -> S.RenderSettings:
        t = self.table(t, "render", {f.name for f in fields(S.RenderSettings)})
        d = S.RenderSettings()
        kw = {}
        for key in ("width", "height"):
            if key in t:
                kw[key] = self.number(t[key], f"render.{key}", minimum=1, integer=True, maximum=65536)
        if t.get("max_memory") is not None:
            from adsref.scene.limits import parse_bytes

            try:
                kw["max_memory"] = parse_bytes(t["max_memory"])
            except ValueError as exc:
                self.fail("render.max_memory", str(exc))
        if "ssaa" in t:
            kw["ssaa"] = self.number(t["ssaa"], "render.ssaa", minimum=1, maximum=64, integer=True)
        for key, opts in (("shading", S.SHADING_MODES), ("specular_model", S.SPECULAR_MODELS),
                          ("cull", S.CULL_MODES), ("interpolation", S.INTERPOLATIONS),
                          ("geometry_precision", ("auto", "float64", "float32")), ("shadows", S.SHADOW_MODES)):
            if key in t:
                kw[key] = self.choice(t[key], f"render.{key}", opts)
        if "background" in t:
            kw["background"] = self.color(t["background"], "render.background")
        if "shadow_map" in t:
            kw["shadow_map"] = self.shadow_map(t["shadow_map"], "render.shadow_map")
        return S.RenderSettings(**{**d.__dict__, **kw})

    def shadow_map(self, t, path: str) -> S.ShadowMapSettings:
        t = self.table(t, path, {f.name for f in fields(S.ShadowMapSettings)})
        kw = {}
        if "size" in t:
            kw["size"] = self.number(t["size"], f"{path}.size", minimum=16, maximum=16384, integer=True)
        for key in ("bias", "slope_bias", "normal_offset"):
            if key in t:
                kw[key] = self.number(t[key], f"{path}.{key}", minimum=0, maximum=1e6)
        if "pcf" in t:
            pcf = self.number(t["pcf"], f"{path}.pcf", integer=True)
            if pcf not in S.PCF_KERNELS:
                self.fail(f"{path}.pcf", f"expected one of 1, 3, 5 (the k x k kernel), got {pcf}")
            kw["pcf"] = pcf
        return S.ShadowMapSettings(**kw)

    def camera(self, t) -> S.Camera:
        t = self.table(t, "camera", {f.name for f in fields(S.Camera)})
        kw = {}
        for key in ("position", "target", "up"):
            if key in t:
                kw[key] = self.vec3(t[key], f"camera.{key}", nonzero=(key == "up"))
        if "type" in t:
            kw["type"] = self.choice(t["type"], "camera.type", S.CAMERA_TYPES)
        if "fov" in t:
            kw["fov"] = self.number(t["fov"], "camera.fov", minimum=0, exclusive=True)
            if kw["fov"] >= 180:
                self.fail("camera.fov", f"must be < 180 degrees, got {t['fov']!r}")
        if "height" in t:
            kw["height"] = self.number(t["height"], "camera.height", minimum=0, exclusive=True)
        cam = S.Camera(**kw)
        is_persp = cam.type == "perspective"
        if "near" in t:
            kw["near"] = self.number(t["near"], "camera.near", minimum=0, exclusive=is_persp)
        if "far" in t:
            kw["far"] = self.number(t["far"], "camera.far", minimum=0, exclusive=True)
        if "near" in kw and "far" in kw and kw["far"] <= kw["near"]:
            self.fail("camera.far", f"must be > near ({t['near']}), got {t['far']!r}")
        cam = S.Camera(**kw)
        fwd = [b - a for a, b in zip(cam.position, cam.target)]
        if math.hypot(*fwd) == 0.0:
            self.fail("camera.target", "must differ from camera.position")
        cross = (fwd[1] * cam.up[2] - fwd[2] * cam.up[1], fwd[2] * cam.up[0] - fwd[0] * cam.up[2],
                 fwd[0] * cam.up[1] - fwd[1] * cam.up[0])
        if math.hypot(*cross) <= 1e-12 * math.hypot(*fwd) * math.hypot(*cam.up):
            self.fail("camera.up", f"must not be parallel to the view direction, got {list(cam.up)}")
        return cam

    def material(self, t, path: str) -> S.Material:
        t = self.table(t, path, {f.name for f in fields(S.Material)})
        kw = {}
        for key in ("ambient", "diffuse", "specular"):
            if key in t:
                kw[key] = self.color(t[key], f"{path}.{key}")
        if "shininess" in t:
            kw["shininess"] = self.number(t["shininess"], f"{path}.shininess", minimum=0, maximum=MAX_SHININESS)
        if "texture" in t:
            if t["texture"] == "mesh":
                kw["texture"] = "mesh"
            else:
                kw["texture"] = self.file(t["texture"], f"{path}.texture", {".png", ".jpg", ".jpeg", ".exr"})
        if "vertex_colors" in t:
            vc = t["vertex_colors"]
            if isinstance(vc, str):
                vc = [vc]
            if not isinstance(vc, list):
                self.fail(f"{path}.vertex_colors", f"expected an array of names, got {_describe(vc)}")
            kw["vertex_colors"] = tuple(self.choice(x, f"{path}.vertex_colors[{i}]", S.VERTEX_COLOR_TARGETS)
                                        for i, x in enumerate(vc))
        if "color_space" in t:
            kw["color_space"] = self.choice(t["color_space"], f"{path}.color_space", ("srgb", "linear"))
        return S.Material(**kw)

    def attenuation_model(self, t: dict, path: str) -> AttenuationModel:
        """``{model = "ue4", radius = 10}``: a model of :data:`adsref.scene.attenuation.MODEL_PARAMS` and its parameters."""
        if "model" not in t:
            self.fail(f"{path}.model", f"missing; expected one of {', '.join(map(repr, ATT_MODELS))}")
        name = self.choice(t["model"], f"{path}.model", tuple(ATT_MODELS))
        spec = ATT_MODELS[name]
        self.table(t, path, {"model"} | set(spec))
        params = []
        for key, (_, minimum, exclusive) in spec.items():
            if key in t:
                params.append((key, self.number(t[key], f"{path}.{key}", minimum=minimum, exclusive=exclusive)))
        self.finite_factor(name, dict(params), spec, path)
        if name == "ogre" and "range" in t and int(t["range"]) not in OGRE_TABLE:
            self.fail(f"{path}.range", f"expected one of the Ogre table's ranges {sorted(OGRE_TABLE)}, "
                                       f"got {t['range']!r}")
        return AttenuationModel(model=name, params=tuple(sorted(params)))

    def finite_factor(self, name: str, given: dict, spec: dict, path: str) -> None:
        """Refuse engine parameters that make the attenuation factor infinite or overflow, as the polynomial's
        ``[0, 0, 0]`` is refused: a polynomial model with every coefficient 0 is ``1/0`` everywhere; non-zero
        coefficients outside [1e-30, 1e30] overflow ``1/(a0 + a1 r + a2 r^2)``; Godot's ``max(d, 1e-4)^-decay``
        overflows float64 beyond decay 77."""
        coeffs = {"polynomial": ("a0", "a1", "a2"), "opengl": ("constant", "linear", "quadratic"),
                  "d3d9": ("att0", "att1", "att2")}.get(name)
        if coeffs:
            values = [given.get(k, spec[k][0]) for k in coeffs]
            if max(values) == 0:
                self.fail(path, f"coefficients {', '.join(coeffs)} must not all be 0 (the factor 1/0 is infinite)")
            for k, v in zip(coeffs, values):
                if 0 < v < 1e-30 or v > 1e30:
                    self.fail(f"{path}.{k}", f"non-zero coefficients must lie in [1e-30, 1e30], got {v!r}")
        if name == "godot" and given.get("decay", 0.0) > MAX_DECAY:
            self.fail(f"{path}.decay", f"must be <= {MAX_DECAY:g} (max(d, 1e-4)^-decay overflows), "
                                       f"got {given['decay']!r}")

    def obj(self, t, path: str) -> S.SceneObject:
        if not isinstance(t, dict):
            self.fail(path, f"expected a table, got {_describe(t)}")
        base = {"mesh", "translate", "rotate", "scale", "material", "normals", "name"}
        if "mesh" not in t:
            self.fail(f"{path}.mesh", f"missing; expected a built-in mesh ({', '.join(BUILTIN_PARAMS)}) "
                                      f"or a mesh file ({', '.join(sorted(MESH_SUFFIXES))})")
        mesh = self.string(t["mesh"], f"{path}.mesh")
        builtin = mesh in BUILTIN_PARAMS
        if builtin:
            self.table(t, path, base | set(BUILTIN_PARAMS[mesh]))
            params = {}
            for key, (kind, minimum, maximum) in BUILTIN_PARAMS[mesh].items():
                if key in t:
                    if kind == "int":
                        params[key] = self.number(t[key], f"{path}.{key}", minimum=minimum, integer=True,
                                                  maximum=maximum)
                    else:
                        params[key] = self.number(t[key], f"{path}.{key}", minimum=minimum, exclusive=True,
                                                  maximum=maximum)
        else:
            if not Path(mesh).suffix:
                self.fail(f"{path}.mesh", f"expected a built-in mesh ({', '.join(BUILTIN_PARAMS)}) "
                                          f"or a mesh file ({', '.join(sorted(MESH_SUFFIXES))}), got \"{mesh}\"")
            mesh = self.file(mesh, f"{path}.mesh", MESH_SUFFIXES)
            self.table(t, path, base)
            params = {}
        kw = {"mesh": mesh, "params": params}
        for key in ("translate", "rotate"):
            if key in t:
                kw[key] = self.vec3(t[key], f"{path}.{key}")
        if "scale" in t:
            s = t["scale"]
            if isinstance(s, (int, float)) and not isinstance(s, bool):
                s = [s, s, s]
            sc = self.vec3(s, f"{path}.scale")
            if any(c == 0 for c in sc):
                self.fail(f"{path}.scale", f"components must be non-zero, got {t['scale']!r}")
            kw["scale"] = sc
        if "material" in t:
            kw["material"] = self.material(t["material"], f"{path}.material")
        if "normals" in t:
            kw["normals"] = self.choice(t["normals"], f"{path}.normals", S.NORMAL_MODES)
        if "name" in t:
            kw["name"] = self.string(t["name"], f"{path}.name")
        return S.SceneObject(**kw)

    def light(self, t, path: str) -> S.Light:
        if not isinstance(t, dict):
            self.fail(path, f"expected a table, got {_describe(t)}")
        kinds = {"directional": S.DirectionalLight, "point": S.PointLight, "spot": S.SpotLight, "area": S.AreaLight,
                 "rectangle": S.RectangleLight}
        if "type" not in t:
            self.fail(f"{path}.type", f"missing; expected one of {', '.join(map(repr, kinds))}")
        kind = self.choice(t["type"], f"{path}.type", tuple(kinds))
        cls = kinds[kind]
        self.table(t, path, {f.name for f in fields(cls)})
        for key in _REQUIRED[kind]:
            if key not in t:
                self.fail(f"{path}.{key}", f"missing; a {kind} light needs {', '.join(_REQUIRED[kind])}")
        kw = {}
        for key in ("color", "specular"):
            if key in t:
                kw[key] = self.color(t[key], f"{path}.{key}")
        if "shadows" in t:
            kw["shadows"] = self.boolean(t["shadows"], f"{path}.shadows")
        if "shadow_samples" in t:
            kw["shadow_samples"] = self.number(t["shadow_samples"], f"{path}.shadow_samples", minimum=1,
                                               maximum=MAX_SHADOW_SAMPLES, integer=True)
        for key in ("position", "center"):
            if key in t:
                kw[key] = self.vec3(t[key], f"{path}.{key}")
        for key in ("direction", "edge1", "edge2"):
            if key in t:
                kw[key] = self.vec3(t[key], f"{path}.{key}", nonzero=True)
        if "attenuation" in t and isinstance(t["attenuation"], dict):
            kw["attenuation"] = self.attenuation_model(t["attenuation"], f"{path}.attenuation")
        elif "attenuation" in t:
            att = self.vec3(t["attenuation"], f"{path}.attenuation")
            if min(att) < 0:
                self.fail(f"{path}.attenuation", f"coefficients must be >= 0, got {t['attenuation']!r}")
            if max(att) == 0:
                self.fail(f"{path}.attenuation", "coefficients must not all be 0")
            if any(0 < a < 1e-30 or a > 1e30 for a in att):
                self.fail(f"{path}.attenuation", f"non-zero coefficients must lie in [1e-30, 1e30], got {t['attenuation']!r}")
            kw["attenuation"] = att
        if kind == "spot":
            for key in ("inner", "outer"):
                if key in t:
                    kw[key] = self.number(t[key], f"{path}.{key}", minimum=0, maximum=90)
            if "falloff" in t:
                kw["falloff"] = self.choice(t["falloff"], f"{path}.falloff", S.SPOT_FALLOFFS)
            if "exponent" in t:
                kw["exponent"] = self.number(t["exponent"], f"{path}.exponent", minimum=0)
            light = cls(**kw)
            if light.outer < light.inner:
                self.fail(f"{path}.outer", f"must be >= inner ({_fmt(light.inner)}), got {_fmt(light.outer)}")
            return light
        light = cls(**kw)
        if kind in ("area", "rectangle"):
            e1, e2 = light.edge1, light.edge2
            cr = (e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2], e1[0] * e2[1] - e1[1] * e2[0])
            if math.hypot(*cr) <= 1e-12 * math.hypot(*e1) * math.hypot(*e2):
                self.fail(f"{path}.edge2", "must not be parallel to edge1 (the rectangle has no area)")
        return light


_REQUIRED = {
    "directional": ("direction",),
    "point": ("position",),
    "spot": ("position", "direction"),
    "area": ("direction", "center", "edge1", "edge2"),
    "rectangle": ("center", "edge1", "edge2"),
}


def _fmt(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else repr(x)
