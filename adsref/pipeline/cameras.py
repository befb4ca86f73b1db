"""Cameras: look-at view matrix, OpenGL-style projection, the pixel-centre convention.

Conventions (docs/model.md): right-handed world; the camera looks down its
-z axis with +y up and +x right.  Image ``(H, W)``, row 0 at the top.  Pixel
``(i, j)`` is sampled at its centre::

    x_ndc = 2 (j + 0.5) / W - 1        (right)
    y_ndc = 1 - 2 (i + 0.5) / H        (up)

and the aspect ``W / H`` applies to x.  ``fov`` is the vertical field of view.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from adsref.scene.model import Camera


@dataclass(frozen=True)
class CameraFrame:
    """A camera resolved for an image size: matrices and the view basis (float64)."""

    eye: np.ndarray      # (3,) camera position
    right: np.ndarray    # (3,) world +x of the image
    up: np.ndarray       # (3,) world +y of the image
    forward: np.ndarray  # (3,) viewing direction (camera -z)
    view: np.ndarray     # (4,4) world -> eye
    proj: np.ndarray     # (4,4) eye -> clip
    width: int
    height: int
    near: float
    far: float
    perspective: bool
    half_h: float        # tan(fov/2) (perspective) or world half-height (orthographic)

    @property
    def aspect(self) -> float:
        return self.width / self.height

    @property
    def view_proj(self) -> np.ndarray:
        return self.proj @ self.view


def look_at(position, target, up) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Right-handed look-at (gluLookAt): ``f = normalize(target - eye)``, ``s = normalize(f x up)``, ``u = s x f``."""
    eye = np.asarray(position, dtype=np.float64)
    f = np.asarray(target, dtype=np.float64) - eye
    f /= np.linalg.norm(f)
    s = _cross(f, np.asarray(up, dtype=np.float64))
    s /= np.linalg.norm(s)
    u = _cross(s, f)
    view = np.eye(4)
    view[0, :3], view[1, :3], view[2, :3] = s, u, -f
    view[:3, 3] = -view[:3, :3] @ eye
    return view, s, u, f


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a x b`` of two 3-vectors, each component ``a_i b_j - a_j b_i`` rounded as ``np.cross`` rounds it (a product
    each, then the difference), without its ~0.1 ms of array set-up on every render."""
    a0, a1, a2 = (float(c) for c in a)
    b0, b1, b2 = (float(c) for c in b)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def clip_range(cam: Camera, eye: np.ndarray, forward: np.ndarray, bounds: tuple[np.ndarray, float] | None):
    """``(near, far)``: the camera's values, or fitted to the scene's bounding sphere ``(centre, radius)``.

    Depth is resolved on ``w`` (float32 keeps a uniform relative precision of
    6e-8 at every distance), so a tiny near plane costs no depth precision: the
    fitted ``near`` is ``far * 1e-10`` for perspective (small enough for a
    ground plane of 1e9 units under a camera one unit above it) and 0 (the
    camera plane) for orthographic; the fitted ``far`` just encloses the scene.
    """
    if bounds is None:
        centre, radius = eye + forward, 1.0
    else:
        centre, radius = bounds
    far_fit = max(float(np.dot(centre - eye, forward)) + radius, 1e-30) * 1.0001 + 1e-30
    far = cam.far if cam.far is not None else far_fit
    if cam.near is not None:
        near = cam.near
    else:
        near = far * 1e-10 if cam.type == "perspective" else 0.0
    if cam.far is None and far <= near:
        far = near * 2.0
    return near, far


def camera_frame(cam: Camera, width: int, height: int, bounds=None) -> CameraFrame:
    """Resolve a :class:`Camera` for an image of ``width`` x ``height`` pixels."""
    view, s, u, f = look_at(cam.position, cam.target, cam.up)
    eye = np.asarray(cam.position, dtype=np.float64)
    near, far = clip_range(cam, eye, f, bounds)
    aspect = width / height
    proj = np.zeros((4, 4))
    if cam.type == "perspective":
        t = math.tan(math.radians(cam.fov) / 2.0)
        # OpenGL glFrustum/gluPerspective: w_clip = -z_eye
        proj[0, 0] = 1.0 / (t * aspect)
        proj[1, 1] = 1.0 / t
        proj[2, 2] = (far + near) / (near - far)
        proj[2, 3] = 2.0 * far * near / (near - far)
        proj[3, 2] = -1.0
        half = t
    else:
        half = cam.height / 2.0
        # OpenGL glOrtho: w_clip = 1
        proj[0, 0] = 1.0 / (half * aspect)
        proj[1, 1] = 1.0 / half
        proj[2, 2] = -2.0 / (far - near)
        proj[2, 3] = -(far + near) / (far - near)
        proj[3, 3] = 1.0
    return CameraFrame(eye=eye, right=s, up=u, forward=f, view=view, proj=proj, width=width,
                       height=height, near=near, far=far, perspective=cam.type == "perspective", half_h=half)


def image_plane(frame: CameraFrame, x: np.ndarray, y: np.ndarray, dtype=np.float64, ops=None):
    """Camera-plane coordinates of sample centres given in pixel units (``x = j + 0.5``, ``y = i + 0.5``).

    ``x_ndc = 2 x / W - 1`` and ``y_ndc = 1 - 2 y / H``, scaled
    to ``(x_ndc tan(fov/2) aspect, y_ndc tan(fov/2))`` for perspective (the
    ray is ``sx right + sy up + forward``) or by the half extents for
    orthographic views (the ray starts at ``eye + sx right + sy up``).
    numpy arrays take the map's coefficients as ``dtype``; with an ``ops`` of :mod:`adsref.backends.arrays`
    (a drjit kernel) they are its constants of ``x``'s precision.
    """
    (ax, bx), (ay, by) = image_plane_maps(frame)
    t = dtype if ops is None else (lambda value: ops.const(value, x))
    return x * t(ax) + t(bx), y * t(ay) + t(by)


def image_plane_maps(frame: CameraFrame) -> tuple[tuple[float, float], tuple[float, float]]:
    """``((ax, bx), (ay, by))`` of :func:`image_plane`: ``sx = ax x + bx``, ``sy = ay y + by`` (float64)."""
    return ((2.0 * frame.half_h * frame.aspect / frame.width, -frame.half_h * frame.aspect),
            (-2.0 * frame.half_h / frame.height, frame.half_h))
