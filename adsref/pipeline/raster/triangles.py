"""Triangle setup, the numpy reference: clip space to screen, cull, clip, snap to the 1/256-pixel grid, and the
exact integer edge functions, bounding boxes and depth planes the span solver reads.

Its records: :class:`Triangles` (the screen triangles) and :class:`RasterPrep` (their rasterization constants,
shared by every band).  The arithmetic is :mod:`adsref.pipeline.raster.equations`, which the drjit setup
(:mod:`adsref.backends.drjit_setup`) runs too: the same integers and floats.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable

import numpy as np

from adsref.backends.arrays import NUMPY
from adsref.pipeline.clipping import clip_triangles
import adsref.pipeline.raster.equations as eq
from adsref.pipeline.raster.equations import HALF, SUBPIXEL  # noqa: F401  (the raster package's names)


@dataclass(frozen=True, eq=False)
class Triangles:
    """Screen-space triangles ready to rasterize (after culling and clipping); R triangles, P of them clipped pieces.

    A frozen record: each setup stage returns a new one (``dataclasses.replace``), none is changed in place.

    ``X``, ``Y``: (R, 3) pixel coordinates (y down, float64; unsnapped, or snapped for slivers);
    ``Xf``, ``Yf``: the same snapped to 1/256 pixel (int64); ``q``: (R, 3)
    ``1/w``; ``z``: (R, 3) view depth; ``parent``: (R,) original triangle index;
    ``back``: (R,) back-facing (clockwise on screen); ``n_direct``: the first
    ``n_direct`` triangles are unclipped, the rest are clipped pieces whose
    vertices have clip-space barycentrics ``piece_bary`` (P, 3, 3) in their
    parent, whose vertices have clip ``w`` ``piece_w`` (P, 3).
    ``prep``: the :class:`RasterPrep` of the triangles (None before :func:`prepare_raster`);
    ``lam``: their :func:`barycentric_planes` (R, 3, 3), where the setup computed them;
    ``plane_builder``: the ``vertex_planes`` of the setup that built them (None: numpy's);
    ``normal_builder``: its ``face_normals`` (None: numpy's, :func:`adsref.pipeline.attributes.face_normals`);
    ``origin``: ``(X0, Y0)`` (R,) of :func:`plane_origin`, where the setup computed them;
    ``clip``: (P, 3, 4) clip coordinates of clipped pieces (:func:`clip_pieces` only).
    After :meth:`without_vertices` the per-vertex arrays (``X`` .. ``z``, ``lam``) are None.
    """

    X: np.ndarray | None
    Y: np.ndarray | None
    Xf: np.ndarray | None
    Yf: np.ndarray | None
    q: np.ndarray | None
    z: np.ndarray | None
    parent: np.ndarray
    back: np.ndarray
    n_direct: int
    piece_bary: np.ndarray
    perspective: bool
    piece_w: np.ndarray | None = None
    prep: "RasterPrep | None" = None
    lam: np.ndarray | None = None
    plane_builder: Callable | None = None
    normal_builder: Callable | None = None
    origin: tuple | None = None
    clip: np.ndarray | None = None

    def __len__(self) -> int:
        return len(self.parent)

    def barycentrics(self) -> np.ndarray:
        """:func:`barycentric_planes` of the triangles: the setup's (``lam``, shared by depth and attribute
        planes), else computed here."""
        return self.lam if self.lam is not None else barycentric_planes(self.X, self.Y)

    def without_vertices(self) -> "Triangles":
        """The record without the per-vertex screen data, for the bands once :func:`prepare_raster` and the
        attribute planes are built (it is a few hundred MB for a million triangles)."""
        return replace(self, X=None, Y=None, Xf=None, Yf=None, q=None, z=None, lam=None)


def _to_screen(clip: np.ndarray, width: int, height: int):
    """Clip -> pixel coordinates: ``X = (x/w + 1) W/2``, ``Y = (1 - y/w) H/2`` (row 0 at the top)."""
    return eq.screen(NUMPY, clip[..., 0], clip[..., 1], clip[..., 3], width, height)


def transform(vertices: np.ndarray, frame) -> tuple[np.ndarray, np.ndarray]:
    """Clip coordinates (V, 4) ``clip = proj view (x, y, z, 1)`` and view depths (V,) ``-(view (x, y, z, 1))_z`` of
    world-space vertices (camera matrices: :mod:`adsref.pipeline.cameras`).

    Written as sums of products in column order rather than a matrix
    product (:func:`adsref.pipeline.raster.equations.homogeneous_row`): BLAS's threads fight drjit's pool for
    the cores (a 3-column product took 3 to 500 ms here), and the drjit setup's
    :func:`adsref.backends.drjit_setup.transform` records the same function.
    """
    vertices = np.asarray(vertices, dtype=np.float64)      # float64 whatever the input, as the kernel's
    x, y, z = vertices[:, 0], vertices[:, 1], vertices[:, 2]
    clip = np.empty((len(vertices), 4))
    for i in range(4):
        clip[:, i] = eq.homogeneous_row(NUMPY, x, y, z, frame.view_proj[i])
    return clip, -eq.homogeneous_row(NUMPY, x, y, z, frame.view[2])


def setup(clip: np.ndarray, view_z: np.ndarray, faces: np.ndarray, width: int, height: int, cull_back: bool,
          perspective: bool) -> Triangles:
    """Triangle setup, the numpy reference: :func:`setup_triangles` (cull, clip, snap) then :func:`prepare_raster`
    (bounding boxes, edge functions, depth planes).  :func:`adsref.backends.drjit_setup.setup` takes the same
    arguments and returns the same integers and floats, computed by drjit kernels."""
    tris = setup_triangles(clip, view_z, faces, width, height, cull_back, perspective)
    tris = replace(tris, lam=barycentric_planes(tris.X, tris.Y))     # shared by the depth and attribute planes
    return replace(tris, prep=prepare_raster(tris, width, height))


def outcodes(clip: np.ndarray) -> np.ndarray:
    """Outcodes (V,) uint8 of clip-space vertices: bit k set where the vertex is outside ``PLANES[k]``
    (:func:`adsref.pipeline.raster.equations.outcode`, the order of ``PLANES``)."""
    return eq.outcode(NUMPY, clip[:, 0], clip[:, 1], clip[:, 2], clip[:, 3])


def setup_triangles(clip: np.ndarray, view_z: np.ndarray, faces: np.ndarray, width: int, height: int,
                    cull_back: bool, perspective: bool) -> Triangles:
    """Cull, clip and snap triangles given vertex clip coordinates ``clip`` (V, 4) and view depths ``view_z`` (V,).

    Per-vertex work first (outcodes, screen coordinates, snapping), then only
    the triangles that survive culling are gathered, so a million-triangle
    mesh seen from one side costs half.
    """
    code = outcodes(clip)
    c0, c1, c2 = code[faces[:, 0]], code[faces[:, 1]], code[faces[:, 2]]
    rejected = (c0 & c1 & c2) != 0                             # wholly outside one plane
    touched = (c0 | c1 | c2) != 0
    direct = np.flatnonzero(~touched)
    cidx = np.flatnonzero(touched & ~rejected)

    inside_v = code == 0                                       # screen coordinates only where w > 0 is guaranteed
    safe = np.where(inside_v[:, None], clip, [0.0, 0.0, 0.0, 1.0])
    Xv, Yv, qv = _to_screen(safe, width, height)
    del safe
    Xfv, Yfv = eq.snap(NUMPY, Xv), eq.snap(NUMPY, Yv)

    fd = faces[~touched]
    area2 = _area2(Xfv[fd], Yfv[fd])
    back = area2 > 0                                           # counter-clockwise in NDC (y up) is negative here (y down)
    keep = (area2 != 0) & ~(back & cull_back)
    fd, direct, back_d = fd[keep], direct[keep], back[keep]
    X, Y, q, z, Xf, Yf = Xv[fd], Yv[fd], qv[fd], view_z[fd], Xfv[fd], Yfv[fd]
    parent, back = direct, back_d
    piece_bary = np.zeros((0, 3, 3))
    piece_w = np.zeros((0, 3))
    n_direct = len(direct)
    if len(cidx):
        pc = clip_pieces(clip, view_z, faces, cidx, width, height, cull_back)
        X, Y, q, Xf, Yf, z = (np.concatenate([a, b]) for a, b in ((X, pc.X), (Y, pc.Y), (q, pc.q), (Xf, pc.Xf),
                                                                 (Yf, pc.Yf), (z, pc.z)))
        parent = np.concatenate([parent, pc.parent])
        back = np.concatenate([back, pc.back])
        piece_bary, piece_w = pc.piece_bary, pc.piece_w
    X, Y = snapped_where_sliver(X, Y, Xf, Yf)
    return Triangles(X=X, Y=Y, Xf=Xf, Yf=Yf, q=q, z=z, parent=parent, back=back, n_direct=n_direct,
                     piece_bary=piece_bary, perspective=perspective, piece_w=piece_w)


def clip_pieces(clip: np.ndarray, view_z: np.ndarray, faces: np.ndarray, cidx: np.ndarray, width: int, height: int,
                cull_back: bool) -> Triangles:
    """The kept pieces of triangles ``cidx`` clipped by :func:`clip_triangles`, snapped and culled as whole
    triangles are (``n_direct = 0``; ``X``, ``Y`` not yet replaced for slivers; ``clip`` holds their clip
    coordinates (P, 3, 4), for the drjit setup, which computes their screen coordinates itself)."""
    pieces, pb, pp = clip_triangles(clip[faces[cidx]])
    Xp, Yp, qp = _to_screen(pieces, width, height)
    Xfp, Yfp = eq.snap(NUMPY, Xp), eq.snap(NUMPY, Yp)
    ap = _area2(Xfp, Yfp)
    bp = ap > 0
    kp = (ap != 0) & ~(bp & cull_back)
    pb, parent = pb[kp], cidx[pp[kp]]
    zv = view_z[faces[parent]]
    zp = pb[:, :, 0] * zv[:, None, 0] + pb[:, :, 1] * zv[:, None, 1] + pb[:, :, 2] * zv[:, None, 2]
    return Triangles(X=Xp[kp], Y=Yp[kp], Xf=Xfp[kp], Yf=Yfp[kp], q=qp[kp], z=zp, parent=parent, back=bp[kp],
                     n_direct=0, piece_bary=pb, perspective=True, piece_w=clip[faces[parent], 3],  # the parents' w
                     clip=pieces[kp])


def snapped_where_sliver(X: np.ndarray, Y: np.ndarray, Xf: np.ndarray, Yf: np.ndarray):
    """Interpolation uses the exact (unsnapped) triangle, except where snapping changed it materially (slivers,
    near-degenerate triangles: ``|area - snapped area| > 1e-3 |snapped area|``): there the snapped triangle, the
    one coverage tested, keeps every covered sample's barycentrics in [0, 1] and its area non-zero."""
    Xs, Ys = Xf / SUBPIXEL, Yf / SUBPIXEL
    sliver = eq.sliver(NUMPY, X.T, Y.T, Xs.T, Ys.T)
    return np.where(sliver[:, None], Xs, X), np.where(sliver[:, None], Ys, Y)


def _area2(Xf: np.ndarray, Yf: np.ndarray) -> np.ndarray:
    """Twice the signed area of (R, 3) triangles (exact int64 for snapped ones; :func:`equations.area2`)."""
    return eq.area2(Xf.T, Yf.T)


def _edges(Xf: np.ndarray, Yf: np.ndarray):
    """Integer edge functions ``E_i = A_i x + B_i y + C_i`` and top-left biases ``T_i`` of (R, 3) snapped
    triangles, each (3 [edge], R) int64 (:func:`adsref.pipeline.raster.equations.edges`)."""
    per_edge = eq.edges(NUMPY, Xf.T, Yf.T)
    return tuple(np.stack([e[m] for e in per_edge]) for m in range(4))


def barycentric_planes(X: np.ndarray, Y: np.ndarray) -> np.ndarray:
    """Screen-space barycentrics as planes: ``lambda_i(x, y) = a_i x + b_i y + c_i``; (R, 3 [i], 3 [a, b, c]) float64
    (:func:`adsref.pipeline.raster.equations.barycentric_planes`)."""
    with np.errstate(divide="ignore"):
        lam = eq.barycentric_planes(NUMPY, X.T, Y.T)
    out = np.empty((len(X), 3, 3))
    for i in range(3):
        for m in range(3):
            out[:, i, m] = lam[i][m]
    return out


def attribute_planes(tris: Triangles, values: np.ndarray, perspective: bool, dtype=np.float32) -> np.ndarray:
    """Screen-space planes of per-vertex attributes ``values`` (R, 3, K); returns (R, K + 1, 3) ``dtype``.

    Plane ``k`` holds ``(a, b, c)`` with ``num_k(x, y) = a (x - X0) + b (y - Y0) + c``
    relative to the reference point :func:`plane_origin` (the first vertex
    rounded to float32, so that ``x - X0`` is formed in float32 without loss);
    the last plane is the denominator.  Perspective-correct interpolation:
    ``attr_k = num_k / den`` with ``num_k = sum_i lambda_i(x, y) v_ik / w_i`` and
    ``den = sum_i lambda_i / w_i`` (``1/w`` is affine in screen space, so is
    ``attr/w``).  With ``perspective=False`` the weights are 1 (screen-space
    interpolation, the lecture's scanline rule) and ``den = 1``.
    """
    lam = tris.barycentrics()                                # (R, 3 vertices, 3 [a, b, c])
    w = tris.q if perspective else np.ones_like(tris.q)      # (R, 3)
    wv = np.concatenate([values * w[:, :, None], w[:, :, None]], axis=2)   # (R, 3, K + 1)
    out = np.empty((len(tris), wv.shape[2], 3), dtype=dtype)
    X0, Y0 = plane_origin(tris)
    columns = [[lam[:, i, m:m + 1] for m in range(3)] for i in range(3)]   # (R, 1): broadcast over the K + 1
    weights = eq.plane_weights(columns, X0[:, None], Y0[:, None])
    for c, plane in enumerate(eq.interpolated_plane(weights, [wv[:, 0], wv[:, 1], wv[:, 2]])):
        out[:, :, c] = plane
    return out


def plane_origin(tris: Triangles) -> tuple[np.ndarray, np.ndarray]:
    """Reference point of each triangle's attribute planes: its first vertex, rounded to float32 (float64 arrays)."""
    if tris.origin is not None:
        return tris.origin
    return tris.X[:, 0].astype(np.float32).astype(np.float64), tris.Y[:, 0].astype(np.float32).astype(np.float64)


@dataclass(frozen=True, eq=False)
class RasterPrep:
    """Per-triangle rasterization constants, computed once and shared by every band (and thread).

    A frozen record, as :class:`Triangles`: :meth:`without_edges` returns a new one, none is changed in place.

    ``i0..i1`` / ``j0..j1``: rows and columns whose sample centres fall in the
    snapped bounding box (clipped to the image); ``A, B, C, T``: (3, R)
    integer edge functions and top-left biases; ``dplane``: (3, R) depth plane.
    ``table``: the edge functions interleaved per triangle, (R, 3 [edge], 4 [A, B, C, T]), where the setup
    built them so (the drjit setup; ``A..T`` are then views of it), else None.
    After :meth:`without_edges` ``A .. T`` and ``table`` are None.
    """

    i0: np.ndarray
    i1: np.ndarray
    j0: np.ndarray
    j1: np.ndarray
    A: np.ndarray | None
    B: np.ndarray | None
    C: np.ndarray | None
    T: np.ndarray | None
    dplane: np.ndarray
    table: np.ndarray | None = None

    def without_edges(self) -> "RasterPrep":
        """The record without the edge functions, for the bands once the drjit span kernel
        (:class:`adsref.backends.drjit_raster.SpanKernel`) holds its own copy of them (nine int64 per triangle)."""
        return replace(self, A=None, B=None, C=None, T=None, table=None)

    def edge_table(self) -> np.ndarray:
        """The edge functions interleaved per triangle, (R, 3, 4) int64 contiguous: one triangle's in a cache line
        or two."""
        if self.table is not None:
            return self.table
        return np.ascontiguousarray(np.stack([self.A, self.B, self.C, self.T]).transpose(2, 1, 0))


def prepare_raster(tris: Triangles, width: int, height: int) -> RasterPrep:
    """Bounding boxes, edge functions and depth planes of all triangles (:func:`setup` keeps them as ``prep``)."""
    i0, i1, j0, j1 = eq.bounding_box(NUMPY, tris.Xf.T, tris.Yf.T, width, height)
    return RasterPrep(i0, i1, j0, j1, *_edges(tris.Xf, tris.Yf), depth_planes(tris))


def depth_planes(tris: Triangles) -> np.ndarray:
    """Screen-space plane ``(a, b, c)`` (3, R) of the z-buffer's depth value, per triangle
    (:func:`adsref.pipeline.raster.equations.depth_plane`).

    ``1/w`` for perspective (affine in screen space, larger is nearer) and the
    view depth for orthographic cameras (affine, smaller is nearer).
    """
    v = tris.q if tris.perspective else tris.z
    lam = tris.barycentrics()
    return np.stack(eq.depth_plane([[lam[:, i, c] for c in range(3)] for i in range(3)], v.T))
