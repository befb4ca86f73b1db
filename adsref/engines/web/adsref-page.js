// The page side of adsref's browser runner (adsref/engines/browser.py has the protocol).
//
// params(): the query (scene URL, width, height, specular); floatResult(): a result from an RGBA float32 buffer
// read back with gl.readPixels (rows bottom-up, as OpenGL stores them) turned into RGB rows top-down;
// finish()/fail(): set window.adsrefResult; run(fn): calls fn(params()) and reports what it returns or throws.

export function params() {
  const q = new URLSearchParams(window.location.search);
  const width = parseInt(q.get("width"), 10);
  const height = parseInt(q.get("height"), 10);
  if (!(width > 0 && height > 0)) throw new Error(`bad size ${q.get("width")}x${q.get("height")}`);
  return { scene: q.get("scene"), width, height, specular: q.get("specular") === "1" };
}

function base64(bytes) {
  let out = "";
  const chunk = 0x8000;
  for (let i = 0; i < bytes.length; i += chunk) {
    out += String.fromCharCode.apply(null, bytes.subarray(i, i + chunk));
  }
  return btoa(out);
}

// rgba: Float32Array of width*height*4 values, bottom row first (glReadPixels' order) unless topFirst
export function floatResult(rgba, width, height, { version = "", notes = [], topFirst = false } = {}) {
  const rgb = new Float32Array(width * height * 3);
  for (let y = 0; y < height; y++) {
    const src = (topFirst ? y : height - 1 - y) * width * 4;
    const dst = y * width * 3;
    for (let x = 0; x < width; x++) {
      rgb[dst + 3 * x] = rgba[src + 4 * x];
      rgb[dst + 3 * x + 1] = rgba[src + 4 * x + 1];
      rgb[dst + 3 * x + 2] = rgba[src + 4 * x + 2];
    }
  }
  // Float32Array's bytes are in the platform's order: little-endian on every platform Chromium runs on
  return { ok: true, width, height, encoding: "float", version, notes,
           pixels: base64(new Uint8Array(rgb.buffer)) };
}

// rgba: Uint8Array of width*height*4 sRGB codes, bottom row first unless topFirst
export function srgb8Result(rgba, width, height, { version = "", notes = [], topFirst = false } = {}) {
  const rgb = new Uint8Array(width * height * 3);
  for (let y = 0; y < height; y++) {
    const src = (topFirst ? y : height - 1 - y) * width * 4;
    for (let x = 0; x < width; x++) {
      for (let c = 0; c < 3; c++) rgb[(y * width + x) * 3 + c] = rgba[src + 4 * x + c];
    }
  }
  return { ok: true, width, height, encoding: "srgb8", version, notes, pixels: base64(rgb) };
}

export function finish(result) { window.adsrefResult = result; }

export function fail(error) {
  const text = error && error.message ? `${error.name || "Error"}: ${error.message}` : String(error);
  window.adsrefResult = { ok: false, error: text };
}

// WebGL2 with float colour attachments (EXT_color_buffer_float), or an Error saying what is missing
export function requireFloatTargets(gl) {
  if (!gl || typeof WebGL2RenderingContext === "undefined" || !(gl instanceof WebGL2RenderingContext)) {
    throw new Error("WebGL2 is not available in this browser (Chromium needs --use-angle=swiftshader)");
  }
  if (!gl.getExtension("EXT_color_buffer_float")) {
    throw new Error("EXT_color_buffer_float is missing: float render targets cannot be read back");
  }
}

async function once(fn, query, first) {
  const start = performance.now();
  try {
    const result = await fn(query);
    if (result.ok && Array.isArray(result.notes)) {
      const took = ((performance.now() - start) / 1000).toFixed(2);
      result.notes.push(first ? `page: scripts loaded in ${(start / 1000).toFixed(2)} s, rendered and read back in ${took} s`
                              : `page reused (scripts already loaded): rendered and read back in ${took} s`);
    }
    finish(result);
  } catch (error) {
    fail(error);
  }
}

// fn(query) renders and returns a result (each call from a fresh canvas and WebGL context, disposed after): called
// now with the page's query, and again by the runner through window.adsrefRender for the session's next jobs;
// the notes gain the page's timings
export function run(fn) {
  window.adsrefRender = (query) => { once(fn, query, false); };
  once(fn, params(), true);
}
