"""Triangle and vertex normals: the lecture's rules, weighting options, inverse transpose under non-uniform scale;
the bound that lets the Phong kernel leave out the face-normal fallback."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import adsref
from adsref.backends.arrays import NUMPY
from adsref.geometry.world import build_geometry
from adsref.geometry.normals import face_normals, vertex_normals
from adsref.shaders.surface import normals_can_cancel


def test_triangle_normal_right_hand_rule():
    """normalize((B - A) x (C - A)): counter-clockwise seen from +z faces +z; reversed order faces -z."""
    V = np.array([[0.0, 0, 0], [2, 0, 0], [0, 3, 0]])
    np.testing.assert_allclose(face_normals(V, np.array([[0, 1, 2]])), [[0, 0, 1]])
    np.testing.assert_allclose(face_normals(V, np.array([[0, 2, 1]])), [[0, 0, -1]])


def test_vertex_normal_modes_by_hand():
    """Vertex 0 shared by a big triangle facing +z and a small one facing +x.

    mean: normalize((0,0,1) + (1,0,0)) = (1,0,1)/sqrt2 whatever the sizes (the lecture's unweighted mean);
    area: weighted by the areas 8 and 0.5 -> normalize((0.5, 0, 8));
    angle: both corners at vertex 0 are right angles -> same as mean.
    """
    V = np.array([[0.0, 0, 0], [4, 0, 0], [0, 4, 0], [0, 1, 0], [0, 0, -1]])
    F = np.array([[0, 1, 2], [0, 3, 4]])
    np.testing.assert_allclose(face_normals(V, F), [[0, 0, 1], [-1, 0, 0]])
    # second triangle (0,3,4): (3-0) x (4-0) = (0,1,0) x (0,0,-1) = (-1, 0, 0)
    s = 1 / np.sqrt(2)
    np.testing.assert_allclose(vertex_normals(V, F, "mean")[0], [-s, 0, s])
    np.testing.assert_allclose(vertex_normals(V, F, "area")[0], np.array([-0.5, 0, 8]) / np.hypot(0.5, 8))
    np.testing.assert_allclose(vertex_normals(V, F, "angle")[0], [-s, 0, s])


def test_cancelling_normals_give_zero_not_nan():
    V = np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]])
    F = np.array([[0, 1, 2], [0, 2, 1]])
    n = vertex_normals(V, F, "mean")
    assert np.all(np.isfinite(n)) and np.allclose(n, 0)


@pytest.mark.parametrize("scale", [(2.0, 1.0, 0.5), (1.0, 3.0, 1.0)])
def test_inverse_transpose_under_non_uniform_scale(scale):
    """Sphere scaled by S is the ellipsoid sum (x_i / s_i)^2 = 1; its normal is the gradient (x_i / s_i^2)."""
    obj = adsref.SceneObject(mesh="sphere", params={"subdivisions": 3}, scale=scale, normals="mesh")
    geo = build_geometry(adsref.Scene(objects=(obj,)))
    grad = geo.vertices / np.asarray(scale) ** 2
    expected = grad / np.linalg.norm(grad, axis=1, keepdims=True)
    np.testing.assert_allclose(geo.normals, expected, atol=1e-12)
    # normals recomputed from the scaled triangles approximate the same field
    obj2 = adsref.SceneObject(mesh="sphere", params={"subdivisions": 5}, scale=scale)
    geo2 = build_geometry(adsref.Scene(objects=(obj2,)))
    grad2 = geo2.vertices / np.asarray(scale) ** 2
    cosines = np.sum(geo2.normals * grad2 / np.linalg.norm(grad2, axis=1, keepdims=True), axis=1)
    assert cosines.min() > 0.999


def test_mesh_normals_require_stored_normals():
    # every built-in stores normals now (the box its face normals); a MeshData without them has none
    tri = adsref.MeshData(vertices=np.array([[0.0, 0, 0], [1, 0, 0], [0, 1, 0]]), faces=np.array([[0, 1, 2]]))
    obj = adsref.SceneObject(mesh=tri, normals="mesh")
    with pytest.raises(adsref.SceneError, match="has none"):
        build_geometry(adsref.Scene(objects=(obj,)))


def _kernel_cancels(planes, den_plane, X0, Y0, x, y):
    """The Phong kernel's cancel test at sample centres ``x``, ``y`` in its own float32 arithmetic (drjit records
    separate products and sums, as numpy's float32 does them): ``m = a dx + b dy + c``, ``|m|^2 <= (1e-6 den)^2``."""
    f = np.float32
    dx, dy = x.astype(f) - f(X0), y.astype(f) - f(Y0)
    m = [f(a) * dx + f(b) * dy + f(c) for a, b, c in planes]
    den = f(den_plane[0]) * dx + f(den_plane[1]) * dy + f(den_plane[2])
    limit = f(1e-6) * den
    return (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]) <= limit * limit


