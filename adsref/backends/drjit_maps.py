"""Shadow-map lookups on the drjit kernel: the texels, depth comparisons and PCF of :mod:`adsref.shadows.maps` in one
pass over the samples, gathering from depth images drawn and evaluated on drjit.

The numpy reference is :meth:`adsref.shadows.maps.LightMaps.visibility`; every step here is its float64
arithmetic, operation by operation (scalars opaque, so that nothing is folded or reordered):

1. the unit vectors to the light (:func:`adsref.shadows.visibility.unit_to_light`: the direction of the light's
   ``shadow_segment``, the same function recorded here), the map of each point (a cube
   face: the largest ``|q|`` component of ``q = P - position``, first on ties, as ``np.argmax``), its coordinates
   along the map's axes, the normal offset, the texel ``(I, J)``, the depth ``d`` and the bias
   ``b = tau (bias + slope_bias sqrt(1 - cos^2) / cos)`` (:func:`adsref.shadows.maps.project`);
2. per map, the rectangle of texels the points' ``pcf x pcf`` kernels reach (one small read-back), drawn where the
   map has not drawn it yet (:func:`adsref.backends.drjit_depth.rectangle`: the same visibility buffer as numpy's,
   clipped to the rectangle's columns) and its depths evaluated at once, as
   :meth:`adsref.shadows.maps.DepthMap._evaluate` evaluates them (``t = k / (a sx + b sy + c) |(sx, sy, 1)|`` or
   ``k + a sx + b sy``, rounded to float32; ``inf`` where no triangle or not ahead), kept on the map for later
   renders (a sweep over bias and PCF, or the next frame of the same scene);
3. ``V = sum d <= D + b / pcf^2`` over the kernel's texels (clamped at the map's edges), gathered from the
   rectangles (:func:`adsref.shadows.maps.percentage_closer`).

So ``V`` is numpy's bit for bit (tests/test_phong_kernel.py: the images agree; tests/test_shadow_depth.py: the
rectangles' depths are the whole maps').
"""

from __future__ import annotations

import numpy as np

from adsref.backends import drjit_depth
from adsref.backends.drjit_raster import floor_divide
from adsref.lights.types import module_for
from adsref.pipeline.cameras import image_plane_maps
from adsref.scene.model import ShadowMapSettings
from adsref.shadows.maps import DepthMap, LightMaps, coverage


