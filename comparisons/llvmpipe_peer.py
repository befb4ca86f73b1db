"""Speed peer: render a mesh with Mesa's llvmpipe (software OpenGL) via moderngl.

A headless EGL context is created (no display, no GPU needed).  The shading is
per-fragment Phong with the classic ambient/diffuse/specular model and an
inverse-square point light, written to an unclamped float32 framebuffer, so the
output is directly comparable to a linear-float software rasterizer.

System requirements (Debian/Ubuntu): ``apt-get install libegl1 libgl1-mesa-dri
libegl-mesa0 libgbm1`` and ``pip install moderngl``.
"""
import os
import statistics
import time

import numpy as np

# Force a headless, Mesa-only EGL setup before libEGL is loaded.  setdefault
# lets the caller override; the vendor file stops glvnd picking a GPU driver.
os.environ.setdefault("EGL_PLATFORM", "surfaceless")
os.environ.setdefault("LIBGL_ALWAYS_SOFTWARE", "1")
_MESA_VENDOR = "/usr/share/glvnd/egl_vendor.d/50_mesa.json"
if os.path.exists(_MESA_VENDOR):
    os.environ.setdefault("__EGL_VENDOR_LIBRARY_FILENAMES", _MESA_VENDOR)

_VERTEX_SHADER = """
#version 330
uniform mat4 u_mvp;
in vec3 in_pos;
in vec3 in_nrm;
out vec3 v_pos;
out vec3 v_nrm;
void main() {
    v_pos = in_pos;
    v_nrm = in_nrm;
    gl_Position = u_mvp * vec4(in_pos, 1.0);
}
"""

_FRAGMENT_SHADER = """
#version 330
uniform vec3 u_cam;
uniform vec3 u_light_pos;
uniform vec3 u_light_color;
uniform vec3 u_ambient;
uniform vec3 u_kd;
uniform vec3 u_ks;
uniform float u_shininess;
in vec3 v_pos;
in vec3 v_nrm;
out vec4 f_color;
void main() {
    vec3 n = normalize(v_nrm);
    vec3 to_light = u_light_pos - v_pos;
    float att = 1.0 / dot(to_light, to_light);
    vec3 l = normalize(to_light);
    vec3 v = normalize(u_cam - v_pos);
    float ndl = dot(n, l);
    vec3 c = u_kd * u_ambient;                      // ka = kd
    if (ndl > 0.0) {
        vec3 r = 2.0 * ndl * n - l;
        float spec = pow(max(dot(r, v), 0.0), u_shininess);
        c += att * u_light_color * (u_kd * ndl + u_ks * spec);
    }
    f_color = vec4(c, 1.0);
}
"""

# The supersampled peer's resolve: a full-screen pass at the output size whose fragment averages the k x k block of
# the large image's texels under it (a box filter, adsref's ``ssaa = k`` resolve), one texelFetch each.
_RESOLVE_VERTEX = """
#version 330
void main() {
    vec2 p = vec2(float((gl_VertexID & 1) << 2) - 1.0, float((gl_VertexID & 2) << 1) - 1.0);
    gl_Position = vec4(p, 0.0, 1.0);   // one triangle covering the screen
}
"""

_RESOLVE_FRAGMENT = """
#version 330
uniform sampler2D u_samples;
uniform int u_k;
out vec4 f_color;
void main() {
    ivec2 base = ivec2(gl_FragCoord.xy) * u_k;
    vec3 sum = vec3(0.0);
    for (int a = 0; a < u_k; ++a)
        for (int b = 0; b < u_k; ++b)
            sum += texelFetch(u_samples, base + ivec2(b, a), 0).rgb;
    f_color = vec4(sum / float(u_k * u_k), 1.0);
}
"""

_CTX = None


def _context():
    """Return the process-wide headless EGL moderngl context (created lazily)."""
    global _CTX
    if _CTX is None:
        import moderngl
        _CTX = moderngl.create_standalone_context(backend="egl")
    return _CTX


def available():
    """(True, GL_RENDERER string) if a headless llvmpipe context can be created, else (False, reason)."""
    try:
        renderer = _context().info["GL_RENDERER"]
    except Exception as exc:  # missing moderngl / libEGL / Mesa driver
        return False, f"{type(exc).__name__}: {exc}"
    if "llvmpipe" not in renderer:
        return False, f"renderer is not llvmpipe: {renderer}"
    return True, renderer


def float_target(ctx, width: int, height: int):
    """``(framebuffer, colour, depth)``: an unclamped float32 RGBA renderbuffer and a depth renderbuffer of
    ``width`` x ``height`` (release all three)."""
    color_rb = ctx.renderbuffer((width, height), components=4, dtype="f4")
    depth_rb = ctx.depth_renderbuffer((width, height))
    return ctx.framebuffer(color_attachments=[color_rb], depth_attachment=depth_rb), color_rb, depth_rb


