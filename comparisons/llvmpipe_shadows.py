"""Speed peer for shadow maps: an adsref scene with one point or spot light, shadow-mapped in GLSL on Mesa's llvmpipe.

The context, mesh upload and float target are :mod:`llvmpipe_peer`'s (headless EGL, moderngl).  The scene is
adsref's (:class:`adsref.scene.model.Scene`: its camera, merged world mesh with per-vertex ka/kd/ks/shininess,
its light and ``[render.shadow_map]`` settings), drawn as an engine draws it:

- the maps, each a depth-only pass (no colour attachment, no culling: adsref draws every face too) into a
  24-bit depth texture: for a point light a ``GL_TEXTURE_CUBE_MAP`` depth texture of ``size``^2 faces, six
  passes, one per face attached as the framebuffer's depth (``glFramebufferTexture2D``, raw GL through
  ``eglGetProcAddress``: moderngl attaches no cube face); for a spot light one perspective ``size``^2 depth
  texture.  The map cameras are adsref's own (:class:`adsref.shadows.maps.LightMaps`' frames: the cube faces'
  axes in the renderer's camera frame, the spot's cone-fitted field of view), so the texel grids are the same;
  only near/far differ (a fixed-point depth buffer needs ``near`` well above adsref's ``far * 1e-10``:
  ``near = far / 500``);
- the main pass, per-fragment Phong (``colour = ka A + V f (kd D max(n.l, 0) + ks S max(r.v, 0)^s)``, the
  existing peer's shader, f = 1/r^2 times the spot's ``linear_angle`` falloff), where ``V`` is the map's
  hardware comparison (``samplerCubeShadow`` / ``sampler2DShadow``, ``GL_LEQUAL``, nearest texel) averaged over
  the ``pcf`` x ``pcf`` texels around the fragment's (clamped at a face's edges, as adsref clamps).

The comparison is adsref's (:mod:`adsref.shadows.maps`): a point at radial distance ``d = |P - L|`` is lit where
``d <= D + b``, ``D`` the radial depth at the texel centre's ray, ``b = tau (bias + slope_bias tan theta)``,
``tau = (2 tan(fov/2) / size) z`` the texel footprint at the point's forward distance ``z``.  The texture holds
window depth ``w(z_c)`` of the forward distance ``z_c = D / r_c`` (``r_c = |(u_c, v_c, 1)|`` of the texel
centre's image-plane point), so ``d <= D + b`` is ``w((d - b) / r_c) <= w(z_c)``: the reference the shader hands
the hardware.  What differs from adsref: the depth is the rasterizer's 24-bit window depth (interpolated at
the texel centre; its quantum is 1-3 % of a texel footprint at bench_shadows' 3-9 units from the light) where
adsref evaluates each texel's plane in float64 and keeps float32, and the lookups run in float32; engines
usually bias by a constant in depth units plus ``glPolygonOffset`` instead, which would not draw adsref's
shadow.

A frame: ``"none"`` (the unshadowed shader), ``"cold"`` (the map passes, then the shadowed main pass, as an
engine redraws its maps every frame) or ``"warm"`` (the main pass with the maps kept), each ending in
``ctx.finish()`` and the float32 framebuffer's read-back, as :func:`llvmpipe_peer.render_llvmpipe` times it.
"""

from __future__ import annotations

import ctypes
import math

import numpy as np

if __package__:                  # imported as comparisons.llvmpipe_shadows (the tests)
    from . import llvmpipe_peer as peer
else:                            # beside a script in comparisons/ (bench_shadows.py): the one llvmpipe_peer it imports
    import llvmpipe_peer as peer
from adsref.geometry.world import build_geometry
from adsref.lights.incident import in_frame
from adsref.pipeline.cameras import camera_frame
from adsref.scene.model import PointLight, Scene, SpotLight
from adsref.shadows.maps import LightMaps

NEAR_FRACTION = 1.0 / 500.0      # the GL projections' near = far * this (24-bit depth: see the module docstring)

_VERTEX = """
#version 330
uniform mat4 u_mvp;
in vec3 in_pos;
in vec3 in_nrm;
in vec3 in_ka;
in vec3 in_kd;
in vec3 in_ks;
in float in_shin;
out vec3 v_pos;
out vec3 v_nrm;
flat out vec3 v_ka;
flat out vec3 v_kd;
flat out vec3 v_ks;
flat out float v_shin;
void main() {
    v_pos = in_pos;
    v_nrm = in_nrm;
    v_ka = in_ka;
    v_kd = in_kd;
    v_ks = in_ks;
    v_shin = in_shin;
    gl_Position = u_mvp * vec4(in_pos, 1.0);
}
"""

