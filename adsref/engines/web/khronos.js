// Khronos' glTF Sample Viewer (npm @khronosgroup/gltf-viewer, the glTF-Sample-Renderer) under adsref's browser
// runner (adsref/engines/browser.py has the protocol).
//
// The viewer's own: its ResourceLoader reads the scene (loadGltf of the GLB's bytes), its renderer draws it with
// its pbr.frag and punctual.glsl (range: max(min(1 - (d / range)^4, 1), 0) / d^2, 1 / d^2 without one; spot:
// ((cd - cos outer) / (cos inner - cos outer))^2 between the cones, with no guard on the difference; Lambert
// BRDF_lambertian = baseColor / pi) through the file's first camera (state.cameraIndex 0; its aspectRatio set to the
// image's, which the viewer would otherwise letterbox).
//
// adsref's settings (GltfState.renderingParameters): no IBL (useIBL false, iblIntensity 0, renderEnvironmentMap
// false, no environment loaded: the renderer's environment binding is skipped, see withoutEnvironment), no generated key/fill lights (useDirectionalLightsWithDisabledIBL false), tone
// mapping NONE, exposure 1, debug output NONE, clear colour black.  Diffuse only unless specular=1: the file's
// materials are made diffuse before the viewer reads it (gltf-file.js: KHR_materials_specular factor 0, metallic 0,
// roughness 1); the viewer's getSpecularInfo then sets specularWeight = 0 and f90_dielectric = 0, so the dielectric
// Fresnel is 0 and mix(l_diffuse, specular, 0) leaves the diffuse term alone.
//
// Linear float output: the viewer's final pass runs toneMap(color) = pow(color * exposure, 1 / 2.2) (even with
// tone map NONE) into the canvas.  Its own LINEAR_OUTPUT variant (the one it uses for its transmission pass:
// g_finalColor = color) is selected by passing linearOutput = true to its drawPrimitive, and the framebuffer it
// binds as the canvas (null) is replaced by an RGBA32F framebuffer (WebGL2 EXT_color_buffer_float) with a depth
// buffer, read back with readPixels(RGBA, FLOAT).  Frames are rendered until two read-backs agree.  Each render
// starts from a fresh canvas and WebGL context (its GltfView and state with it), released after it.
import { GltfState, GltfView } from "/node_modules/@khronosgroup/gltf-viewer/dist/gltf-viewer.module.js";
import { floatResult, requireFloatTargets, run } from "./adsref-page.js";
import { diffuseGlb, glbJson, loadGlb } from "./gltf-file.js";

const MAX_FRAMES = 6;
// the viewer fetches its mikktspace (tangents) WebAssembly from here; its default, "./libs/", is the page's folder
const LIB_PATH = "/node_modules/@khronosgroup/gltf-viewer/dist/libs/";

function floatFramebuffer(gl, width, height) {
  const color = gl.createTexture();
  gl.bindTexture(gl.TEXTURE_2D, color);
  gl.texStorage2D(gl.TEXTURE_2D, 1, gl.RGBA32F, width, height);
  gl.bindTexture(gl.TEXTURE_2D, null);
  const depth = gl.createRenderbuffer();
  gl.bindRenderbuffer(gl.RENDERBUFFER, depth);
  gl.renderbufferStorage(gl.RENDERBUFFER, gl.DEPTH_COMPONENT24, width, height);
  gl.bindRenderbuffer(gl.RENDERBUFFER, null);
  const fb = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fb);
  gl.framebufferTexture2D(gl.FRAMEBUFFER, gl.COLOR_ATTACHMENT0, gl.TEXTURE_2D, color, 0);
  gl.framebufferRenderbuffer(gl.FRAMEBUFFER, gl.DEPTH_ATTACHMENT, gl.RENDERBUFFER, depth);
  const status = gl.checkFramebufferStatus(gl.FRAMEBUFFER);
  gl.bindFramebuffer(gl.FRAMEBUFFER, null);
  if (status !== gl.FRAMEBUFFER_COMPLETE) {
    throw new Error(`an RGBA32F framebuffer is not complete here (status 0x${status.toString(16)})`);
  }
  return fb;
}

// the viewer binds null for "the canvas": send those draws to `fb` instead
function redirectCanvas(gl, fb) {
  const bindFramebuffer = gl.bindFramebuffer;
  gl.bindFramebuffer = function (target, framebuffer) {
    return bindFramebuffer.call(gl, target, framebuffer === null ? fb : framebuffer);
  };
  return () => { gl.bindFramebuffer = bindFramebuffer; };
}

function linearOutput(renderer) {
  const drawPrimitive = renderer.drawPrimitive;
  if (typeof drawPrimitive !== "function") throw new Error("this viewer's renderer has no drawPrimitive to set");
  renderer.drawPrimitive = function (state, config, ...rest) {
    return drawPrimitive.call(this, state, { ...config, linearOutput: true }, ...rest);
  };
}

