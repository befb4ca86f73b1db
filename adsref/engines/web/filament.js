// Filament's web build (npm `filament`) under adsref's browser runner (adsref/engines/browser.py has the protocol).
//
// Filament's own: gltfio reads the scene (engine.createAssetLoader(): an AssetLoader with the UbershaderProvider;
// createAsset, loadResources), so gltfio's KHR_lights_punctual mapping (libs/gltfio/src/AssetLoader.cpp
// createLight: intensityCandela, the falloff radius = range, or gltfio's default without one; setSpotLightCone with
// the half-angles, which LightManager turns into a ramp with fast::cos) and its ubershader materials are what
// renders.  The camera is the file's first (asset.getCameraEntities(), gltfio's createCamera: yfov, znear, zfar),
// its aspect set to the image's through Camera.setScaling, as gltfio sets the file's; a near plane below
// zfar * 1e-6 is raised to it (raiseNear: Filament's point and spot lights fail under a far/near ratio of 1e10).
//
// adsref's settings: exposure 1 (Camera.setExposureDirect(1): aperture 1, shutter 1.2 s, ISO 100), post-processing
// off (View.setPostProcessingEnabled(false): no tone mapping, no output transform, no dithering, no
// anti-aliasing), an indirect light of intensity 0 and no skybox, clear colour black, gltfio's lights cast no
// shadows (its default).  Diffuse only unless specular=1: the file's materials are made diffuse before gltfio reads
// it (gltf-file.js: KHR_materials_specular factor 0, metallic 0, roughness 1), so that Filament's Lambert
// (Fd_Lambert = 1 / pi) is all that shades: with specularFactor 0 its f0 and f90 are 0 and the specular lobe is 0.
//
// Read back in float: the JS bindings have no Renderer.readPixels, so the view renders into a RenderTarget whose
// colour attachment is an RGBA32F Texture (WebGL2 EXT_color_buffer_float), and the page reads that texture with
// WebGL2's own readPixels(RGBA, FLOAT) on the context Filament renders with (the texture is the one Filament's
// driver allocates with texStorage2D(RGBA32F, W, H), watched on the context), after Filament has submitted the
// frame.  The GL bindings the read changes are restored.  Frames are rendered until two read-backs agree.
// Each render starts from a fresh canvas and WebGL context and releases Filament's engine after it; the
// WebAssembly module is compiled once per page.
import { floatResult, requireFloatTargets, run } from "./adsref-page.js";
import { diffuseGlb, glbJson, loadGlb } from "./gltf-file.js";

const MAX_FRAMES = 12;
const TEXTURE_USAGE = { COLOR_ATTACHMENT: 1, DEPTH_ATTACHMENT: 2, SAMPLEABLE: 16 };  // filament.d.ts TextureUsage

function watchFloatTextures(gl) {
  const found = [];
  const texStorage2D = gl.texStorage2D;
  gl.texStorage2D = function (target, levels, format, w, h) {
    if (target === gl.TEXTURE_2D && format === gl.RGBA32F) {
      found.push({ texture: gl.getParameter(gl.TEXTURE_BINDING_2D), width: w, height: h });
    }
    return texStorage2D.call(gl, target, levels, format, w, h);
  };
  return found;
}

function readTexture(gl, texture, width, height) {
  const drawFb = gl.getParameter(gl.DRAW_FRAMEBUFFER_BINDING);
  const readFb = gl.getParameter(gl.READ_FRAMEBUFFER_BINDING);
  const pack = gl.getParameter(gl.PIXEL_PACK_BUFFER_BINDING);
  const fb = gl.createFramebuffer();
  const rgba = new Float32Array(width * height * 4);
  try {
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, fb);
    gl.framebufferTexture2D(gl.READ_FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, texture, 0);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, null);
    const status = gl.checkFramebufferStatus(gl.READ_FRAMEBUFFER);
    if (status !== gl.FRAMEBUFFER_COMPLETE) {
      throw new Error(`Filament's RGBA32F target cannot be read (framebuffer status 0x${status.toString(16)})`);
    }
    gl.readPixels(0, 0, width, height, gl.RGBA, gl.FLOAT, rgba);
  } finally {
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, readFb);
    gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, drawFb);
    gl.bindBuffer(gl.PIXEL_PACK_BUFFER, pack);
    gl.deleteFramebuffer(fb);
  }
  return rgba;
}

// Filament.init compiles the WebAssembly once per page (a later call would never call back): kept for reuse
let ready = null;
function initFilament() {
  if (ready === null) ready = new Promise((resolve) => Filament.init([], resolve));
  return ready;
}

function floatTarget(engine, width, height) {
  const texture = (format, usage) => Filament.Texture.Builder().width(width).height(height).levels(1)
    .usage(usage).format(format).build(engine);
  const color = texture(Filament.Texture$InternalFormat.RGBA32F,
                        TEXTURE_USAGE.COLOR_ATTACHMENT | TEXTURE_USAGE.SAMPLEABLE);
  const depth = texture(Filament.Texture$InternalFormat.DEPTH32F, TEXTURE_USAGE.DEPTH_ATTACHMENT);
  return Filament.RenderTarget.Builder()
    .texture(Filament.RenderTarget$AttachmentPoint.COLOR, color)
    .texture(Filament.RenderTarget$AttachmentPoint.DEPTH, depth)
    .build(engine);
}

// Filament's froxel light lists fail under a near plane too small against the far one: with the file's znear at
// zfar * 1e-10 (adsref export's fitted near) the point and spot lights reach no pixel and only the directional light
// shades, while zfar * 1e-8 still renders them (measured on the showcase scene).  A perspective near below
// zfar * NEAR_OVER_FAR_MIN is raised to it: it clips only what lies closer to the eye than that.
const NEAR_OVER_FAR_MIN = 1e-6;

