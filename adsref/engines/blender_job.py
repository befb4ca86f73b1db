"""The script Blender runs for ``adsref engine cycles|eevee``: a separate Python process that imports ``bpy``
(the ``bpy`` wheel, Blender as a Python module), so that adsref's own process never loads Blender.  This module
imports ``bpy`` only inside :func:`run`.

``python blender_job.py JOB.json`` reads the job (``glb``, ``exr``, ``result``, ``width``, ``height``, ``spp``,
``specular``, ``engine`` ``cycles``/``eevee``, ``shadows``, ``camera``: adsref's camera for a file without one,
``light_tree``), renders the glTF file with Blender and writes the linear float32 EXR and a JSON result
(``version``, ``seconds``, ``notes``, or ``error``: one line).  What it sets, and why:

- a factory-empty scene (``wm.read_factory_settings(use_empty=True)``) and Blender's own glTF importer
  (``io_scene_gltf2``, lighting mode ``SPEC``), so that the importer's mapping of KHR_lights_punctual is what is
  rendered: ``W = cd 4 pi / 683`` for a point or spot, ``spot_size = 2 outer``, ``spot_blend = 1 - inner/outer``,
  no ``range`` (glTF-Blender-IO ``blender/imp/light.py``);
- the imported camera (the importer sets ``angle_y = yfov`` with a vertical sensor fit), else the job's, at
  ``width`` x ``height``, 100 %, square pixels;
- every point and spot light of radius 0 (``shadow_soft_size``) without soft falloff (``use_soft_falloff``): an
  inverse-square point; suns of angle 0; shadows (``use_shadow``) only where the job asks (adsref's scene has
  them);
- a black world (Background strength 0), film not transparent;
- diffuse only unless ``specular``: each material's Principled BSDF replaced by a Diffuse BSDF (roughness 0, i.e.
  Lambert ``kd / pi``) fed by whatever fed the Principled's Base Color (factor, texture);
- Cycles on the CPU, direct light only (every bounce count 0), ``spp`` samples, no adaptive sampling, no
  denoising, no light threshold, no clamps, seed 0, a 0.01 px box filter (pixel centres, as adsref samples) and
  the light tree off unless ``light_tree`` (on point_lights.glb its importance sampling was 5 times noisier than
  picking lights by power);
- EEVEE ``spp`` samples through a 0.01 px film filter, no ray tracing, AO, fast GI or clamps, the scene's light
  threshold (0.01);
- the view transform ``Standard`` with exposure 0 and gamma 1, and an OPEN_EXR 32-bit RGB file (scene-linear
  Rec.709: Blender writes float files unconverted).
"""

from __future__ import annotations

import json
import math
import sys
import time


def _import(bpy, glb: str) -> None:
    """A factory-empty scene with the glTF file imported by Blender's own importer."""
    import addon_utils

    bpy.ops.wm.read_factory_settings(use_empty=True)
    for addon in ("io_scene_gltf2", "cycles"):
        if not addon_utils.check(addon)[1]:
            addon_utils.enable(addon, default_set=True)
    bpy.ops.import_scene.gltf(filepath=glb, export_import_convert_lighting_mode="SPEC")


def _add_camera(bpy, scene, cam: dict):
    """The camera adsref fits to a file without one (``position``, ``target``, ``up`` in glTF's Y-up frame; a
    vertical ``fov`` or, orthographic, ``height``), in Blender's Z-up frame as the importer converts glTF's:
    ``(x, y, z) -> (x, -z, y)``.  A camera looks down its -Z with +Y up in both."""
    from mathutils import Matrix, Vector

    axes = Matrix(((1.0, 0.0, 0.0), (0.0, 0.0, -1.0), (0.0, 1.0, 0.0)))
    eye, target, up = (axes @ Vector(cam[k]) for k in ("position", "target", "up"))
    forward = (target - eye).normalized()
    right = forward.cross(up).normalized()
    rotation = Matrix((right, right.cross(forward), -forward)).transposed()
    data = bpy.data.cameras.new("adsref camera")
    data.sensor_fit = "VERTICAL"
    data.clip_start = max(cam.get("near") or 0.01, 1e-6)
    if cam.get("type") == "orthographic":
        data.type, data.ortho_scale = "ORTHO", cam["height"]
    else:
        data.angle_y = math.radians(cam["fov"])
    obj = bpy.data.objects.new("adsref camera", data)
    obj.matrix_world = Matrix.Translation(eye) @ rotation.to_4x4()
    scene.collection.objects.link(obj)
    return obj


