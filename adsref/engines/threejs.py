"""three.js (npm ``three``) in headless Chromium: ``web/threejs.html``.

GLTFLoader (``examples/jsm/loaders/GLTFLoader.js``) imports the scene, so three.js' own mapping of
KHR_lights_punctual is what renders (``distance = range ?? 0``, ``angle = outer``, ``penumbra = 1 - inner / outer``,
``decay = 2``; attenuation ``1 / max(d^2, 0.01)`` times the window ``saturate(1 - (d / distance)^4)^2``,
``src/renderers/shaders/ShaderChunk/lights_pars_begin.glsl.js``).  Diffuse only: ``MeshLambertMaterial``, whose
direct term is ``BRDF_Lambert = diffuseColor / pi`` times the irradiance
(``lights_lambert_pars_fragment.glsl.js``); ``specular`` keeps the loader's ``MeshStandardMaterial``.  One frame
into an RGBA32F render target (no tone mapping, no output colour space: three.js applies neither to a render
target), no antialiasing, no shadows, no environment."""

from __future__ import annotations

from adsref.engines import browser

NAME = "threejs"
PACKAGE = "three"
PAGE = "threejs.html"
ENGINE = browser.WebEngine(PAGE, (PACKAGE,))
availability, version, render = ENGINE.availability, ENGINE.version, ENGINE.render