_DEPTH_VERTEX = """
#version 330
uniform mat4 u_mvp;
in vec3 in_pos;
void main() { gl_Position = u_mvp * vec4(in_pos, 1.0); }
"""

_DEPTH_FRAGMENT = """
#version 330
void main() {}
"""

# MODE 0: no shadows, 1: cube map (point light), 2: one perspective map (spot light); SPOT: the cone's falloff
_FRAGMENT = """
uniform vec3 u_cam;
uniform vec3 u_light_pos;
uniform vec3 u_light_color;
uniform vec3 u_ambient;
uniform vec3 u_spot_axis;        // unit, world
uniform float u_inner;           // half-angles, radians
uniform float u_outer;
uniform mat3 u_axes;             // world -> the map's frame: cube: the camera frame's rotation; spot: right, up, fwd
uniform float u_half;            // tan(fov / 2) of the map's projection
uniform float u_size;            // texels per side
uniform float u_bias;
uniform float u_slope_bias;
uniform float u_normal_offset;
uniform int u_pcf;
uniform float u_m22;             // the map projection's depth row: ndc = -m22 + m23 / z
uniform float u_m23;
#if MODE == 1
uniform samplerCubeShadow u_map;
#elif MODE == 2
uniform sampler2DShadow u_map;
#endif
in vec3 v_pos;
in vec3 v_nrm;
flat in vec3 v_ka;
flat in vec3 v_kd;
flat in vec3 v_ks;
flat in float v_shin;
out vec4 f_color;

#if MODE != 0
// the map's coordinates of q = P - L: (u, v) on the image plane at forward distance 1 and z; face axis k (cube)
// and the sign s of the cube face's axis, chosen here where ``pick`` (else kept: adsref picks the face from the
// point before its normal offset and looks the offset point up in that face)
bool map_coords(vec3 q, bool pick, out vec2 uv, out float z, inout int k, inout float s) {
    vec3 a = u_axes * q;
#if MODE == 1
    vec3 aa = abs(a);
    if (pick) {
        k = (aa.x >= aa.y && aa.x >= aa.z) ? 0 : (aa.y >= aa.z ? 1 : 2);
        s = sign(a[k]);
    }
    z = s * a[k];
    uv = (k == 0 ? a.yz : (k == 1 ? a.xz : a.xy)) / z;
    return z > 0.0;
#else
    k = 2;
    s = 1.0;
    z = a.z;
    uv = a.xy / z;
    return z > 0.0 && all(greaterThanEqual(uv, vec2(-u_half))) && all(lessThan(uv, vec2(u_half)));
#endif
}

// adsref.shadows.maps: lit where d <= D + b, b = tau (bias + slope_bias tan theta), tau = 2 u_half / size * z
float visibility(vec3 P, vec3 n, vec3 l, float cos_nl) {
    vec2 uv; float z; float s = 1.0; int k = 2;
    map_coords(P - u_light_pos, true, uv, z, k, s);
    float tau = 2.0 * u_half / u_size * z;
    if (u_normal_offset > 0.0) P += n * (u_normal_offset * tau);
    vec3 q = P - u_light_pos;
    if (!map_coords(q, false, uv, z, k, s)) return 1.0;          // outside the map: lit
    float c = clamp(cos_nl, 1e-6, 1.0);
    float b = (u_bias + u_slope_bias * sqrt(1.0 - c * c) / c) * tau;
    float d = length(q);
    ivec2 ij = ivec2(floor((uv / u_half + 1.0) * 0.5 * u_size));
    int r = (u_pcf - 1) / 2;
    int last = int(u_size) - 1;
    float lit = 0.0;
    for (int di = -r; di <= r; ++di) {
        for (int dj = -r; dj <= r; ++dj) {
            ivec2 t = clamp(ij + ivec2(di, dj), ivec2(0), ivec2(last));
            vec2 centre = ((vec2(t) + 0.5) / u_size * 2.0 - 1.0) * u_half;    // the texel centre's (u, v)
            float zc = (d - b) / sqrt(1.0 + dot(centre, centre));           // forward distance of d - b on its ray
            float ref = 0.5 * (-u_m22 + u_m23 / zc) + 0.5;                  // its window depth
#if MODE == 1
            vec3 dir = k == 0 ? vec3(s, centre) : (k == 1 ? vec3(centre.x, s, centre.y) : vec3(centre, s));
            lit += texture(u_map, vec4(dir, ref));
#else
            lit += texture(u_map, vec3((vec2(t) + 0.5) / u_size, ref));
#endif
        }
    }
    return lit / float((2 * r + 1) * (2 * r + 1));
}
#endif

void main() {
    vec3 n = normalize(v_nrm);
    vec3 to_light = u_light_pos - v_pos;
    float f = 1.0 / dot(to_light, to_light);
    vec3 l = normalize(to_light);
#if SPOT
    float theta = atan(length(cross(u_spot_axis, l)), -dot(u_spot_axis, l));
    f *= theta <= u_inner ? 1.0 : (theta > u_outer ? 0.0 : clamp((u_outer - theta) / (u_outer - u_inner), 0.0, 1.0));
#endif
    vec3 v = normalize(u_cam - v_pos);
    float ndl = dot(n, l);
    vec3 c = v_ka * u_ambient;
    if (ndl > 0.0 && f > 0.0) {
        vec3 r = 2.0 * ndl * n - l;
        float spec = pow(max(dot(r, v), 0.0), v_shin);
        float V = 1.0;
#if MODE != 0
        V = visibility(v_pos, n, l, ndl);
#endif
        c += V * f * u_light_color * (v_kd * ndl + v_ks * spec);
    }
    f_color = vec4(c, 1.0);
}
"""