def _camera(bpy, scene, job: dict) -> str:
    """The imported camera (the first by name), else the job's (adsref's fitted one), at the job's size; the note
    says which and its field of view."""
    cams = sorted((o for o in scene.objects if o.type == "CAMERA"), key=lambda o: o.name)
    if not cams and not job.get("camera"):
        raise RuntimeError("the glTF file has no camera and the job gives none")
    scene.camera = cams[0] if cams else _add_camera(bpy, scene, job["camera"])
    r = scene.render
    r.resolution_x, r.resolution_y, r.resolution_percentage = job["width"], job["height"], 100
    r.pixel_aspect_x = r.pixel_aspect_y = 1.0
    r.film_transparent = False
    cam, which = scene.camera.data, ("imported" if cams else "adsref's fitted camera, the file has none")
    if cam.type == "PERSP":
        return f"camera {scene.camera.name} ({which}): sensor fit {cam.sensor_fit}, vertical fov " \
               f"{math.degrees(cam.angle_y):.4f} deg"
    return f"camera {scene.camera.name} ({which}): {cam.type}, ortho_scale {cam.ortho_scale:.6g}"


def _lights(scene, shadows: bool) -> list[str]:
    """Radius 0, no soft falloff, shadows as the job says; one note line per light (what the importer made)."""
    notes = []
    for o in sorted((o for o in scene.objects if o.type == "LIGHT"), key=lambda o: o.name):
        light = o.data
        if light.type in ("POINT", "SPOT"):
            light.shadow_soft_size = 0.0
            light.use_soft_falloff = False
        if light.type == "SUN":
            light.angle = 0.0
        light.use_shadow = bool(shadows)
        cone = (f", spot_size {math.degrees(light.spot_size):.6g} deg, blend {light.spot_blend:.6g}"
                if light.type == "SPOT" else "")
        notes.append(f"light {o.name}: {light.type} {light.energy:.6g} W, colour "
                     f"{tuple(round(c, 6) for c in light.color)}{cone}")
    return notes


def _world(bpy, scene) -> None:
    """A black world: Background strength 0."""
    world = bpy.data.worlds.new("adsref black")
    world.use_nodes = True
    bg = next(n for n in world.node_tree.nodes if n.type == "BACKGROUND")
    bg.inputs["Color"].default_value = (0.0, 0.0, 0.0, 1.0)
    bg.inputs["Strength"].default_value = 0.0
    world.color = (0.0, 0.0, 0.0)
    scene.world = world


def _diffuse_only(bpy) -> int:
    """Replace every material's Principled BSDF by a Diffuse BSDF (roughness 0: Lambert) with the same base
    colour (its value, or the link into it: texture times factor); returns how many were replaced."""
    count = 0
    for mat in bpy.data.materials:
        if not mat.use_nodes:
            continue
        tree = mat.node_tree
        for node in [n for n in tree.nodes if n.type == "BSDF_PRINCIPLED"]:
            diffuse = tree.nodes.new("ShaderNodeBsdfDiffuse")
            diffuse.inputs["Roughness"].default_value = 0.0
            base = node.inputs["Base Color"]
            diffuse.inputs["Color"].default_value = base.default_value
            for link in base.links:
                tree.links.new(link.from_socket, diffuse.inputs["Color"])
            for link in list(node.outputs["BSDF"].links):
                tree.links.new(diffuse.outputs["BSDF"], link.to_socket)
            tree.nodes.remove(node)
            count += 1
    return count


def _cycles(scene, spp: int, light_tree: bool) -> None:
    """Cycles on the CPU, direct light only, ``spp`` samples, nothing that blurs, clamps or biases."""
    scene.render.engine = "CYCLES"
    c = scene.cycles
    c.device = "CPU"
    c.samples = spp
    c.use_adaptive_sampling = False
    c.use_denoising = False
    c.max_bounces = c.diffuse_bounces = c.glossy_bounces = c.transmission_bounces = 0
    c.volume_bounces = c.transparent_max_bounces = 0
    c.light_sampling_threshold = 0.0
    c.sample_clamp_direct = c.sample_clamp_indirect = 0.0
    c.pixel_filter_type = "BOX"
    c.filter_width = 0.01
    c.seed = 0
    c.use_animated_seed = False
    c.use_light_tree = light_tree