class BoxResolve:
    """A supersampled target of ``k`` x the output size, resolved on llvmpipe by a box filter into the output
    (a fragment pass averaging each pixel's k x k texels, as ``ssaa = k``'s resolve), so the read-back is the
    output's size (release it).  ``fbo`` is the large target to draw into; :meth:`run` resolves it into ``out``."""

    def __init__(self, ctx, width: int, height: int, k: int):
        self.ctx, self.k = ctx, int(k)
        self.texture = ctx.texture((width * self.k, height * self.k), 4, dtype="f4")
        self.texture.filter = (ctx.NEAREST, ctx.NEAREST)
        self.depth = ctx.depth_renderbuffer((width * self.k, height * self.k))
        self.fbo = ctx.framebuffer(color_attachments=[self.texture], depth_attachment=self.depth)
        self.out, self.out_rb, self.out_depth = float_target(ctx, width, height)
        self.prog = ctx.program(vertex_shader=_RESOLVE_VERTEX, fragment_shader=_RESOLVE_FRAGMENT)
        self.prog["u_k"].value = self.k
        self.prog["u_samples"].value = 0
        self.vao = ctx.vertex_array(self.prog, [])

    def run(self) -> None:
        """The box filter of the large target into the output framebuffer (left bound)."""
        import moderngl

        depth_test = self.ctx.DEPTH_TEST
        self.out.use()
        self.ctx.disable(depth_test)
        self.texture.use(location=0)
        self.vao.render(moderngl.TRIANGLES, vertices=3)
        self.ctx.enable(depth_test)

    def release(self) -> None:
        for obj in (self.vao, self.prog, self.out, self.out_rb, self.out_depth, self.fbo, self.depth, self.texture):
            obj.release()


def mesh_vertex_array(ctx, prog, faces, **attributes):
    """``(vao, vbo, ibo)`` of a mesh: its per-vertex float arrays ``attributes`` (name: (V,) or (V, k)) interleaved
    in one float32 buffer, read by ``prog``'s inputs of those names (an array the program does not read is
    skipped as padding), and ``faces`` (F, 3) as a 32-bit index buffer (release all three)."""
    cols = [np.asarray(a, np.float32).reshape(len(a), -1) for a in attributes.values()]
    vbo = ctx.buffer(np.ascontiguousarray(np.hstack(cols)).tobytes())
    ibo = ctx.buffer(np.ascontiguousarray(faces, dtype=np.int32).tobytes())
    used = [name for name in attributes if name in prog]
    fmt = " ".join(f"{c.shape[1]}f" if name in used else f"{c.shape[1]}x4" for name, c in zip(attributes, cols))
    vao = ctx.vertex_array(prog, [(vbo, fmt, *used)], index_buffer=ibo, index_element_size=4)
    return vao, vbo, ibo


def _vec3(x):
    """Broadcast a scalar or 3-sequence to a tuple of 3 floats."""
    return tuple(float(c) for c in np.broadcast_to(np.asarray(x, np.float64), (3,)))


