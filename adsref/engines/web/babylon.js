// Babylon.js under adsref's browser runner (adsref/engines/browser.py).  Babylon's own glTF 2.0 loader
// (@babylonjs/loaders glTF/2.0, KHR_lights_punctual.ts) imports the scene: its lights keep FALLOFF_GLTF, the
// doubled cone angles and range (Number.MAX_VALUE when the file has none), its camera is the file's.
//
// Diffuse only unless specular=1: every PBR material gets metallic 0, roughness 1, metallicF0Factor 0 (F0 = 0),
// specularIntensity 0, no environment (environmentIntensity 0, no reflection texture) and
// brdf.baseDiffuseModel = MATERIAL_DIFFUSE_MODEL_LAMBERT, whose direct term is diffuseTerm = 1 / PI times
// albedo x attenuation x NdotL x light colour (Shaders/ShadersInclude/pbrDirectLightingFunctions.js,
// computeDiffuseLighting); Babylon's default diffuse model is Burley's.  Lights' specular colour is black.
//
// Linear output: Babylon's PBR shader always ends in applyImageProcessing (toGammaSpace, then saturate) unless
// IMAGEPROCESSINGPOSTPROCESS is defined, which needs imageProcessingConfiguration.isEnabled AND applyByPostProcess
// (ImageProcessingConfiguration.prepareDefines); so image processing stays enabled, is deferred to a post
// process that is never attached, and skipFinalColorClamp drops the [0, 30] clamp.  isEnabled = false alone would
// give gamma-encoded, clamped values.  One frame into an RGBA32F RenderTargetTexture (TEXTURETYPE_FLOAT, nearest
// sampling, no MSAA), read back with readPixels.
import { Engine } from "@babylonjs/core/Engines/engine.js";
import { Constants } from "@babylonjs/core/Engines/constants.js";
import { Scene } from "@babylonjs/core/scene.js";
import { AppendSceneAsync } from "@babylonjs/core/Loading/sceneLoader.js";
import { RenderTargetTexture } from "@babylonjs/core/Materials/Textures/renderTargetTexture.js";
import { Color3, Color4 } from "@babylonjs/core/Maths/math.color.js";
import { SceneLoaderFlags } from "@babylonjs/core/Loading/sceneLoaderFlags.js";
import "@babylonjs/core/Loading/loadingScreen.js";   // a side effect the loader checks for, though none is shown
// Babylon's on-demand registration: the glTF 2.0 loader, and each glTF extension only when a file uses it (fewer
// modules for the browser to parse than the whole loaders package's side-effect imports)
import { registerBuiltInLoaders } from "@babylonjs/loaders/dynamic.js";
import { floatResult, requireFloatTargets, run } from "./adsref-page.js";

registerBuiltInLoaders();

function diffuseOnly(material) {
  if (!("metallicF0Factor" in material)) return false;
  material.metallic = 0;
  material.roughness = 1;
  material.metallicF0Factor = 0;
  material.specularIntensity = 0;
  material.environmentIntensity = 0;
  material.reflectionTexture = null;
  material.metallicTexture = null;
  material.useSpecularOverAlpha = false;
  material.useRadianceOverAlpha = false;
  material.brdf.baseDiffuseModel = Constants.MATERIAL_DIFFUSE_MODEL_LAMBERT;
  return true;
}

function linearOutput(scene) {
  const ip = scene.imageProcessingConfiguration;
  ip.isEnabled = true;
  ip.applyByPostProcess = true;      // defines IMAGEPROCESSINGPOSTPROCESS: no gamma, no tone mapping in the shader
  ip.skipFinalColorClamp = true;     // and no clamp to [0, 30]
  ip.toneMappingEnabled = false;
  ip.exposure = 1.0;
  ip.contrast = 1.0;
}

function camera(scene, width, height, notes) {
  const cam = scene.cameras[0];
  if (!cam) throw new Error("the glTF file has no camera (adsref export writes one)");
  if (scene.cameras.length > 1) notes.push(`${scene.cameras.length} cameras: the first is used`);
  if (cam.mode === 1) {   // ORTHOGRAPHIC_CAMERA: glTF xmag from ymag and the image's aspect
    cam.orthoLeft = -cam.orthoTop * width / height; cam.orthoRight = cam.orthoTop * width / height;
  }
  scene.activeCamera = cam;
  return cam;
}

async function render(engine, { scene: url, width, height, specular }) {
  requireFloatTargets(engine.getRenderingCanvas().getContext("webgl2"));   // the engine's own context
  engine.setHardwareScalingLevel(1);
  const scene = new Scene(engine);
  scene.clearColor = new Color4(0, 0, 0, 1);
  scene.ambientColor = new Color3(0, 0, 0);
  scene.environmentTexture = null;
  scene.shadowsEnabled = false;
  linearOutput(scene);
  SceneLoaderFlags.ShowLoadingScreen = false;
  await AppendSceneAsync(url, scene, { pluginExtension: url.toLowerCase().endsWith(".gltf") ? ".gltf" : ".glb" });
  scene.environmentTexture = null;

  const notes = [];
  const lights = scene.lights;
  const kinds = new Set(scene.materials.map((m) => m.getClassName()));
  let changed = 0;
  for (const m of scene.materials) {
    if ("maxSimultaneousLights" in m) m.maxSimultaneousLights = Math.max(4, lights.length);
    if (!specular && diffuseOnly(m)) changed++;
  }
  if (!specular) {
    for (const l of lights) l.specular = new Color3(0, 0, 0);
    notes.push(`diffuse only: ${changed} of ${scene.materials.length} materials (${[...kinds].join(", ")}) set to ` +
               "Lambert with F0 = 0");
  }
  const falloff = [...new Set(lights.map((l) => l.falloffType))].join(", ");
  notes.push(`${lights.length} lights from KHR_lights_punctual (falloffType ${falloff}; FALLOFF_GLTF = 2)`);
  const cam = camera(scene, width, height, notes);

  const target = new RenderTargetTexture("adsref", { width, height }, scene, {
    generateMipMaps: false, type: Constants.TEXTURETYPE_FLOAT, format: Constants.TEXTUREFORMAT_RGBA,
    samplingMode: Constants.TEXTURE_NEAREST_SAMPLINGMODE, generateDepthBuffer: true, generateStencilBuffer: false,
    samples: 1,
  });
  target.renderList = scene.meshes.slice();
  target.activeCamera = cam;
  target.clearColor = new Color4(0, 0, 0, 1);
  target.refreshRate = RenderTargetTexture.REFRESHRATE_RENDER_ONCE;
  scene.customRenderTargets.push(target);
  await scene.whenReadyAsync();
  scene.render();
  const rgba = await target.readPixels(0, 0, null, true);
  if (!(rgba instanceof Float32Array)) throw new Error(`readPixels gave ${rgba && rgba.constructor.name}, not floats`);
  return floatResult(rgba, width, height, { version: Engine.Version, notes });
}

run(async (query) => {
  const canvas = document.createElement("canvas");
  canvas.width = query.width; canvas.height = query.height;
  const engine = new Engine(canvas, false, { preserveDrawingBuffer: false, stencil: false, premultipliedAlpha: false,
                                            antialias: false, powerPreference: "default" }, false);
  try {
    return await render(engine, query);
  } finally {
    engine.dispose();   // scenes, textures and the WebGL context: the next render starts fresh
  }
});