def _eevee(scene, spp: int) -> str:
    """EEVEE (``BLENDER_EEVEE_NEXT`` in 4.2-4.5, ``BLENDER_EEVEE`` before and after): ``spp`` samples, no ray
    tracing, AO, fast GI or clamps; the engine identifier is returned."""
    names = [i.identifier for i in scene.render.bl_rna.properties["engine"].enum_items]
    engine = "BLENDER_EEVEE_NEXT" if "BLENDER_EEVEE_NEXT" in names else "BLENDER_EEVEE"
    scene.render.engine = engine
    scene.render.filter_size = 0.01
    e = scene.eevee
    e.taa_render_samples = spp
    for flag in ("use_raytracing", "use_gtao", "use_fast_gi", "use_bloom", "use_ssr", "use_volumetric_shadows"):
        if hasattr(e, flag):
            setattr(e, flag, False)
    for clamp in ("clamp_surface_direct", "clamp_surface_indirect"):
        if hasattr(e, clamp):
            setattr(e, clamp, 0.0)
    return engine


def _output(scene, exr: str) -> None:
    """Standard view, exposure 0, gamma 1; a 32-bit float RGB OpenEXR file (scene-linear)."""
    v = scene.view_settings
    v.view_transform, v.look, v.exposure, v.gamma = "Standard", "None", 0.0, 1.0
    s = scene.render.image_settings
    s.file_format = "OPEN_EXR"
    s.color_depth = "32"
    s.color_mode = "RGB"
    s.exr_codec = "ZIP"
    scene.render.use_compositing = False
    scene.render.use_sequencer = False
    scene.render.filepath = exr
    scene.render.use_file_extension = False


def run(job: dict) -> dict:
    """Render ``job`` (the module's docstring); the result: version, render seconds, notes."""
    started = time.perf_counter()
    import bpy

    loaded = time.perf_counter()
    _import(bpy, job["glb"])
    scene = bpy.context.scene
    shadows = bool(job.get("shadows", False))
    notes = [_camera(bpy, scene, job)] + _lights(scene, shadows)
    notes.append(f"shadows {'on' if shadows else 'off'} (as adsref renders the scene)")
    _world(bpy, scene)
    if not job.get("specular", False):
        notes.append(f"diffuse only: {_diffuse_only(bpy)} Principled BSDF replaced by Diffuse BSDF (roughness 0)")
    if job["engine"] == "cycles":
        _cycles(scene, job["spp"], job.get("light_tree", False))
        notes.append(f"Cycles CPU, {job['spp']} spp, bounces 0, box filter 0.01 px, light tree "
                     f"{scene.cycles.use_light_tree}")
    else:
        engine = _eevee(scene, job["spp"])
        notes.append(f"{engine}, {job['spp']} samples, light threshold {scene.eevee.light_threshold:g}")
    _output(scene, job["exr"])
    prepared = time.perf_counter()
    bpy.ops.render.render(write_still=True)
    done = time.perf_counter()
    if job["engine"] == "eevee":
        import gpu

        notes.append(f"GPU: {gpu.platform.backend_type_get()} {gpu.platform.renderer_get()}, "
                     f"{gpu.platform.version_get()}")
    notes.append(f"bpy import {loaded - started:.2f} s, glTF import and setup {prepared - loaded:.2f} s, "
                 f"render {done - prepared:.2f} s")
    return {"version": bpy.app.version_string, "seconds": done - prepared, "notes": notes}


def main(argv: list[str]) -> int:
    """``blender_job.py JOB.json``: render it, write ``job["result"]`` (JSON); exit 0, or 3 with the error there."""
    with open(argv[1], encoding="utf-8") as fh:
        job = json.load(fh)
    try:
        result = run(job)
    except Exception as exc:  # the reason travels back to adsref as one line, not a traceback
        result, code = {"error": " ".join(f"{type(exc).__name__}: {exc}".split())}, 3
    else:
        code = 0
    with open(job["result"], "w", encoding="utf-8") as fh:
        json.dump(result, fh)
    return code


if __name__ == "__main__":
    sys.exit(main(sys.argv))