_GL_FRAMEBUFFER, _GL_DEPTH_ATTACHMENT, _GL_CUBE_POSITIVE_X = 0x8D40, 0x8D00, 0x8515
_GL_FRAMEBUFFER_COMPLETE, _GL_NONE = 0x8CD5, 0


def _gl(name: str, restype, *argtypes):
    """The current context's GL entry point ``name`` (through libEGL's ``eglGetProcAddress``)."""
    egl = ctypes.CDLL("libEGL.so.1")
    egl.eglGetProcAddress.restype = ctypes.c_void_p
    egl.eglGetProcAddress.argtypes = [ctypes.c_char_p]
    ptr = egl.eglGetProcAddress(name.encode())
    if not ptr:
        raise RuntimeError(f"no GL entry point {name}")
    return ctypes.CFUNCTYPE(restype, *argtypes)(ptr)


def _cube_face_framebuffers(ctx, cube) -> list:
    """Six depth-only framebuffers, each with one face of the depth cube texture ``cube`` as its depth attachment
    (GL's face order +x, -x, +y, -y, +z, -z), wrapped by moderngl (``detect_framebuffer``)."""
    gen = _gl("glGenFramebuffers", None, ctypes.c_int, ctypes.POINTER(ctypes.c_uint))
    bind = _gl("glBindFramebuffer", None, ctypes.c_uint, ctypes.c_uint)
    attach = _gl("glFramebufferTexture2D", None, ctypes.c_uint, ctypes.c_uint, ctypes.c_uint, ctypes.c_uint,
                 ctypes.c_int)
    draw_buffer = _gl("glDrawBuffer", None, ctypes.c_uint)
    read_buffer = _gl("glReadBuffer", None, ctypes.c_uint)
    status = _gl("glCheckFramebufferStatus", ctypes.c_uint, ctypes.c_uint)
    ids = (ctypes.c_uint * 6)()
    gen(6, ids)
    out = []
    for face in range(6):
        bind(_GL_FRAMEBUFFER, ids[face])
        attach(_GL_FRAMEBUFFER, _GL_DEPTH_ATTACHMENT, _GL_CUBE_POSITIVE_X + face, cube.glo, 0)
        draw_buffer(_GL_NONE)
        read_buffer(_GL_NONE)
        got = status(_GL_FRAMEBUFFER)
        if got != _GL_FRAMEBUFFER_COMPLETE:
            raise RuntimeError(f"cube face {face} framebuffer incomplete: {got:#x}")
        out.append(ctx.detect_framebuffer(ids[face]))
    bind(_GL_FRAMEBUFFER, 0)
    return out, ids


def _projection(half: float, near: float, far: float) -> np.ndarray:
    """Row-major square OpenGL perspective with ``tan(fov/2) = half``."""
    return peer._perspective(math.degrees(2.0 * math.atan(half)), 1.0, near, far)


def _check(scene: Scene) -> None:
    """The scenes this peer draws as adsref does: one point or spot light (f = 1/r^2, ``linear_angle`` falloff, no
    separate specular colour), Phong shading, no textures; raises ValueError otherwise."""
    if len(scene.lights) != 1 or not isinstance(scene.lights[0], (PointLight, SpotLight)):
        raise ValueError("the shadow peer draws one point or spot light")
    light = scene.lights[0]
    att = light.attenuation
    if not isinstance(att, (tuple, list)) or tuple(map(float, att)) != (0.0, 0.0, 1.0) or light.specular is not None:
        raise ValueError("the shadow peer's light is inverse-square with one colour")
    if isinstance(light, SpotLight) and light.falloff != "linear_angle":
        raise ValueError("the shadow peer's spot falloff is linear_angle")
    if scene.render.shading != "phong" or scene.render.ssaa != 1:
        raise ValueError("the shadow peer shades Phong, one sample a pixel")
    if any(o.material.texture for o in scene.objects):
        raise ValueError("the shadow peer draws no textures")


