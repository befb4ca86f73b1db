"""The fit study's choices: which scenes, which parameters each one's fit moves, and what the ADS model cannot
express in it (the floor's causes, from the scene's content)."""

from __future__ import annotations

from adsref.scene.model import Scene

QUICK_WIDTH = 48     # pixels: the quick run's image width (the scene's aspect kept)
SPP = {True: 16, False: 64}
QUICK_EVALUATIONS = 30   # the quick run's cap on a fit's evaluations of the image


def scene_names() -> list[str]:
    """The bundled TOML scenes, in ``adsref scenes``'s order."""
    from adsref.scene.bundled import scenes

    return [b.name for b in scenes() if b.kind == "toml"]


def parameters(scene: Scene) -> list[str]:
    """The keys a classic fit of ``scene`` moves: each light's ``color``; a spot's ``outer`` and ``inner``;
    ``ambient.color`` where the scene's ambient is not black; ``shininess`` of each material with a specular
    colour.  (Point and spot attenuation is left as the scenes give it, ``[0, 0, 1]``: Mitsuba's own inverse
    square, which the attenuation study fits; an object's diffuse colour is Mitsuba's too, and with one light
    it would trade against the light's colour.)"""
    keys = []
    for i, light in enumerate(scene.lights):
        keys.append(f"lights[{i}].color")
        if light.type == "spot":
            keys += [f"lights[{i}].outer", f"lights[{i}].inner"]
    if any(scene.ambient):
        keys.append("ambient.color")
    for i, obj in enumerate(scene.objects):
        if any(obj.material.specular) and scene.lights:
            keys.append(f"objects[{i}].material.shininess")
    return keys


def left(scene: Scene, shadow_share: float | None) -> str:
    """What the ADS model cannot express in ``scene``: the missing shadows (``shadow_share``, the part of the
    floor exact shadows remove, where they change the render) and the ambient term's occlusion (where the
    scene has an ambient colour and more than a lone sphere).  A scene's area light is no such term: Mitsuba
    renders the same model (adsref's exact rectangle form factor against its ``area`` emitter, the lecture's
    beam against its ``directionalarea``), so what else is left is Mitsuba's sampling noise."""
    out = []
    if shadow_share is not None and shadow_share > 0.05:
        out.append(f"shadows ({shadow_share * 100:.0f} % of the floor; ADS has none)")
    if any(scene.ambient) and not convex(scene):
        out.append("ambient occlusion (the ADS ambient term is unoccluded)" if not scene.lights else
                   "the ambient term's occlusion")
    return "; ".join(out + ["Mitsuba's sampling noise"]) if out else "Mitsuba's sampling noise only"


def convex(scene: Scene) -> bool:
    """One sphere alone: nothing occludes its sky (the ambient term is then exact: the ambient study)."""
    return len(scene.objects) == 1 and scene.objects[0].mesh == "sphere"
