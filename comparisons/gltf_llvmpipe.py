"""End to end, as a user validating a renderer would: a bundled glTF scene rendered by Mesa's llvmpipe, checked.

A small GLSL renderer (OpenGL 3.3 through moderngl on a headless EGL context, as in ``llvmpipe_peer.py``) draws
the bundled ``adsref/data/gltf/*.glb`` with the KHR_lights_punctual recommended formulas written into its fragment shader
(KhronosGroup/glTF extensions/2.0/Khronos/KHR_lights_punctual/README.md): the range window
``max(min(1 - (d/range)^4, 1), 0) / d^2`` (inverse square without range), the spot ramp
``saturate(cd scale + offset)^2`` with ``scale = 1/max(0.001, cos inner - cos outer)``, a light's colour
``color x intensity`` along the node's -Z; the classic ADS sum (Phong specular with ``extras.adsref``'s ks and
shininess).  It reads the file itself (trimesh's scene graph for the meshes, pygltflib for the lights, the camera
and the materials), independently of adsref's importer.

Then ``adsref check`` holds each image against adsref's reference (it passes), and against adsref with
``--lights threejs`` (three.js squares the range window and uses a smoothstep cone): the measured difference.

Needs ``pip install -e '.[bench]'`` (moderngl) and Mesa's EGL (see llvmpipe_peer.py).
Run: ``python comparisons/gltf_llvmpipe.py [--out DIR]``.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
from pathlib import Path

import numpy as np

import llvmpipe_peer as peer
from adsref.scene import bundled

SCENES = ("directional", "point_lights", "spot")
MAXL = 8

_VERTEX = """
#version 330
uniform mat4 u_mvp;
in vec3 in_pos;
in vec3 in_nrm;
out vec3 v_pos;
out vec3 v_nrm;
void main() { v_pos = in_pos; v_nrm = in_nrm; gl_Position = u_mvp * vec4(in_pos, 1.0); }
"""

_FRAGMENT = """
#version 330
#define MAXL 8
uniform int u_n;
uniform int u_type[MAXL];          // 0 directional, 1 point, 2 spot
uniform vec3 u_pos[MAXL];
uniform vec3 u_dir[MAXL];          // the node's -Z: where the light travels / the spot axis
uniform vec3 u_col[MAXL];          // color * intensity
uniform float u_range[MAXL];       // 0: no range
uniform float u_scale[MAXL];
uniform float u_offset[MAXL];
uniform vec3 u_ka, u_kd, u_ks, u_ambient, u_cam;
uniform float u_shininess;
in vec3 v_pos;
in vec3 v_nrm;
out vec4 f_color;
// KHR_lights_punctual README, "Range Property": the recommended window, inverse square without range
float range_attenuation(float d, float range) {
    if (range <= 0.0) return 1.0 / (d * d);
    return max(min(1.0 - pow(d / range, 4.0), 1.0), 0.0) / (d * d);
}
void main() {
    vec3 n = normalize(v_nrm);
    vec3 v = normalize(u_cam - v_pos);
    vec3 c = u_ka * u_ambient;
    for (int i = 0; i < u_n; ++i) {
        vec3 l;
        float f = 1.0;
        if (u_type[i] == 0) {
            l = -u_dir[i];
        } else {
            vec3 t = u_pos[i] - v_pos;
            float d = length(t);
            l = t / d;
            f = range_attenuation(d, u_range[i]);
            if (u_type[i] == 2) {   // README "Inner and Outer Cone Angles": the squared ramp
                float cd = dot(u_dir[i], -l);
                float a = clamp(cd * u_scale[i] + u_offset[i], 0.0, 1.0);
                f *= a * a;
            }
        }
        float ndl = dot(n, l);
        if (ndl > 0.0) {
            vec3 r = 2.0 * ndl * n - l;
            float s = pow(max(dot(r, v), 0.0), u_shininess);
            c += f * u_col[i] * (u_kd * ndl + u_ks * s);
        }
    }
    f_color = vec4(c, 1.0);
}
"""


def read_gltf(path: Path):
    """Meshes (world positions, normals, faces, material) via trimesh's graph; lights and camera via pygltflib."""
    import pygltflib
    import trimesh

    doc = pygltflib.GLTF2().load(str(path))
    scene = trimesh.load(str(path), force="scene", process=False)
    mesh_index = {m.name: i for i, m in enumerate(doc.meshes)}
    meshes = []
    for node in scene.graph.nodes_geometry:
        T, gname = scene.graph[node]
        g = scene.geometry[gname]
        v = np.c_[g.vertices, np.ones(len(g.vertices))] @ T.T
        nrm = np.asarray(g.vertex_normals) @ np.linalg.inv(T[:3, :3])
        mat = doc.materials[doc.meshes[mesh_index[gname]].primitives[0].material]
        extras = (mat.extras or {}).get("adsref", {})
        kd = np.array(mat.pbrMetallicRoughness.baseColorFactor[:3])
        meshes.append(dict(v=v[:, :3], n=nrm / np.linalg.norm(nrm, axis=1, keepdims=True), f=np.asarray(g.faces),
                           kd=kd, ks=np.array(extras.get("specular", [0, 0, 0]), float),
                           shininess=float(extras.get("shininess", 32.0))))
    world = _node_matrices(doc)
    lights = []
    defs = doc.extensions["KHR_lights_punctual"]["lights"]
    cam = None
    for i, node in enumerate(doc.nodes):
        if node.camera is not None and cam is None:
            cam = (world[i], doc.cameras[node.camera].perspective)
        ext = (node.extensions or {}).get("KHR_lights_punctual")
        if ext is None:
            continue
        L = defs[ext["light"]]
        M = world[i]
        axis = -M[:3, 2] / np.linalg.norm(M[:3, 2])
        spot = L.get("spot", {})
        ci, co = math.cos(spot.get("innerConeAngle", 0.0)), math.cos(spot.get("outerConeAngle", math.pi / 4))
        scale = 1.0 / max(0.001, ci - co)
        lights.append(dict(type={"directional": 0, "point": 1, "spot": 2}[L["type"]], pos=M[:3, 3], dir=axis,
                           col=np.array(L.get("color", [1, 1, 1])) * L.get("intensity", 1.0),
                           range=L.get("range", 0.0), scale=scale, offset=-co * scale))
    return meshes, lights, cam


