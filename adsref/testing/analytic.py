"""Independent closed-form references for the tests and the stability catalogue.

Written from the equations of the ADS model and its camera (the lecture's, as the README states them), in
plain (N, 3) numpy, deliberately sharing no code with the rest of ``adsref``
(this module imports numpy only): camera rays through pixel centres, ray/plane
and ray/sphere intersections, and the ADS formula itself.
"""

from __future__ import annotations

import math

import numpy as np


def unit(v):
    v = np.asarray(v, dtype=np.float64)
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def camera_rays(position, target, up, fov_deg, W, H, ortho_height=None):
    """Rays through pixel centres: x_ndc = 2(j+0.5)/W - 1, y_ndc = 1 - 2(i+0.5)/H; returns origins, unit dirs (H, W, 3)."""
    eye = np.asarray(position, float)
    f = unit(np.asarray(target, float) - eye)
    s = unit(np.cross(f, up))
    u = np.cross(s, f)
    j, i = np.meshgrid(np.arange(W), np.arange(H))
    x = 2 * (j + 0.5) / W - 1
    y = 1 - 2 * (i + 0.5) / H
    aspect = W / H
    if ortho_height is None:
        t = math.tan(math.radians(fov_deg) / 2)
        d = unit(x[..., None] * t * aspect * s + y[..., None] * t * u + f)
        o = np.broadcast_to(eye, d.shape)
    else:
        hh = ortho_height / 2
        o = eye + x[..., None] * hh * aspect * s + y[..., None] * hh * u
        d = np.broadcast_to(f, o.shape)
    return o, d


def hit_plane_y0(o, d):
    """Intersection with the plane y = 0: (points, t)."""
    t = -o[..., 1] / d[..., 1]
    return o + t[..., None] * d, t


def hit_sphere(o, d, centre, radius):
    """First intersection with a sphere; NaN where missed. Returns (points, hit mask)."""
    oc = o - centre
    b = np.sum(oc * d, -1)
    c = np.sum(oc * oc, -1) - radius**2
    disc = b * b - c
    hit = disc > 0
    t = -b - np.sqrt(np.where(hit, disc, 0))
    P = o + t[..., None] * d
    return P, hit & (t > 0)


def spot_reference(theta_deg, inner, outer, falloff, exponent=1.0):
    """Spot factor straight from the ADS model's spot formula (theta, inner, outer in degrees)."""
    th = np.asarray(theta_deg, float)
    if inner == outer:
        return (th <= inner).astype(float)
    ci, co, ct = math.cos(math.radians(inner)), math.cos(math.radians(outer)), np.cos(np.radians(th))
    if falloff == "linear_angle":
        mid = (outer - th) / (outer - inner)
    else:
        ratio = np.clip((ct - co) / (ci - co), 0, 1)
        mid = {"linear_cosine": ratio, "smoothstep": ratio * ratio * (3 - 2 * ratio),
               "d3d9": ratio**exponent}[falloff]
    return np.where(th <= inner, 1.0, np.where(th > outer, 0.0, mid))


def ads_reference(P, n, eye, ka, kd, ks, p, A, lights, model="phong"):
    """The ADS colour of the model at points P (N,3) with normals n; returns (ambient, diffuse, specular).

    ``lights`` are dicts with the scene-file keys.  ``eye`` may be a (3,) position
    or, for an orthographic camera, ``("dir", view_direction)``.
    """
    P = np.asarray(P, float)
    n = unit(n)
    if isinstance(eye, tuple):
        v = np.broadcast_to(-unit(eye[1]), P.shape)
    else:
        v = unit(np.asarray(eye, float) - P)
    amb = np.broadcast_to(np.asarray(ka) * np.asarray(A), P.shape).astype(float)
    dif = np.zeros_like(P)
    spe = np.zeros_like(P)
    for L in lights:
        kind = L["type"]
        D = np.asarray(L.get("color", [1, 1, 1]), float)
        S = np.asarray(L.get("specular", D), float)
        if kind == "rectangle":
            F, g = rectangle_quadrature(P, n, L["center"], L["edge1"], L["edge2"])
            dif += F[:, None] * D
            f = np.linalg.norm(g, axis=-1)
            l = g / np.maximum(f, 1e-300)[:, None]
            ndl = np.sum(n * l, -1)
            spe += f[:, None] * _spec(n, l, v, ndl, p, model)[:, None] * S
            continue
        if kind in ("directional", "area"):
            l = np.broadcast_to(-unit(L["direction"]), P.shape)
            f = np.ones(len(P))
            if kind == "area":
                c = np.asarray(L["center"], float)
                e1 = np.asarray(L["edge1"], float)
                e2 = np.asarray(L["edge2"], float)
                nr = np.cross(e1, e2)
                t = ((c - P) @ nr) / (l @ nr)
                Q = P + t[:, None] * l - c
                # e1, e2 orthogonal in the tests: coordinates by projection
                a = Q @ e1 / (e1 @ e1)
                b = Q @ e2 / (e2 @ e2)
                f = ((t > 0) & (np.abs(a) <= 0.5) & (np.abs(b) <= 0.5)).astype(float)
        else:
            to = np.asarray(L["position"], float) - P
            r = np.linalg.norm(to, axis=-1)
            l = to / r[:, None]
            a0, a1, a2 = L.get("attenuation", [0, 0, 1])
            f = 1.0 / (a0 + a1 * r + a2 * r * r)
            if kind == "spot":
                axis = unit(L["direction"])
                cos_t = np.clip(np.sum(-l * axis, -1), -1, 1)
                theta = np.degrees(np.arccos(cos_t))
                f = f * spot_reference(theta, L.get("inner", 20), L.get("outer", 30),
                                       L.get("falloff", "linear_angle"), L.get("exponent", 1.0))
        ndl = np.sum(n * l, -1)
        dif += f[:, None] * np.maximum(ndl, 0)[:, None] * D
        spe += f[:, None] * _spec(n, l, v, ndl, p, model)[:, None] * S
    return amb, dif * np.asarray(kd), spe * np.asarray(ks)


