"""Triangle and vertex normals: the lecture's rules, weighting options, inverse transpose under non-uniform scale."""

import numpy as np
import pytest

import adsref
from adsref.geometry.world import build_geometry
from adsref.geometry.normals import face_normals, vertex_normals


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