@settings(max_examples=400, deadline=None, derandomize=True)
@given(st.integers(0, 2 ** 32 - 1), st.floats(-9.0, -4.0), st.floats(-9.0, -4.0), st.floats(0.0, 1.5))
def test_the_cancel_bound_never_misses_a_cancelling_sample(seed, log_slope, log_offset, reach):
    """:func:`adsref.shaders.surface.normals_can_cancel` may say a triangle's normals cannot cancel only where no
    sample of it does.  A random triangle of a 64 x 64 image whose interpolated ``m`` is ``G (p - z) + o``: it
    comes nearest zero at ``z``, ``reach`` triangle-sizes from the centroid (inside or outside), with slopes
    ``|G| ~ 10^log_slope`` a pixel and ``|o| ~ 10^log_offset``, around the cancel limit ``1e-6 den``: wherever the
    kernel's own float32 test cancels at a vertex or one of 2000 random points of the triangle, the bound says
    True.  A smooth triangle (``m`` a unit normal times ``den``) gets False (the bound is not vacuous)."""
    rng = np.random.default_rng(seed)
    V = rng.uniform(0, 64, (3, 2))
    c = V.mean(axis=0)
    z = c + reach * (V[rng.integers(3)] - c) * rng.uniform(0.5, 1.5)
    X0, Y0 = np.float32(V[0, 0]), np.float32(V[0, 1])
    den = (rng.uniform(-1e-3, 1e-3), rng.uniform(-1e-3, 1e-3), rng.uniform(0.2, 1.0))   # 1/w > 0 over it
    G = rng.normal(size=(3, 2)) * 10.0 ** log_slope
    o = rng.normal(size=3) * 10.0 ** log_offset
    planes = [(G[k, 0], G[k, 1], G[k, 0] * (X0 - z[0]) + G[k, 1] * (Y0 - z[1]) + o[k]) for k in range(3)]
    planes = [tuple(float(np.float32(v)) for v in p) for p in planes]
    den = tuple(float(np.float32(v)) for v in den)
    w = np.concatenate([np.eye(3), rng.dirichlet(np.ones(3), 2000)])
    x, y = w @ V[:, 0], w @ V[:, 1]
    corners = [(np.array([V[k, 0]]), np.array([V[k, 1]])) for k in range(3)]
    arr = lambda p: tuple(np.array([v]) for v in p)  # noqa: E731
    origin = (np.array([X0]), np.array([Y0]))
    may = normals_can_cancel(NUMPY, [arr(p) for p in planes], arr(den), corners, origin)
    if _kernel_cancels(planes, den, X0, Y0, x, y).any():
        assert may[0]
    n = rng.normal(size=3)
    n /= np.linalg.norm(n)
    smooth = [tuple(float(np.float32(n[k] * d)) for d in den) for k in range(3)]   # m = n den: |m| = den > 0
    assert not normals_can_cancel(NUMPY, [arr(p) for p in smooth], arr(den), corners, origin)[0]


def test_the_cancel_bound_says_true_where_it_cannot_tell():
    """A zero crossing inside the triangle, a NaN, or orthographic normals of length 1e-7 (below twice the 1e-6
    limit with room): True; orthographic unit normals: False."""
    corners = [(np.array([x]), np.array([y])) for x, y in ((0.0, 0.0), (10.0, 0.0), (0.0, 10.0))]
    origin = (np.array([0.0]), np.array([0.0]))
    one = lambda *p: tuple(np.array([v]) for v in p)  # noqa: E731
    den = one(0.0, 0.0, 1.0)
    crossing = [one(1.0, 0.0, -3.0), one(0.0, 1.0, -3.0), one(0.0, 0.0, 0.0)]   # m = (x - 3, y - 3, 0)
    assert normals_can_cancel(NUMPY, crossing, den, corners, origin)[0]
    assert normals_can_cancel(NUMPY, [one(0.0, 0.0, np.nan), one(0, 0, 1.0), one(0, 0, 0.0)], den, corners,
                              origin)[0]
    assert normals_can_cancel(NUMPY, [one(0, 0, 1e-7), one(0, 0, 0.0), one(0, 0, 0.0)], None, corners, origin)[0]
    assert not normals_can_cancel(NUMPY, [one(0, 0, 1.0), one(0, 0, 0.0), one(0, 0, 0.0)], None, corners,
                                  origin)[0]