class ShadowPeer:
    """``scene`` (one point or spot light) on llvmpipe: ``frame(mode)`` draws one frame and returns its image
    (float32 (H, W, 3), row 0 at the top; the array is reused by the next frame).  Release with ``release()``."""

    def __init__(self, scene: Scene):
        ok, why = peer.available()
        if not ok:
            raise RuntimeError(why)
        _check(scene)
        import moderngl
        self.moderngl = moderngl
        ctx = self.ctx = peer._context()
        rs, light = scene.render, scene.lights[0]
        self.width, self.height, self.size = rs.width, rs.height, rs.shadow_map.size
        self.cube = not isinstance(light, SpotLight)
        geo = build_geometry(scene)
        frame = camera_frame(scene.camera, rs.width, rs.height, geo.bounds)
        rotation = frame.view[:3, :3]
        # adsref's maps of this light (shadows.visibility.ShadowCaster): the mesh and light in the camera's frame
        framed = (geo.vertices - frame.eye) @ rotation.T
        bounds = ((framed.min(axis=0) + framed.max(axis=0)) / 2, float(geo.bounds[1]))
        lmaps = LightMaps(in_frame(light, rotation, frame.eye), framed, geo.faces, bounds, self.size)
        frames = [m.frame for m in lmaps.maps]
        to_frame = np.eye(4)
        to_frame[:3, :3], to_frame[:3, 3] = rotation, -rotation @ frame.eye
        far = max(f.far for f in frames)
        proj = _projection(frames[0].half_h, far * NEAR_FRACTION, far)
        self.map_mvps = [proj @ f.view @ to_frame for f in frames]          # world -> each map's clip space
        cam_proj = _projection(frame.half_h, frame.far * NEAR_FRACTION, frame.far)
        cam_proj[0, 0] = 1.0 / (frame.half_h * frame.aspect)
        mvp = cam_proj @ frame.view

        attrs = dict(in_pos=geo.vertices, in_nrm=geo.normals, in_ka=geo.ka, in_kd=geo.kd, in_ks=geo.ks,
                     in_shin=geo.shininess)
        spot = isinstance(light, SpotLight)
        self.programs, self.vaos, self._release = {}, {}, []
        for mode, code in (("none", 0), ("map", 1 if self.cube else 2)):
            head = f"#version 330\n#define MODE {code}\n#define SPOT {int(spot)}\n"
            prog = ctx.program(vertex_shader=_VERTEX, fragment_shader=head + _FRAGMENT)
            self._uniforms(prog, mvp=mvp, u_cam=frame.eye, u_light_pos=light.position, u_light_color=light.color,
                           u_ambient=scene.ambient)
            if spot:
                axis = np.asarray(light.direction, np.float64)
                self._uniforms(prog, u_spot_axis=axis / np.linalg.norm(axis), u_inner=math.radians(light.inner),
                               u_outer=math.radians(light.outer))
            if code:
                sm = rs.shadow_map
                # world -> map axes: the cube faces' common frame is the camera frame's rotation (face axes are
                # its signed unit vectors); the spot map's rows are its right, up and forward, back in world
                f0 = frames[0]
                axes = rotation if self.cube else np.stack([f0.right, f0.up, f0.forward]) @ rotation
                self._uniforms(prog, u_axes=axes, u_half=frames[0].half_h, u_size=float(self.size),
                               u_bias=sm.bias, u_slope_bias=sm.slope_bias, u_normal_offset=sm.normal_offset,
                               u_m22=proj[2, 2], u_m23=proj[2, 3])
                prog["u_pcf"].value = int(sm.pcf)
            self.programs[mode] = prog
            self.vaos[mode] = peer.mesh_vertex_array(ctx, prog, geo.faces, **attrs)
            self._release += [*self.vaos[mode], prog]
        self.depth_prog = ctx.program(vertex_shader=_DEPTH_VERTEX, fragment_shader=_DEPTH_FRAGMENT)
        self.depth_vao = peer.mesh_vertex_array(ctx, self.depth_prog, geo.faces, in_pos=geo.vertices)
        self._release += [*self.depth_vao, self.depth_prog]
        self.mvp_bytes = [m.T.astype("f4").tobytes() for m in self.map_mvps]

        if self.cube:
            self.texture = ctx.depth_texture_cube((self.size, self.size))
            self.map_fbos, self._fbo_ids = _cube_face_framebuffers(ctx, self.texture)
        else:
            self.texture = ctx.depth_texture((self.size, self.size))
            self.map_fbos = [ctx.framebuffer(depth_attachment=self.texture)]
            self._release.append(self.map_fbos[0])
        self.texture.compare_func = "<="
        self.texture.filter = (moderngl.NEAREST, moderngl.NEAREST)
        self._release.append(self.texture)
        self.programs["map"]["u_map"].value = 0
        self.fbo, *targets = peer.float_target(ctx, self.width, self.height)
        self._release += [self.fbo, *targets]
        self.out = np.empty((self.height, self.width, 3), np.float32)
        self.drawn = False

    @staticmethod
    def _uniforms(prog, mvp=None, **values) -> None:
        if mvp is not None:
            prog["u_mvp"].write(np.asarray(mvp, np.float64).T.astype("f4").tobytes())   # GLSL is column-major
        for name, v in values.items():
            a = np.asarray(v, np.float64)
            prog[name].write(a.T.astype("f4").tobytes()) if a.ndim == 2 else \
                setattr(prog[name], "value", tuple(float(c) for c in a) if a.ndim else float(a))

    def draw_maps(self) -> None:
        """The depth-only passes: the cube's six faces, or the spot's one map."""
        mgl, ctx = self.moderngl, self.ctx
        ctx.enable(mgl.DEPTH_TEST)
        ctx.disable(mgl.CULL_FACE)
        for fbo, mvp in zip(self.map_fbos, self.mvp_bytes):
            fbo.use()
            ctx.viewport = (0, 0, self.size, self.size)
            fbo.clear(depth=1.0)
            self.depth_prog["u_mvp"].write(mvp)
            self.depth_vao[0].render(mgl.TRIANGLES)
        self.drawn = True

    def frame(self, mode: str) -> np.ndarray:
        """One frame: ``"none"`` (no shadows), ``"cold"`` (maps drawn, then looked up) or ``"warm"`` (maps kept),
        finished and read back."""
        mgl, ctx = self.moderngl, self.ctx
        if mode == "cold" or (mode == "warm" and not self.drawn):
            self.draw_maps()
        ctx.enable(mgl.DEPTH_TEST | mgl.CULL_FACE)
        ctx.front_face, ctx.cull_face = "ccw", "back"
        self.fbo.use()
        ctx.viewport = (0, 0, self.width, self.height)
        self.fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
        if mode != "none":
            self.texture.use(location=0)
        self.vaos["none" if mode == "none" else "map"][0].render(mgl.TRIANGLES)
        ctx.finish()
        self.fbo.read_into(self.out, components=3, dtype="f4")
        return self.out[::-1]                             # GL rows are bottom-up

    def release(self) -> None:
        if self.cube:
            for fbo in self.map_fbos:
                fbo.release()
            _gl("glDeleteFramebuffers", None, ctypes.c_int, ctypes.POINTER(ctypes.c_uint))(6, self._fbo_ids)
        for obj in self._release:
            obj.release()
        self._release = []


