"""Shadow rays that provably hit nothing, by per-object bounds: answered without Embree.

A shadow ray is the segment ``O + t d``, ``0 <= t <= tfar``.  It cannot hit an object

- whose bounding sphere (centre ``c``, radius ``r``) it misses: the segment's closest point to ``c``, at
  ``t* = clamp((c - O).d, 0, tfar)``, lies farther than ``r + margin`` from it (Ericson, *Real-Time Collision
  Detection*, 2005, section 5.1.2, closest point on a segment); or
- that is flat (all its triangles in one plane ``m.x = e``) while the whole segment stays strictly on one side
  of that plane: ``s_O = m.O - e`` beyond ``tol`` and ``s_O + tfar m.d`` beyond it on the same side (a floor's
  own rays: their origin is moved off it by :func:`adsref.shadows.rays.offset_origins`, 256 ulps, far above
  ``tol``); or
- that is a closed convex mesh (watertight, consistently wound outward: positive volume, and convex, by
  trimesh) on whose surface the ray starts, leaving it through the front of its own face (``n_g . d > 0``,
  ``n_g`` the face's winding normal): the whole object lies behind that face's plane and the ray's origin,
  offset outward, already in front of it (given by the caller as ``own``, the ray's object, and ``outward``).

A ray that no object may hit is unoccluded, which Embree would answer too: the margins cover float32's
rounding of the triangles Embree holds (half an ulp, 6e-8 relative) and of its arithmetic many times over
(:data:`CULL_MARGIN` = 1e-5 of the distances involved; ``tol`` 16 float32 ulps of the plane's coordinates), so
culling changes no answer, only who gives it.

The other way round, a ray certainly hits a closed convex object (:meth:`ObjectBounds.must_hit`) where the
segment passes through the object's inscribed ball (about its centre of mass ``c_in``, radius ``r_in``: the
least distance from ``c_in`` to a face's plane) while it ends outside the bounding sphere (or runs to
infinity): it then goes from the object's inside to its outside, through its surface, so Embree, asked, finds
that crossing (the same margins, taken the other way; where a ray would slip through a crack between two of
Embree's float32 triangles, a miss Embree does not rule out, this answer is the right one).  Those rays (a
convex occluder's shadow, which only its rim leaves to Embree) are answered occluded without Embree.

Written once for numpy (3, N) rows and drjit component lists (``ops``, :mod:`adsref.backends.arrays`).
"""

from __future__ import annotations

import numpy as np

from adsref.backends.arrays import dot

CULL_OBJECTS = 16        # with more objects the per-ray test would cost more than it saves: every ray is traced
CULL_MARGIN = 1e-5       # spheres grow by this fraction of r + |c| + t*, far above float32's rounding (6e-8)
FLAT_COS = 1.0 - 1e-12   # an object is flat when every face normal is within 1.4e-6 rad of one normal
PLANE_ULPS = 16.0        # a flat object's plane tolerance: 16 float32 ulps of its largest coordinate


