"""Filament's web build (npm ``filament``, WebAssembly + WebGL2) in headless Chromium: ``web/filament.html``.

gltfio imports the scene (``engine.createAssetLoader()``, ``createAsset``, ``loadResources``), so Filament's own
mapping of KHR_lights_punctual is what renders (google/filament libs/gltfio/src/AssetLoader.cpp ``createLight``:
``intensityCandela``, the falloff radius ``range`` or gltfio's default without one, ``setSpotLightCone`` with the
glTF half-angles, which filament/src/components/LightManager.cpp turns into ``scale = 1 / max(1/1024, cos_inner -
cos_outer)`` with ``fast::cos``), shaded by ``shaders/src/surface_light_punctual.fs`` (``1 / max(d^2, 1e-4)`` times
the squared window ``saturate(1 - d^4 / r^4)^2``).  Diffuse only: every material is given
``KHR_materials_specular`` factor 0, metallic 0 and roughness 1 in the file gltfio reads, so Filament's
``Fd_Lambert = 1 / pi`` is all that shades; ``specular`` keeps the file's materials.  The file's camera, exposure 1
(``Camera.setExposureDirect``), post-processing off (no tone mapping, no output transform), an indirect light of
intensity 0, no shadows.

Read back in float: the JS bindings have no ``Renderer.readPixels``, so the view renders into an RGBA32F
``RenderTarget`` that the page reads with WebGL2's ``readPixels(RGBA, FLOAT)`` on Filament's own context (the page's
docstring, ``web/filament.js``, has the details)."""

from __future__ import annotations

from adsref.engines import browser

NAME = "filament"
PACKAGE = "filament"
PAGE = "filament.html"
ENGINE = browser.WebEngine(PAGE, (PACKAGE,))
availability, version, render = ENGINE.availability, ENGINE.version, ENGINE.render