def _spec(n, l, v, ndl, p, model):
    if model.startswith("phong"):
        r_ = 2 * ndl[:, None] * n - l
        base = np.maximum(np.sum(r_ * v, -1), 0)
    else:
        h = unit(l + v)
        base = np.maximum(np.sum(n * h, -1), 0)
    spec = np.where(ndl > 0, base**p, 0.0)
    # energy-normalized lobes: BRDF ks (p+2)/(2 pi) (r.v)^p [Lafortune & Willems 1994] or ks (p+8)/(8 pi) (n.h)^p
    # [Real-Time Rendering 3rd ed. eq. 7.49] times E cos(theta_l) with E = pi I
    if model == "phong_normalized":
        spec = spec * (p + 2) / (2 * np.pi) * np.pi * np.maximum(ndl, 0)
    elif model == "blinn_normalized":
        spec = spec * (p + 8) / (8 * np.pi) * np.pi * np.maximum(ndl, 0)
    return spec


def rectangle_quadrature(P, n, center, edge1, edge2, nodes=32, rule="gauss"):
    """Form factor F and form-factor vector g of a one-sided Lambertian rectangle, by quadrature over its area.

    ``F = int max(cos t, 0) cos t' / (pi r^2) dA`` and ``g = int w cos t' / (pi r^2) dA`` (w the unit vector to
    the area element, t' its angle at the emitter, counted only on the emitting side edge1 x edge2): the
    definition of the differential form factor (e.g. Cohen & Wallace, *Radiosity and Realistic Image
    Synthesis*, eq. 4.3), not Lambert's closed form.  ``rule = "gauss"`` (Gauss-Legendre, for smooth
    integrands) or ``"midpoint"`` (for receivers whose horizon cuts the rectangle).
    """
    c, e1, e2 = (np.asarray(x, float) for x in (center, edge1, edge2))
    if rule == "gauss":
        x, w = np.polynomial.legendre.leggauss(nodes)
        x, w = x / 2, w / 2
    else:
        x = (np.arange(nodes) + 0.5) / nodes - 0.5
        w = np.full(nodes, 1.0 / nodes)
    a, b = np.meshgrid(x, x, indexing="ij")
    wt = (w[:, None] * w[None, :]).ravel() * np.linalg.norm(np.cross(e1, e2))
    Q = c + a.ravel()[:, None] * e1 + b.ravel()[:, None] * e2          # (M, 3)
    ne = unit(np.cross(e1, e2))
    F = np.zeros(len(P))
    g = np.zeros((len(P), 3))
    step = max(1, 2_000_000 // len(Q))
    for s in range(0, len(P), step):
        d = Q[None] - P[s:s + step, None]                              # (k, M, 3)
        r2 = np.sum(d * d, -1)
        wdir = d / np.sqrt(r2)[..., None]
        cos_e = np.maximum(-np.sum(wdir * ne, -1), 0)                 # emits towards +ne only
        k = cos_e / (np.pi * r2) * wt
        F[s:s + step] = np.sum(np.maximum(np.sum(wdir * n[s:s + step, None], -1), 0) * k, -1)
        g[s:s + step] = np.sum(wdir * k[..., None], 1)
    return F, g
