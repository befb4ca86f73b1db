"""Babylon.js (npm ``@babylonjs/core`` and ``@babylonjs/loaders``) in headless Chromium: ``web/babylon.html``.

Babylon's glTF 2.0 loader imports the scene (``loaders/src/glTF/2.0/Extensions/KHR_lights_punctual.ts``:
``falloffType = FALLOFF_GLTF``, ``angle = 2 outer``, ``innerAngle = 2 inner``, ``range`` or ``Number.MAX_VALUE``),
so Babylon's own reading of the extension renders: ``1 / d^2`` times the squared window
``saturate(1 - (d^2 / range^2)^2)^2`` (``pbrDirectLightingFalloffFunctions.fx``).  Diffuse only: the PBR
materials with ``F0 = 0`` and ``brdf.baseDiffuseModel = MATERIAL_DIFFUSE_MODEL_LAMBERT``, whose direct term is
``albedo / PI x attenuation x NdotL x light`` (``pbrDirectLightingFunctions.fx``, ``computeDiffuseLighting``;
Babylon's default is Burley's diffuse).  Linear output needs image processing deferred to a post process that
is never attached (``applyByPostProcess``; with ``isEnabled = false`` alone the PBR shader still gamma-encodes
and saturates), ``skipFinalColorClamp``; one frame into a float ``RenderTargetTexture`` read back with
``readPixels``."""

from __future__ import annotations

from adsref.engines import browser

NAME = "babylon"
PACKAGES = ("@babylonjs/core", "@babylonjs/loaders")
PAGE = "babylon.html"
ENGINE = browser.WebEngine(PAGE, PACKAGES)
availability, version, render = ENGINE.availability, ENGINE.version, ENGINE.render