def _dot(a, b):
    """``a . b`` in numpy's order (:func:`adsref.geometry.vectors.dot`): ``(a0 b0 + a1 b1) + a2 b2``."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def visibility(ops, maps: LightMaps, light, P, n, settings: ShadowMapSettings):
    """``V`` (Float64, in [0, 1]) of points ``P`` (three Float64) with normals ``n`` (three Float64) from the
    light's maps ``maps``: :meth:`LightMaps.visibility`'s values (``ops``: the kernel's
    :class:`adsref.backends.arrays.DrjitArrays`)."""
    dr, L = ops.dr, ops.L
    D = L.Float64
    f = lambda v: dr.opaque(D, float(v))                                 # noqa: E731
    m = dr.width(P[0])
    l, _ = module_for(light).shadow_segment(ops, light, P)   # numpy's unit_to_light, recorded
    fr, size = maps.maps[0].frame, maps.maps[0].size    # a cube's faces share eye, window and projection
    if maps.cube:
        pos = maps.position
        q = [p - f(c) for p, c in zip(P, pos)]
        aq = [dr.abs(c) for c in q]
        first = (aq[0] >= aq[1]) & (aq[0] >= aq[2])
        second = ~first & (aq[1] >= aq[2])
        axis = dr.select(first, 0, dr.select(second, 1, 2))
        along = dr.select(first, q[0], dr.select(second, q[1], q[2]))
        face = L.UInt32(2 * axis + dr.select(along < 0, 1, 0))
        comp, sign = maps._components                    # (3 axes, 6 faces): the component and its sign
        picks = [dr.gather(L.UInt32, L.UInt32(comp[a].astype(np.uint32)), face) for a in range(3)]
        signs = [dr.gather(D, D(sign[a].astype(np.float64)), face) for a in range(3)]

        def coordinates(q):
            return tuple(signs[a] * dr.select(picks[a] == 0, q[0], dr.select(picks[a] == 1, q[1], q[2]))
                         for a in range(3))
    else:
        face = dr.zeros(L.UInt32, m)
        axes = [[f(c) for c in v] for v in (fr.right, fr.up, fr.forward)]

        def coordinates(q):
            return tuple(_dot(v, q) for v in axes)

    # adsref.shadows.maps.project, operation by operation
    (ax, bx), (ay, by) = image_plane_maps(fr)
    texel = 2.0 * fr.half_h / size
    eye = [f(c) for c in fr.eye]
    q = [p - e for p, e in zip(P, eye)]
    x, y, z = coordinates(q)
    tau = f(texel) * dr.abs(z) if fr.perspective else dr.full(D, texel, m)
    if settings.normal_offset > 0:
        off = f(settings.normal_offset) * tau
        q = [(p + c * off) - e for p, c, e in zip(P, n, eye)]
        x, y, z = coordinates(q)
    X, Y = (x / z, y / z) if fr.perspective else (x, y)
    X = (X - f(bx)) / f(ax)
    Y = (Y - f(by)) / f(ay)
    inside = (X >= 0) & (X < size) & (Y >= 0) & (Y < size)
    if fr.perspective:
        inside &= z > 0
    cos = dr.minimum(dr.maximum(_dot(n, l), 1e-6), 1.0)
    bias = (dr.sqrt(1.0 - cos * cos) * f(settings.slope_bias) / cos + f(settings.bias)) * tau
    d = dr.sqrt(_dot(q, q)) if fr.perspective else z
    I = L.Int32(dr.floor(dr.select(inside, Y, 0.0)))
    J = L.Int32(dr.floor(dr.select(inside, X, 0.0)))
    # not evaluated: the rectangles' kernel and the lookups' each form them from the samples again (cheaper than
    # writing and reading six arrays)
    rects = _rectangles(dr, L, maps, I, J, face, inside, (settings.pcf - 1) // 2)
    # adsref.shadows.maps.percentage_closer: the k x k texels, clamped at the edges, from the maps' rectangles
    r = (settings.pcf - 1) // 2
    lit = dr.zeros(D, m)
    for di in range(-r, r + 1):                           # the kernel's offsets and the maps: no loop over points
        i = dr.clip(I + di, 0, size - 1) if di else I
        for dj in range(-r, r + 1):
            j = dr.clip(J + dj, 0, size - 1) if dj else J
            depth = dr.full(L.Float, np.inf, m)
            for k, (r0, c0, w, store) in rects.items():
                here = inside & (face == k) if len(rects) > 1 or maps.cube else inside
                at = L.UInt32((i - r0) * w + (j - c0))
                depth = dr.select(here, dr.gather(L.Float, store, at, here), depth)
            lit += dr.select(d <= D(depth) + bias, 1.0, 0.0)
    return dr.select(inside, lit / float((2 * r + 1) ** 2), 1.0)


def _rectangles(dr, L, maps: LightMaps, I, J, face, inside, r: int) -> dict:
    """Per map that points fall in, ``(r0, c0, width, depths)``: the rectangle of texels their kernels reach
    (rows and columns ``[min - r, max + r]`` clamped), drawn and evaluated where the map's kept one lacks it."""
    faces = len(maps.maps)
    hi = dr.full(L.Int32, -1, 4 * faces)                   # per map max(I), max(J), max(-I), max(-J)
    big = 2 * maps.maps[0].size                          # I, J, -I, -J + big >= 0 inside
    for c, v in enumerate((I, J, -I, -J)):
        dr.scatter_reduce(dr.ReduceOp.Max, hi, v + big, face * 4 + c, inside)
    bounds = (hi.numpy().reshape(faces, 4) - big)
    wants = {}
    for k in np.flatnonzero(bounds[:, 0] >= -big):        # the maps: a loop over maps, not points
        i1, j1, i0, j0 = bounds[k]
        size = maps.maps[k].size
        wants[int(k)] = (max(0, -i0 - r), min(size, i1 + r + 1), max(0, -j0 - r), min(size, j1 + r + 1))
    return ensure(dr, L, {k: (maps.maps[k], w) for k, w in wants.items()})


