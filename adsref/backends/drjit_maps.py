"""Shadow-map lookups on the drjit kernel: :func:`adsref.shadows.maps.look_up` (the maps' projection, bias and
PCF, written once over ``ops``) recorded in one pass over the samples, gathering from depth images drawn and
evaluated on drjit.

numpy runs the same :func:`~adsref.shadows.maps.look_up` (:meth:`adsref.shadows.maps.LightMaps.visibility`); what
is the kernel's own is where the depths come from:

1. the unit vectors to the light (:func:`adsref.shadows.visibility.unit_to_light`: the direction of the light's
   ``shadow_segment``, the same function recorded here);
2. per map, the rectangle of texels the points' ``pcf x pcf`` kernels reach (one small read-back), drawn where the
   map has not drawn it yet (:func:`adsref.backends.drjit_depth.rectangle`: the same visibility buffer as numpy's,
   clipped to the rectangle's columns) and its depths evaluated at once by
   :func:`adsref.shadows.maps.plane_depth` (numpy's formula, recorded here; rounded to float32, ``inf`` where no
   triangle), kept on the map for later renders (a sweep over bias and PCF, or the next frame of the same scene);
3. the PCF kernel's depths gathered from those rectangles.

So ``V`` is numpy's bit for bit (tests/test_phong_kernel.py: the images agree; tests/test_shadow_depth.py: the
rectangles' depths are the whole maps').
"""

from __future__ import annotations

import numpy as np

from adsref.backends import drjit_depth
from adsref.backends.arrays import DrjitArrays
from adsref.backends.drjit_raster import floor_divide
from adsref.lights.types import module_for
from adsref.scene.model import ShadowMapSettings
from adsref.shadows.maps import LightMaps, coverage, look_up, plane_depth


def visibility(ops, maps: LightMaps, light, P, n, settings: ShadowMapSettings):
    """``V`` (Float64, in [0, 1]) of points ``P`` (three Float64) with normals ``n`` (three Float64) from the
    light's maps ``maps``: :meth:`LightMaps.visibility`'s values (``ops``: the kernel's
    :class:`adsref.backends.arrays.DrjitArrays`)."""
    l, _ = module_for(light).shadow_segment(ops, light, P)   # numpy's unit_to_light, recorded
    r = (settings.pcf - 1) // 2
    return look_up(ops, maps.view, P, n, l, settings, lambda I, J, face, active:
                   _texels(ops, maps, I, J, face, active, r))


def _texels(ops, maps: LightMaps, I, J, face, active, r: int):
    """``depths(i, j)``: the float32 depths of texels ``(i, j)`` of the points' maps (``face``: each point's cube
    face, None for one map), gathered from the rectangles their kernels reach (:func:`_rectangles`)."""
    dr, L = ops.dr, ops.L
    m = dr.width(I)
    face = dr.zeros(L.UInt32, m) if face is None else L.UInt32(face)
    # not evaluated: the rectangles' kernel and the lookups' each form I, J and face from the samples again
    # (cheaper than writing and reading them)
    rects = _rectangles(dr, L, maps, I, J, face, active, r)

    def depths(i, j):
        depth = dr.full(L.Float, np.inf, m)
        for k, (r0, c0, w, store) in rects.items():      # the maps: a loop over maps, not points
            here = active & (face == k) if len(rects) > 1 or maps.cube else active
            at = L.UInt32((i - r0) * w + (j - c0))
            depth = dr.select(here, dr.gather(L.Float, store, at, here), depth)
        return depth
    return depths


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
    ops, stores = DrjitArrays(dr, L), []
    for k, ((dm, (r0, r1), (c0, c1)), setup) in enumerate(zip(parts, setups)):   # the maps: a loop over maps
        w, N = c1 - c0, sizes[k]
        if setup is None or N <= 0:
            stores.append(dr.full(L.Float, np.inf, max(N, 0)))
            continue
        if k not in won:                                  # numpy draws it
            won[k] = L.Int32(np.ascontiguousarray(coverage(setup.tris, dm.size, (r0, r1))[:, c0:c1]).ravel())
        table = ops.array(setup.table)                  # (R, 4) float64, flat
        idx = dr.arange(L.UInt32, N)
        row = floor_divide(dr, L.Int32(idx), dr.opaque(L.Int32, w))
        col = L.Int32(idx) - row * w
        depth = _evaluate(ops, dm.frame, table, won[k], row + r0, col + c0)
        dr.eval(depth)
        stores.append(depth)
    return stores


def _evaluate(ops, frame, table, w, row, col):
    """:meth:`DepthMap._evaluate` at texels ``(row, col)`` covered by raster triangles ``w`` (-1: none): the
    coefficients gathered from ``table`` ((R, 4) flat), :func:`plane_depth`, Float32."""
    dr, L = ops.dr, ops.L
    hit = w >= 0
    t4 = L.UInt32(dr.maximum(w, 0)) * 4
    t = plane_depth(ops, frame, [dr.gather(L.Float64, table, t4 + j, hit) for j in range(4)], row, col)
    return dr.select(hit, L.Float(t), np.inf)
