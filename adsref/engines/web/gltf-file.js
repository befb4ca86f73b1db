// adsref: the scene file as one GLB in memory, and its materials made diffuse-only in glTF's own terms, before an
// engine's loader reads it (the Filament and glTF Sample Viewer pages).
//
// loadGlb(url): the file's bytes as a GLB.  A .glb is passed through; a .gltf is packed into one: its buffers
// (files beside it or data: URIs) concatenated, 4-byte aligned, into the binary chunk (each bufferView's buffer
// and byteOffset moved accordingly) and each image with a uri turned into a data: URI, so that a loader given the
// bytes alone (no base URL) finds everything.
//
// diffuseGlb(bytes): every material gets metallicFactor 0, roughnessFactor 1 and KHR_materials_specular
// {specularFactor: 0} (Khronos glTF extensions/2.0/Khronos/KHR_materials_specular: the dielectric specular lobe
// and its Fresnel weight scale with specularFactor, so 0 leaves f_diffuse = baseColor / pi alone); lobes a
// diffuse-only render must not have (clear coat, sheen, iridescence, transmission, volume, anisotropy,
// dispersion; specular-glossiness, whose diffuse colour becomes the base colour) are removed; a primitive without a
// material gets a white one, so no loader's default material (with specular) is used.  The binary chunk is kept
// byte for byte.  glbJson(bytes): the GLB's JSON.
const GLB_MAGIC = 0x46546c67;
const JSON_CHUNK = 0x4e4f534a;
const BIN_CHUNK = 0x004e4942;
const DROPPED = ["KHR_materials_clearcoat", "KHR_materials_sheen", "KHR_materials_iridescence",
                 "KHR_materials_transmission", "KHR_materials_volume", "KHR_materials_anisotropy",
                 "KHR_materials_pbrSpecularGlossiness", "KHR_materials_dispersion"];

function isGlb(bytes) {
  return bytes.byteLength >= 20 && new DataView(bytes.buffer, bytes.byteOffset, 4).getUint32(0, true) === GLB_MAGIC;
}

function chunks(bytes) {
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  if (!isGlb(bytes)) throw new Error("not a GLB file (no 'glTF' magic)");
  const jsonLength = view.getUint32(12, true);
  if (view.getUint32(16, true) !== JSON_CHUNK) throw new Error("GLB: the first chunk is not JSON");
  const doc = JSON.parse(new TextDecoder().decode(bytes.subarray(20, 20 + jsonLength)));
  let bin = null;
  const at = 20 + jsonLength;
  if (at + 8 <= bytes.byteLength && view.getUint32(at + 4, true) === BIN_CHUNK) {
    bin = bytes.subarray(at + 8, at + 8 + view.getUint32(at, true));
  }
  return { doc, bin };
}

function pack(doc, bin) {
  const json = new TextEncoder().encode(JSON.stringify(doc));
  const jsonPadded = (json.length + 3) & ~3;
  const binPadded = bin ? (bin.length + 3) & ~3 : 0;
  const out = new Uint8Array(12 + 8 + jsonPadded + (bin ? 8 + binPadded : 0));
  const view = new DataView(out.buffer);
  view.setUint32(0, GLB_MAGIC, true);
  view.setUint32(4, 2, true);
  view.setUint32(8, out.length, true);
  view.setUint32(12, jsonPadded, true);
  view.setUint32(16, JSON_CHUNK, true);
  out.set(json, 20);
  out.fill(0x20, 20 + json.length, 20 + jsonPadded);
  if (bin) {
    const at = 20 + jsonPadded;
    view.setUint32(at, binPadded, true);
    view.setUint32(at + 4, BIN_CHUNK, true);
    out.set(bin, at + 8);
  }
  return out;
}

async function fetchBytes(uri, base) {
  const url = new URL(uri, base);
  const response = await fetch(url);
  if (!response.ok) throw new Error(`could not load ${url} (${response.status})`);
  return new Uint8Array(await response.arrayBuffer());
}

function base64(bytes) {
  let out = "";
  for (let i = 0; i < bytes.length; i += 0x8000) out += String.fromCharCode.apply(null, bytes.subarray(i, i + 0x8000));
  return btoa(out);
}

async function packGltf(doc, base) {
  const parts = [];
  const offsets = [];
  let size = 0;
  for (const buffer of doc.buffers || []) {
    const data = buffer.uri !== undefined ? await fetchBytes(buffer.uri, base) : new Uint8Array(buffer.byteLength);
    size = (size + 3) & ~3;
    offsets.push(size);
    parts.push([size, data.subarray(0, buffer.byteLength)]);
    size += buffer.byteLength;
  }
  for (const bv of doc.bufferViews || []) {
    bv.byteOffset = (bv.byteOffset || 0) + offsets[bv.buffer];
    bv.buffer = 0;
  }
  for (const image of doc.images || []) {
    if (image.uri !== undefined && !image.uri.startsWith("data:")) {
      const type = image.mimeType || (/\.jpe?g$/i.test(image.uri) ? "image/jpeg" : "image/png");
      image.uri = `data:${type};base64,${base64(await fetchBytes(image.uri, base))}`;
    }
  }
  let bin = null;
  if (parts.length) {
    bin = new Uint8Array(size);
    for (const [at, data] of parts) bin.set(data, at);
    doc.buffers = [{ byteLength: size }];
  }
  return pack(doc, bin);
}

export async function loadGlb(url) {
  const bytes = await fetchBytes(url, window.location.href);
  if (isGlb(bytes)) return bytes;
  const doc = JSON.parse(new TextDecoder().decode(bytes));
  return packGltf(doc, new URL(url, window.location.href));
}

function diffuseMaterial(m) {
  const ext = m.extensions || {};
  const sg = ext.KHR_materials_pbrSpecularGlossiness;
  const pbr = m.pbrMetallicRoughness || {};
  if (sg) {
    pbr.baseColorFactor = sg.diffuseFactor || [1, 1, 1, 1];
    if (sg.diffuseTexture) pbr.baseColorTexture = sg.diffuseTexture;
  }
  pbr.metallicFactor = 0.0;
  pbr.roughnessFactor = 1.0;
  delete pbr.metallicRoughnessTexture;
  m.pbrMetallicRoughness = pbr;
  for (const name of DROPPED) delete ext[name];
  ext.KHR_materials_specular = { specularFactor: 0.0 };
  m.extensions = ext;
}

export function diffuseGlb(bytes) {
  const { doc, bin } = chunks(bytes);
  doc.materials = doc.materials || [];
  let white = -1;
  for (const mesh of doc.meshes || []) {
    for (const prim of mesh.primitives || []) {
      if (prim.material === undefined) {
        if (white < 0) {
          white = doc.materials.length;
          doc.materials.push({ name: "adsref_white", pbrMetallicRoughness: {} });
        }
        prim.material = white;
      }
    }
  }
  doc.materials.forEach(diffuseMaterial);
  const used = new Set(doc.extensionsUsed || []);
  for (const name of DROPPED) used.delete(name);
  used.add("KHR_materials_specular");
  doc.extensionsUsed = Array.from(used);
  if (doc.extensionsRequired) doc.extensionsRequired = doc.extensionsRequired.filter((n) => !DROPPED.includes(n));
  return pack(doc, bin);
}

export function glbJson(bytes) {
  return chunks(bytes).doc;
}