def render_llvmpipe(positions, normals, faces, *, view, proj, width, height,
                    light_pos, light_color, ambient, kd, ks, shininess,
                    repeats=5, read_back=True, interleave=None, resolve=1):
    """Render a mesh with llvmpipe and time it.

    positions, normals: (V,3) world-space positions and unit normals.
    faces: (F,3) vertex indices, counter-clockwise = front.
    view, proj: 4x4 row-major matrices, clip = proj @ view @ [p, 1].
    kd, ks: scalar or RGB; ambient, light_color, light_pos: 3 floats.

    One untimed warm-up frame is drawn, then ``repeats`` timed frames, each
    clear + draw + ``ctx.finish()`` (+ framebuffer readback if ``read_back``).
    ``interleave()``, if given, is called before each timed frame (a peer's own
    timed frame), so both renderers meet the same machine load.
    ``resolve = k > 1``: ``width`` x ``height`` are the samples, box-filtered by
    k x k on llvmpipe (:class:`BoxResolve`) into the image of ``width / k`` x
    ``height / k`` that each frame then reads back (supersampling's equal work).
    Returns (image float32 (H,W,3), row 0 at the top, stats dict).
    """
    ok, renderer = available()
    if not ok:
        raise RuntimeError(renderer)
    import moderngl
    ctx = _context()
    view = np.asarray(view, np.float64)
    mvp = np.asarray(proj, np.float64) @ view
    cam = np.linalg.inv(view)[:3, 3]
    width, height = int(width), int(height)

    prog = ctx.program(vertex_shader=_VERTEX_SHADER, fragment_shader=_FRAGMENT_SHADER)
    prog["u_mvp"].write(mvp.T.astype("f4").tobytes())  # GLSL is column-major
    prog["u_cam"].value = tuple(float(c) for c in cam)
    prog["u_light_pos"].value = _vec3(light_pos)
    prog["u_light_color"].value = _vec3(light_color)
    prog["u_ambient"].value = _vec3(ambient)
    prog["u_kd"].value = _vec3(kd)
    prog["u_ks"].value = _vec3(ks)
    prog["u_shininess"].value = float(shininess)

    k = int(resolve)
    if k > 1:
        box = BoxResolve(ctx, width // k, height // k, k)
        fbo, read_fbo, keep = box.fbo, box.out, [box]
    else:
        fbo, color_rb, depth_rb = float_target(ctx, width, height)
        read_fbo, keep = fbo, [fbo, depth_rb, color_rb]

    t0 = time.perf_counter()
    vao, vbo, ibo = mesh_vertex_array(ctx, prog, faces, in_pos=positions, in_nrm=normals)
    ctx.finish()
    upload_s = time.perf_counter() - t0

    out = np.empty((height // k, width // k, 3), np.float32)
    ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
    ctx.front_face = "ccw"
    ctx.cull_face = "back"

    def frame(read):
        fbo.use()
        fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        vao.render(moderngl.TRIANGLES)
        if k > 1:
            box.run()
        ctx.finish()
        t_draw = time.perf_counter()
        if read:
            read_fbo.read_into(out, components=3, dtype="f4")
        return t_draw

    try:
        frame(True)  # warm-up: shader JIT, first-touch of buffers
        total, noread = [], []
        for _ in range(int(repeats)):
            if interleave is not None:
                interleave()
            t0 = time.perf_counter()
            t_draw = frame(read_back)
            total.append(time.perf_counter() - t0)
            noread.append(t_draw - t0)
        if not read_back:
            frame(True)  # untimed, so the caller still gets the image
    finally:
        for obj in (vao, ibo, vbo, *keep, prog):
            obj.release()

    stats = {
        "median_s": statistics.median(total),
        "min_s": min(total),
        "median_noread_s": statistics.median(noread),
        "min_noread_s": min(noread),
        "times_s": total,
        "renderer": renderer,
        "upload_s": upload_s,
        "read_back": bool(read_back),
        "width": width,
        "height": height,
        "resolve": k,
        "n_faces": int(len(faces)),
        "LP_NUM_THREADS": os.environ.get("LP_NUM_THREADS"),
        "cpu_count": os.cpu_count(),
    }
    return np.ascontiguousarray(out[::-1]), stats  # GL rows are bottom-up


def _look_at(eye, target, up):
    """Row-major world->camera matrix (camera looks down -z)."""
    eye, target, up = (np.asarray(a, np.float64) for a in (eye, target, up))
    f = target - eye
    f /= np.linalg.norm(f)
    s = np.cross(f, up)
    s /= np.linalg.norm(s)
    u = np.cross(s, f)
    m = np.eye(4)
    m[0, :3], m[1, :3], m[2, :3] = s, u, -f
    m[:3, 3] = -m[:3, :3] @ eye
    return m


def _perspective(fovy_deg, aspect, near, far):
    """Row-major OpenGL perspective projection matrix."""
    t = 1.0 / np.tan(np.radians(fovy_deg) / 2.0)
    m = np.zeros((4, 4))
    m[0, 0], m[1, 1] = t / aspect, t
    m[2, 2], m[2, 3] = (far + near) / (near - far), 2.0 * far * near / (near - far)
    m[3, 2] = -1.0
    return m


if __name__ == "__main__":
    import trimesh
    from PIL import Image

    ok, info = available()
    print("available:", ok, info)
    print("LP_NUM_THREADS:", os.environ.get("LP_NUM_THREADS"), "cpu_count:", os.cpu_count())
    sphere = trimesh.creation.uv_sphere(radius=1.0, count=[88, 88])
    pos = sphere.vertices.astype(np.float32)
    nrm = (pos / np.linalg.norm(pos, axis=1, keepdims=True)).astype(np.float32)
    tri = sphere.faces.astype(np.int32)
    quad_pos = np.array([[-2, -2, 0], [2, -2, 0], [2, 2, 0], [-2, 2, 0]], np.float32)
    quad_nrm = np.tile(np.float32([0, 0, 1]), (4, 1))
    quad_tri = np.array([[0, 1, 2], [0, 2, 3]], np.int32)
    view = _look_at((0, 0, 3), (0, 0, 0), (0, 1, 0))
    shading = dict(light_pos=(-2, 2, 2), light_color=(12, 12, 12), ambient=(0.05, 0.05, 0.05),
                   kd=(0.8, 0.3, 0.2), ks=0.5, shininess=32.0)
    jobs = [("sphere", pos, nrm, tri, s) for s in (512, 1024, 2048)]
    jobs.append(("quad", quad_pos, quad_nrm, quad_tri, 2048))
    for name, p, n, f, size in jobs:
        img, st = render_llvmpipe(p, n, f, view=view, proj=_perspective(45, 1, 0.1, 100),
                                  width=size, height=size, repeats=15, **shading)
        print(f"{name:6s} F={len(f):6d} {size:4d}^2  median {st['median_s'] * 1e3:7.2f} ms  "
              f"min {st['min_s'] * 1e3:7.2f} ms  noread {st['median_noread_s'] * 1e3:7.2f} ms  "
              f"upload {st['upload_s'] * 1e3:6.2f} ms")
        if name == "sphere" and size == 512:
            png = (np.clip(img, 0, 1) ** (1 / 2.2) * 255 + 0.5).astype(np.uint8)
            Image.fromarray(png).save("/tmp/llvmpipe_demo.png")
            print("saved /tmp/llvmpipe_demo.png")
