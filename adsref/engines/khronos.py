"""Khronos' glTF Sample Viewer (npm ``@khronosgroup/gltf-viewer``, the glTF-Sample-Renderer that the
KHR_lights_punctual authors maintain) in headless Chromium: ``web/khronos.html``.

The viewer's ResourceLoader imports the scene and its shaders light it (KhronosGroup/glTF-Sample-Renderer
``source/Renderer/shaders/punctual.glsl``: ``max(min(1 - (d / range)^4, 1), 0) / d^2``, ``1 / d^2`` without a
range; the spot ramp ``((cd - cos_outer) / (cos_inner - cos_outer))^2`` with no 0.001 guard on the difference;
``brdf.glsl`` ``BRDF_lambertian = baseColor / pi``): the extension's own formulas, so adsref's reading for this
engine is ``gltf``.  Diffuse only: every material is given ``KHR_materials_specular`` factor 0, metallic 0 and
roughness 1 in the file the viewer reads (its ``getSpecularInfo`` then zeroes the dielectric Fresnel);
``specular`` keeps the file's materials.  The file's camera, no IBL, no environment, tone mapping NONE, exposure 1,
no debug output.

Linear float output: the viewer's final pass always applies ``pow(color, 1 / 2.2)``; the page selects the viewer's
own ``LINEAR_OUTPUT`` shader variant (the one it uses for its transmission pass) and draws into an RGBA32F
framebuffer in place of the canvas, read back with ``readPixels(RGBA, FLOAT)`` (``web/khronos.js`` has the
details)."""

from __future__ import annotations

from adsref.engines import browser

NAME = "khronos"
PACKAGE = "@khronosgroup/gltf-viewer"
PAGE = "khronos.html"
ENGINE = browser.WebEngine(PAGE, (PACKAGE,))
availability, version, render = ENGINE.availability, ENGINE.version, ENGINE.render
