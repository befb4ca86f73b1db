// three.js under adsref's browser runner (adsref/engines/browser.py): GLTFLoader imports the scene, so three.js'
// own mapping of KHR_lights_punctual (distance = range, angle = outer, penumbra = 1 - inner/outer, decay 2) is what
// renders.  Diffuse only unless specular=1: each mesh's material becomes a MeshLambertMaterial with the same
// colour, map and vertex colours (its direct term is BRDF_Lambert = diffuseColor / pi times E,
// src/renderers/shaders/ShaderChunk/lights_lambert_pars_fragment.glsl.js); specular=1 keeps the loader's
// MeshStandardMaterial.  No environment, no ambient, black background, no shadows, no antialiasing; one frame into
// an RGBA32F WebGLRenderTarget (no tone mapping or output colour space applies to a render target) read back
// with readRenderTargetPixels.
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";
import { floatResult, requireFloatTargets, run } from "./adsref-page.js";

function lambert(material) {
  const m = new THREE.MeshLambertMaterial({
    color: material.color ? material.color.clone() : new THREE.Color(1, 1, 1),
    map: material.map || null,
    vertexColors: material.vertexColors,
    side: material.side,
    flatShading: material.flatShading,
    transparent: material.transparent,
    opacity: material.opacity,
    alphaTest: material.alphaTest,
  });
  m.name = material.name;
  return m;
}

function diffuseOnly(root) {
  let replaced = 0;
  root.traverse((obj) => {
    if (!obj.isMesh) return;
    obj.material = Array.isArray(obj.material) ? obj.material.map(lambert) : lambert(obj.material);
    replaced++;
  });
  return replaced;
}

function camera(gltf, width, height, notes) {
  let cam = gltf.cameras && gltf.cameras[0];
  if (!cam) throw new Error("the glTF file has no camera (adsref export writes one)");
  if (cam.isPerspectiveCamera) {
    cam.aspect = width / height;
  } else if (cam.isOrthographicCamera) {
    // glTF xmag/ymag are half-extents; keep ymag, widen x to the image's aspect
    const ymag = (cam.top - cam.bottom) / 2;
    cam.left = -ymag * width / height; cam.right = ymag * width / height;
    notes.push("orthographic camera: xmag set from ymag and the image's aspect");
  }
  cam.updateProjectionMatrix();
  return cam;
}

async function render(renderer, { scene: url, width, height, specular }) {
  requireFloatTargets(renderer.getContext());
  renderer.setPixelRatio(1);
  renderer.setSize(width, height, false);
  renderer.outputColorSpace = THREE.LinearSRGBColorSpace;
  renderer.toneMapping = THREE.NoToneMapping;
  renderer.toneMappingExposure = 1.0;
  renderer.shadowMap.enabled = false;
  renderer.setClearColor(0x000000, 1);

  const gltf = await new GLTFLoader().loadAsync(url);
  const scene = gltf.scene;
  scene.background = new THREE.Color(0, 0, 0);
  scene.environment = null;
  const notes = [];
  if (!specular) notes.push(`diffuse only: ${diffuseOnly(scene)} meshes drawn with MeshLambertMaterial`);
  let lights = 0;
  scene.traverse((o) => { if (o.isLight) { lights++; o.castShadow = false; } });
  notes.push(`${lights} lights from KHR_lights_punctual (GLTFLoader)`);
  const cam = camera(gltf, width, height, notes);

  const target = new THREE.WebGLRenderTarget(width, height, {
    type: THREE.FloatType, format: THREE.RGBAFormat, colorSpace: THREE.LinearSRGBColorSpace,
    samples: 0, depthBuffer: true, minFilter: THREE.NearestFilter, magFilter: THREE.NearestFilter,
  });
  try {
    renderer.setRenderTarget(target);
    renderer.clear();
    renderer.render(scene, cam);
    const rgba = new Float32Array(width * height * 4);
    renderer.readRenderTargetPixels(target, 0, 0, width, height, rgba);
    renderer.setRenderTarget(null);
    return floatResult(rgba, width, height, { version: `r${THREE.REVISION}`, notes });
  } finally {
    target.dispose();
  }
}

run(async (query) => {
  const canvas = document.createElement("canvas");
  canvas.width = query.width; canvas.height = query.height;
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: false, alpha: false, depth: true,
                                             preserveDrawingBuffer: false, powerPreference: "default" });
  try {
    return await render(renderer, query);
  } finally {
    renderer.dispose();
    renderer.forceContextLoss();   // a fresh WebGL context for every render
  }
});