class ObjectBounds:
    """Per object (``face_object``), in the rays' frame (``vertices`` float64): its bounding sphere and, if flat,
    its plane ``m.x = e`` with tolerance ``tol``; ``convex``: the ids of the closed convex objects."""

    def __init__(self, vertices: np.ndarray, faces: np.ndarray, face_object: np.ndarray):
        self.objects = []
        self.convex: list[int] = []
        self.inner: list[tuple] = []     # per closed convex object: (c_in, r_in, c, r), its inscribed ball
        ids = np.unique(face_object)
        if len(ids) > CULL_OBJECTS:
            return
        for k in ids:
            V = vertices[faces[face_object == k]]                       # (n, 3 corners, 3)
            pts = V.reshape(-1, 3)
            c = (pts.min(axis=0) + pts.max(axis=0)) / 2
            r = float(np.sqrt(np.max(np.sum((pts - c) ** 2, axis=1))))
            self.objects.append((int(k), c, r, *_plane(V, pts)))
            if _closed_convex(vertices, faces[face_object == k]):
                self.convex.append(int(k))
                ball = _inscribed_ball(V)
                if ball is not None:
                    self.inner.append((*ball, c, r))

    def may_hit(self, O, d, tfar, ops, own=None, outward=None):
        """Bool per ray: True where some object may lie on the segment (it must be traced); ``O``, ``d`` float64
        components (rows), ``tfar`` float64 (``inf``: unbounded); ``own`` (the object each ray starts on) and
        ``outward`` (it leaves through the front of its own face), or None: no ray starts on a convex object."""
        may = None
        k = lambda v: ops.const(v, O[0])  # noqa: E731  (drjit: a kernel parameter, so new bounds reuse the kernel)
        for obj, c, r, m, e, tol in self.objects:
            oc = [k(c[j]) - O[j] for j in range(3)]
            t = ops.minimum(ops.maximum(dot(oc, d), 0.0), tfar)
            q = [oc[j] - t * d[j] for j in range(3)]
            reach = k(r) + (k(r + float(np.linalg.norm(c))) + t) * CULL_MARGIN
            hit = dot(q, q) <= reach * reach
            if m is not None:
                mv = [k(x) for x in m]
                s = dot(mv, O) - k(e)
                md = dot(mv, d)
                end = s + ops.select(md == 0, 0.0, tfar * md * (1.0 + CULL_MARGIN))   # m.d = 0: stays at s
                above = (s > k(tol)) & (end > k(tol))
                below = (s < -k(tol)) & (end < -k(tol))
                hit = hit & ~(above | below)
            if own is not None and obj in self.convex:     # leaving its own convex object: cannot meet it again
                hit = hit & ~((own == obj) & outward)
            may = hit if may is None else may | hit
        return may

    def must_hit(self, O, d, tfar, ops):
        """Bool per ray (or None: no convex object has an inscribed ball): True where the segment certainly
        crosses a closed convex object's surface (through its inscribed ball, ending outside its bounding
        sphere), so Embree would find it occluded.  The arguments as :meth:`may_hit`'s."""
        must = None
        k = lambda v: ops.const(v, O[0])  # noqa: E731
        for c_in, r_in, c, r in self.inner:
            oc = [k(c_in[j]) - O[j] for j in range(3)]
            t = ops.minimum(ops.maximum(dot(oc, d), 0.0), tfar)
            q = [oc[j] - t * d[j] for j in range(3)]
            deep = k(r_in) - (k(r + float(np.linalg.norm(c_in))) + t) * CULL_MARGIN
            inside = (dot(q, q) < deep * deep) & (deep > 0.0)                           # a point of the ball
            far = ops.select(tfar < np.inf, tfar, 0.0)
            end = [O[j] + far * d[j] - k(c[j]) for j in range(3)]
            reach = k(r) + (k(r + float(np.linalg.norm(c))) + far) * CULL_MARGIN
            out = (tfar == np.inf) | (dot(end, end) > reach * reach)                  # ... and an end outside
            hit = inside & out
            must = hit if must is None else must | hit
        return must


def _inscribed_ball(V: np.ndarray):
    """``(c_in, r_in)``: the centre of mass of the closed convex solid of triangles ``V`` (n, 3, 3), wound
    outward, and its least distance to a face's plane, the radius of a ball inside the solid; None if there is
    none (a degenerate solid)."""
    o = (V.reshape(-1, 3).min(axis=0) + V.reshape(-1, 3).max(axis=0)) / 2   # about the solid's own centre: the
    a, b, c = V[:, 0] - o, V[:, 1] - o, V[:, 2] - o                          # sums keep their precision far off
    vol = np.einsum("ij,ij->i", a, np.cross(b, c)) / 6.0                    # signed tetrahedra from o
    if not vol.sum() > 0:
        return None
    c_in = ((a + b + c) / 4.0 * vol[:, None]).sum(axis=0) / vol.sum()
    n = np.cross(b - a, c - a)
    length = np.linalg.norm(n, axis=1)
    ok = length > 0
    dist = np.einsum("ij,ij->i", n[ok], a[ok] - c_in) / length[ok]          # > 0: c_in behind every face
    r_in = float(dist.min()) if ok.any() else 0.0
    return (c_in + o, r_in) if r_in > 0 else None


def _closed_convex(vertices: np.ndarray, faces: np.ndarray) -> bool:
    """Whether the triangles ``vertices[faces]`` close a convex solid wound outward (trimesh: watertight, convex,
    positive volume), its referenced vertices only (trimesh's convexity test reads every vertex it is given)."""
    import trimesh

    if len(faces) < 4:
        return False
    used, index = np.unique(faces, return_inverse=True)
    mesh = trimesh.Trimesh(vertices[used], index.reshape(-1, 3), process=False)
    with np.errstate(invalid="ignore", divide="ignore"):
        return bool(mesh.is_watertight and mesh.is_winding_consistent and mesh.is_convex and mesh.volume > 0)


def _plane(V: np.ndarray, pts: np.ndarray):
    """``(m, e, tol)`` of a flat object's plane, or ``(None, None, None)``."""
    n = np.cross(V[:, 1] - V[:, 0], V[:, 2] - V[:, 0])
    length = np.linalg.norm(n, axis=1)
    ok = length > 0
    if not np.any(ok):
        return None, None, None
    n = n[ok] / length[ok][:, None]
    m = n[np.argmax(length[ok])]
    if np.min(np.abs(n @ m)) < FLAT_COS:
        return None, None, None
    h = pts @ m
    e = float((h.min() + h.max()) / 2)
    tol = float((h.max() - h.min()) / 2 + PLANE_ULPS * np.finfo(np.float32).eps * np.max(np.abs(pts)))
    return m, e, tol