def ensure(dr, L, wants: dict) -> dict:
    """Per key of ``wants`` (``(map, (r0, r1, c0, c1))``), the map's kept rectangle where it holds the wanted one,
    else the bounding box of both, drawn and evaluated (and kept): ``(r0, c0, width, Float32 depths)``.  The maps
    to draw are drawn together (:func:`draw_depths`)."""
    out, todo = {}, {}
    for k, (dm, want) in wants.items():
        have = dm.kernel_depths
        if have is not None:
            (h0, h1, g0, g1), store = have
            if h0 <= want[0] and want[1] <= h1 and g0 <= want[2] and want[3] <= g1:
                out[k] = (h0, g0, g1 - g0, store)
                continue
            want = (min(h0, want[0]), max(h1, want[1]), min(g0, want[2]), max(g1, want[3]))
        todo[k] = (dm, want)
    if todo:
        stores = draw_depths(dr, L, [(dm, w[:2], w[2:]) for dm, w in todo.values()])
        for (k, (dm, want)), store in zip(todo.items(), stores):
            dm.kernel_depths = (want, store)
            out[k] = (want[0], want[2], want[3] - want[2], store)
    return out


def draw_depths(dr, L, parts: list) -> list:
    """Per ``(map, rows, cols)`` of ``parts``, the depths (Float32, row-major, ``c1 - c0`` a row) of the texels in
    rows ``rows`` and columns ``cols`` of the map, as :meth:`DepthMap._evaluate` gives them: the maps the kernel
    draws drawn together (:func:`adsref.backends.drjit_depth.rectangles`), the others by numpy, then each map's
    depths evaluated in one pass."""
    setups = [dm.prepared() for dm, _, _ in parts]
    sizes = [(r1 - r0) * (c1 - c0) for _, (r0, r1), (c0, c1) in parts]
    kernel = [k for k, st in enumerate(setups) if st is not None and st.dr is not None and sizes[k] > 0]
    won = dict(zip(kernel, drjit_depth.rectangles(dr, [(setups[k].tris, *parts[k][1:]) for k in kernel])
                   if kernel else []))
    stores = []
    for k, ((dm, (r0, r1), (c0, c1)), setup) in enumerate(zip(parts, setups)):   # the maps: a loop over maps
        w, N = c1 - c0, sizes[k]
        if setup is None or N <= 0:
            stores.append(dr.full(L.Float, np.inf, max(N, 0)))
            continue
        if k not in won:                                  # numpy draws it
            won[k] = L.Int32(np.ascontiguousarray(coverage(setup.tris, dm.size, (r0, r1))[:, c0:c1]).ravel())
        table = L.Float64(np.ascontiguousarray(setup.table).ravel())
        idx = dr.arange(L.UInt32, N)
        row = floor_divide(dr, L.Int32(idx), dr.opaque(L.Int32, w))
        col = L.Int32(idx) - row * w
        depth = _evaluate(dr, L, dm, table, won[k], row + r0, col + c0)
        dr.eval(depth)
        stores.append(depth)
    return stores


def _evaluate(dr, L, dm: DepthMap, table, w, row, col):
    """:meth:`DepthMap._evaluate` at texels ``(row, col)`` covered by raster triangles ``w`` (-1: none): Float32."""
    D = L.Float64
    f = lambda v: dr.opaque(D, float(v))                                 # noqa: E731
    (ax, bx), (ay, by) = image_plane_maps(dm.frame)
    hit = w >= 0
    t4 = L.UInt32(dr.maximum(w, 0)) * 4
    k, a, b, c = (dr.gather(D, table, t4 + j, hit) for j in range(4))
    sx = (D(col) + 0.5) * f(ax) + f(bx)
    sy = (D(row) + 0.5) * f(ay) + f(by)
    den = a * sx
    if dm.frame.perspective:
        norm = dr.sqrt(sx * sx + sy * sy + 1.0)
        t = k / (den + sy * b + c) * norm
    else:
        t = k + (den + sy * b + c)
    t = dr.select(t >= 0, t, np.inf)                      # NaN and -inf too; +inf stays inf
    return dr.select(hit, L.Float(t), np.inf)