def shadow_agreement(ads_map, ads_none, gl_map: np.ndarray, gl_none: np.ndarray) -> tuple[float, int, int, float]:
    """``(median relative difference, pixels whose shadow state differs, pixels compared, adsref's shadowed
    share)`` of adsref's shadow-mapped render ``ads_map`` (a RenderResult; ``ads_none`` its unshadowed one) and the
    peer's images ``gl_map``/``gl_none``, over the pixels both cover: ``|a - g|_1 / |g|_1`` per pixel, and the
    pixels whose state differs, a pixel being in shadow where its shadowed image keeps under half of its
    unshadowed one (the direct light removed: ambient is a few % here)."""
    a, an = np.asarray(ads_map.rgb, np.float64), np.asarray(ads_none.rgb, np.float64)
    g, gn = np.asarray(gl_map, np.float64), np.asarray(gl_none, np.float64)
    m = ads_map.mask & (gn.sum(-1) > 1e-3)
    if not m.any():
        return float("nan"), 0, 0, float("nan")
    rel = float(np.median(np.abs(a[m] - g[m]).sum(-1) / np.maximum(g[m].sum(-1), 1e-12)))
    shade_a = a[m].sum(-1) < 0.5 * an[m].sum(-1)
    shade_g = g[m].sum(-1) < 0.5 * gn[m].sum(-1)
    return rel, int(np.count_nonzero(shade_a != shade_g)), int(m.sum()), float(np.mean(shade_a))