// The viewer 1.1.0 binds its environment's textures for every primitive (gltfRenderer.applyEnvironmentMap) even when
// none is loaded, though it leaves USE_IBL undefined then (pushFragParameterDefines: useIBL && state.environment),
// so nothing samples them: without an environment the binding is skipped.
function withoutEnvironment(renderer) {
  const applyEnvironmentMap = renderer.applyEnvironmentMap;
  renderer.applyEnvironmentMap = function (state, texSlotOffset) {
    return state.environment === undefined ? texSlotOffset : applyEnvironmentMap.call(this, state, texSlotOffset);
  };
}

function configure(state, gltf, width, height, notes) {
  const p = state.renderingParameters;
  p.useIBL = false;
  p.iblIntensity = 0.0;
  p.renderEnvironmentMap = false;
  p.useDirectionalLightsWithDisabledIBL = false;
  p.usePunctual = true;
  p.toneMap = GltfState.ToneMaps.NONE;
  p.exposure = 1.0;
  p.debugOutput = GltfState.DebugOutput.NONE;
  p.clearColor = [0, 0, 0, 1];
  state.environment = undefined;
  state.sceneIndex = gltf.scene !== undefined ? gltf.scene : 0;
  if (!gltf.cameras || !gltf.cameras.length) throw new Error("the glTF file has no camera (adsref export writes one)");
  state.cameraIndex = 0;
  const camera = gltf.cameras[0];
  if (camera.type === "perspective") {
    camera.perspective.aspectRatio = width / height;
  } else {
    camera.orthographic.xmag = camera.orthographic.ymag * width / height;
    notes.push("orthographic camera: xmag set from ymag and the image's aspect");
  }
  if (gltf.cameras.length > 1) notes.push(`${gltf.cameras.length} cameras in the file: the first is used`);
}

function same(a, b) {
  if (!a || a.length !== b.length) return false;
  for (let i = 0; i < a.length; i++) if (a[i] !== b[i]) return false;
  return true;
}

async function render(gl, { scene: url, width, height, specular }, notes) {
  let glb = await loadGlb(url);
  const materials = (glbJson(glb).materials || []).length;
  if (specular) {
    notes.push("materials as in the file (the viewer's own specular lobe)");
  } else {
    glb = diffuseGlb(glb);
    notes.push(`diffuse only: ${materials} materials given KHR_materials_specular specularFactor 0, metallic 0, ` +
               "roughness 1 before the viewer reads the file");
  }
  const fb = floatFramebuffer(gl, width, height);
  const view = new GltfView(gl);
  const state = view.createState();
  const loader = view.createResourceLoader(undefined, undefined, LIB_PATH);
  state.gltf = await loader.loadGltf(glb.buffer.slice(glb.byteOffset, glb.byteOffset + glb.byteLength));
  configure(state, state.gltf, width, height, notes);
  linearOutput(view.renderer);
  withoutEnvironment(view.renderer);
  const punctual = state.gltf.extensions && state.gltf.extensions.KHR_lights_punctual;
  notes.push(`${((punctual && punctual.lights) || []).length} lights from KHR_lights_punctual (the viewer's loader)`);

  const restore = redirectCanvas(gl, fb);
  try {
    let previous = null;
    for (let frame = 1; frame <= MAX_FRAMES; frame++) {
      await new Promise((resolve) => requestAnimationFrame(resolve));
      view.renderFrame(state, width, height);
      gl.finish();
      gl.bindFramebuffer(gl.READ_FRAMEBUFFER, fb);
      const rgba = new Float32Array(width * height * 4);
      gl.readPixels(0, 0, width, height, gl.RGBA, gl.FLOAT, rgba);
      if (same(previous, rgba) || frame === MAX_FRAMES) {
        notes.push("linear output: the viewer's LINEAR_OUTPUT shader variant into an RGBA32F framebuffer in place " +
                   "of the canvas, read with WebGL2 readPixels(RGBA, FLOAT) " +
                   `(frame ${frame}${same(previous, rgba) ? ", the same as the one before" : ", still changing"})`);
        return rgba;
      }
      previous = rgba;
    }
  } finally {
    restore();
  }
  throw new Error("unreachable");
}

let version = null;

// one render from a fresh canvas and WebGL context, released after it (the runner may call again on this page for
// the session's next job)
run(async (query) => {
  if (version === null) {
    version = (await (await fetch("/node_modules/@khronosgroup/gltf-viewer/package.json")).json()).version;
  }
  const canvas = document.createElement("canvas");
  canvas.width = query.width; canvas.height = query.height;
  document.body.appendChild(canvas);
  const gl = canvas.getContext("webgl2", { antialias: false, depth: true, alpha: false });
  try {
    requireFloatTargets(gl);
    const notes = [];
    const rgba = await render(gl, query, notes);
    return floatResult(rgba, query.width, query.height, { version, notes });
  } finally {
    const lose = gl && gl.getExtension("WEBGL_lose_context");
    if (lose) lose.loseContext();
    canvas.remove();
  }
});