function raiseNear(camera, notes) {
  const near = camera.getNear(), far = camera.getCullingFar();
  const m = camera.getCullingProjectionMatrix();  // column-major; gltfio's projection has aspect 1 (m[0] = m[5])
  if (m[11] === 0 || !(far > 0) || near >= far * NEAR_OVER_FAR_MIN) return;  // orthographic, or near enough
  const yfov = 2 * Math.atan(1 / m[5]) * 180 / Math.PI;
  camera.setProjectionFov(yfov, 1.0, far * NEAR_OVER_FAR_MIN, far, Filament.Camera$Fov.VERTICAL);
  notes.push(`the camera's near plane ${near.toPrecision(3)} raised to zfar * ${NEAR_OVER_FAR_MIN.toExponential()} = ` +
             `${(far * NEAR_OVER_FAR_MIN).toPrecision(3)} (Filament's froxelized point and spot lights fail ` +
             "under a far/near ratio this large)");
}

function sceneCamera(engine, asset, width, height, notes) {
  const cameras = asset.getCameraEntities();
  if (!cameras.length) throw new Error("the glTF file has no camera (adsref export writes one)");
  const camera = engine.getCameraComponent(cameras[0]);
  raiseNear(camera, notes);
  camera.setScaling([height / width, 1.0]);  // gltfio: setScaling({1 / aspect, 1}) with the file's aspect
  camera.setExposureDirect(1.0);
  if (cameras.length > 1) notes.push(`${cameras.length} cameras in the file: the first is used`);
  return camera;
}

function loadAsset(asset) {
  return new Promise((resolve) => asset.loadResources(resolve, null, null, 1));
}

function nextFrame() {
  return new Promise((resolve) => requestAnimationFrame(resolve));
}

function same(a, b) {
  if (!a || a.length !== b.length) return false;
  for (let i = 0; i < a.length; i++) if (a[i] !== b[i]) return false;
  return true;
}

// made: where the engine, the asset loader and the asset go, for the caller to release
async function render(gl, canvas, { scene: url, width, height, specular }, notes, made) {
  let glb = await loadGlb(url);
  const materials = (glbJson(glb).materials || []).length;
  if (specular) {
    notes.push("materials as in the file (Filament's own specular lobe)");
  } else {
    glb = diffuseGlb(glb);
    notes.push(`diffuse only: ${materials} materials given KHR_materials_specular specularFactor 0, metallic 0, ` +
               "roughness 1 before gltfio reads the file");
  }
  const floatTextures = watchFloatTextures(gl);
  await initFilament();
  const engine = made.engine = Filament.Engine.create(canvas);
  const scene = engine.createScene();
  const view = engine.createView();
  const renderer = engine.createRenderer();
  const swapChain = engine.createSwapChain();
  scene.setIndirectLight(Filament.IndirectLight.Builder().irradianceSh(1, new Float32Array([0, 0, 0]))
    .intensity(0.0).build(engine));
  scene.setSkybox(null);

  const loader = made.loader = engine.createAssetLoader();
  const asset = loader.createAsset(glb);
  if (!asset) throw new Error("gltfio could not read the file");
  made.asset = asset;
  await loadAsset(asset);
  scene.addEntities(asset.getEntities());
  view.setScene(scene);
  view.setCamera(sceneCamera(engine, asset, width, height, notes));
  view.setViewport([0, 0, width, height]);
  view.setPostProcessingEnabled(false);
  view.setRenderTarget(floatTarget(engine, width, height));
  renderer.setClearOptions({ clearColor: [0, 0, 0, 1], clear: true });
  notes.push(`${scene.getLightCount()} lights from KHR_lights_punctual (gltfio), ${scene.getRenderableCount()} ` +
             "renderables");

  let previous = null;
  for (let frame = 1; frame <= MAX_FRAMES; frame++) {
    await nextFrame();
    renderer.render(swapChain, view);
    engine.execute();
    gl.finish();
    const target = floatTextures.filter((t) => t.width === width && t.height === height).pop();
    if (!target) continue;
    const rgba = readTexture(gl, target.texture, width, height);
    if (same(previous, rgba) || frame === MAX_FRAMES) {
      notes.push("float read-back: Filament's RGBA32F RenderTarget read with WebGL2 readPixels(RGBA, FLOAT) " +
                 `(frame ${frame}${same(previous, rgba) ? ", the same as the one before" : ", still changing"})`);
      return rgba;
    }
    previous = rgba;
  }
  throw new Error(`Filament allocated no RGBA32F ${width}x${height} colour target in ${MAX_FRAMES} frames`);
}

let version = null;

// one render from a fresh canvas and WebGL context; the asset, its loader, the engine and the context are released
// after it (the runner may call again on this page for the session's next job)
run(async (query) => {
  if (version === null) version = (await (await fetch("/node_modules/filament/package.json")).json()).version;
  const canvas = document.createElement("canvas");
  canvas.width = query.width; canvas.height = query.height;
  document.body.appendChild(canvas);
  // the context Engine.create will get again (the same attributes as its defaults), watched before Filament uses it
  const gl = canvas.getContext("webgl2", { antialias: false, depth: true, alpha: false });
  const made = {};
  try {
    requireFloatTargets(gl);
    const notes = [];
    const rgba = await render(gl, canvas, query, notes, made);
    return floatResult(rgba, query.width, query.height, { version, notes });
  } finally {
    if (made.asset) made.loader.destroyAsset(made.asset);
    if (made.loader) made.loader.delete();
    if (made.engine) Filament.Engine.destroy(made.engine);
    const lose = gl && gl.getExtension("WEBGL_lose_context");
    if (lose) lose.loseContext();
    canvas.remove();
  }
});