def _node_matrices(doc) -> dict[int, np.ndarray]:
    """World matrices by walking the default scene (glTF 2.0 section 3.5.3: T * R * S, or ``matrix``)."""
    import trimesh

    out = {}
    stack = [(n, np.eye(4)) for n in doc.scenes[doc.scene or 0].nodes]
    while stack:
        i, parent = stack.pop()
        node = doc.nodes[i]
        if node.matrix:
            local = np.array(node.matrix).reshape(4, 4).T
        else:
            q = node.rotation or [0, 0, 0, 1]
            local = trimesh.transformations.quaternion_matrix([q[3], q[0], q[1], q[2]])
            local[:3, :3] = local[:3, :3] @ np.diag(node.scale or [1, 1, 1])
            local[:3, 3] = node.translation or [0, 0, 0]
        out[i] = parent @ local
        stack += [(c, out[i]) for c in node.children or []]
    return out


def render_llvmpipe(path: Path, width: int, height: int) -> np.ndarray:
    """The scene drawn by llvmpipe into a float32 framebuffer; rows top first."""
    import moderngl

    meshes, lights, (C, persp) = read_gltf(path)
    ctx = peer._context()
    prog = ctx.program(vertex_shader=_VERTEX, fragment_shader=_FRAGMENT)
    eye = C[:3, 3]
    view = peer._look_at(eye, eye - C[:3, 2], C[:3, 1])
    proj = peer._perspective(math.degrees(persp.yfov), width / height, persp.znear, persp.zfar)
    prog["u_mvp"].write((proj @ view).T.astype("f4").tobytes())
    prog["u_cam"].value = tuple(eye)
    prog["u_n"].value = len(lights)
    pad = lambda key, fill: [x[key] for x in lights] + [fill] * (MAXL - len(lights))  # noqa: E731
    prog["u_type"].value = pad("type", 0)
    for name, key in (("u_pos", "pos"), ("u_dir", "dir"), ("u_col", "col")):
        prog[name].value = [tuple(map(float, x)) for x in pad(key, np.zeros(3))]
    for name, key in (("u_range", "range"), ("u_scale", "scale"), ("u_offset", "offset")):
        prog[name].value = [float(x) for x in pad(key, 0.0)]
    prog["u_ambient"].value = (0.0, 0.0, 0.0)
    color = ctx.renderbuffer((width, height), components=4, dtype="f4")
    depth = ctx.depth_renderbuffer((width, height))
    fbo = ctx.framebuffer(color_attachments=[color], depth_attachment=depth)
    fbo.use()
    ctx.enable(moderngl.DEPTH_TEST | moderngl.CULL_FACE)
    fbo.clear(0.0, 0.0, 0.0, 1.0, depth=1.0)
    for m in meshes:
        prog["u_ka"].value, prog["u_kd"].value = tuple(m["kd"]), tuple(m["kd"])   # ka = kd, as adsref imports
        prog["u_ks"].value, prog["u_shininess"].value = tuple(m["ks"]), m["shininess"]
        vbo = ctx.buffer(np.hstack([m["v"], m["n"]]).astype("f4").tobytes())
        ibo = ctx.buffer(m["f"].astype("i4").tobytes())
        vao = ctx.vertex_array(prog, [(vbo, "3f 3f", "in_pos", "in_nrm")], index_buffer=ibo, index_element_size=4)
        vao.render(moderngl.TRIANGLES)
        vao.release(), vbo.release(), ibo.release()
    out = np.empty((height, width, 3), np.float32)
    fbo.read_into(out, components=3, dtype="f4")
    for obj in (fbo, depth, color, prog):
        obj.release()
    return np.ascontiguousarray(out[::-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="out/gltf_llvmpipe", help="where the llvmpipe images go")
    args = ap.parse_args()
    ok, why = peer.available()
    if not ok:
        print(f"llvmpipe not available: {why}", file=sys.stderr)
        return 1
    import adsref
    from adsref.report.images import write_image

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    print(f"renderer: {why}")
    for name in SCENES:
        glb = bundled.path(name)
        rs = adsref.load_scene(glb).render
        image = out / f"{name}_llvmpipe.exr"
        write_image(image, render_llvmpipe(glb, rs.width, rs.height))
        for lights in ("gltf", "threejs"):
            cmd = [sys.executable, "-m", "adsref.cli", "check", str(image), "--scene", str(glb), "--lights", lights,
                   "--mask", "interior", "--metric", "rmse", "--tol", "1e-4", "--median", "1e-5", "--p99", "1e-4"]
            res = subprocess.run(cmd, capture_output=True, text=True)
            print(f"\n{name}.glb, adsref --lights {lights}: exit {res.returncode}\n{res.stdout.strip()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
