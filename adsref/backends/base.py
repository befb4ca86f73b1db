"""What a backend provides, stage by stage: the interfaces that the numpy reference and the drjit kernels both
implement, and the one record of a render's backend (:class:`Backend`) that :mod:`adsref.backends.select`
decides and :func:`adsref.render` passes on.

The stages, in the order a render runs them:

- :class:`SetupStage`: transform to clip space, then clip, cull, snap and set up the edge functions
  (:mod:`adsref.pipeline.raster` or :mod:`adsref.backends.drjit_setup`; the same numbers);
- :class:`SpanSolver`: a band's visibility buffer (:class:`adsref.backends.drjit_raster.SpanKernel`; numpy's
  span solver inside :func:`adsref.pipeline.raster.rasterize_spans` where there is none);
- :class:`SampleShading`: the visible samples of each band shaded into images
  (:class:`adsref.backends.numpy_shading.NumpyShading`, or a drjit sample kernel of
  :mod:`adsref.backends.drjit_phong` and :mod:`adsref.backends.drjit_modes`);
- :class:`Resolve`: supersampled bands box-filtered into the film by the backend itself
  (:class:`adsref.backends.drjit_resolve.KernelResolve`; numpy's box filter in :mod:`adsref.pipeline.film`
  otherwise);
- :class:`DepthDrawing`: who draws each shadow map's coverage (:mod:`adsref.shadows.maps` or
  :mod:`adsref.backends.drjit_depth`);
- :class:`Ops`: the array namespace the lighting and shadow maths are written over
  (:mod:`adsref.backends.arrays`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np


class Ops(Protocol):
    """The array namespace of :mod:`adsref.backends.arrays` (numpy (3, N) rows or drjit component lists)."""

    name: str

    def select(self, cond, a, b): ...
    def sqrt(self, x): ...
    def abs(self, x): ...
    def clip(self, x, lo, hi): ...
    def floor(self, x): ...
    def full_like(self, x, value): ...
    def const(self, value, like=None): ...
    def f32(self, x): ...
    def f64(self, x): ...
    def is_float64(self, x) -> bool: ...
    def rint(self, x): ...
    def int64(self, x): ...
    def int_const(self, value, like=None): ...
    def bits(self, conditions): ...
    def vector(self, components): ...
    def replace_lanes(self, mask, vec, source): ...

    def index(self, x):
        """Integral floats as integer indices."""

    def gather(self, table, index, active=None):
        """``table[index]`` of a host table (or a backend array)."""

    def restrict(self, mask, arrays) -> tuple:
        """``(active, arrays)``: the work from here on only where ``mask`` holds (numpy: those elements taken;
        drjit: every lane kept, with the mask)."""

    def extend(self, active, values, like, fill):
        """``values`` where ``active`` (:meth:`restrict`'s) holds, ``fill`` elsewhere."""


class SetupStage(Protocol):
    """Triangle setup: :func:`adsref.pipeline.raster.transform` and :func:`adsref.pipeline.raster.setup`."""

    def transform(self, vertices: np.ndarray, frame) -> tuple[np.ndarray, np.ndarray]:
        """Clip-space vertices (V, 4) and view depths (V,)."""

    def setup(self, clip: np.ndarray, view_z: np.ndarray, faces: np.ndarray, width: int, height: int,
              cull_back: bool = True, perspective: bool = True):
        """The clipped, culled, snapped :class:`adsref.pipeline.raster.Triangles` with their edge functions."""


class SpanSolver(Protocol):
    """The raster stage on the kernels: per band the visible spans, or the whole visibility buffer."""

    def spans(self, tri: np.ndarray, counts: np.ndarray, first_row: np.ndarray, r0: int, width: int):
        """``(triangle, first pixel, length)`` of the covered spans, as numpy's span solver gives them."""

    def visibility(self, r0: int, r1: int, width: int, perspective: bool, on_device: bool = False):
        """The visibility buffer of image rows ``r0..r1`` (flat int32, raster triangle or -1): numpy, or with
        ``on_device`` the backend's own array (for a sample shading whose ``device_visibility`` says it reads
        those: no copy to the host and back)."""


class Resolve(Protocol):
    """A backend's own box filter of supersampled bands into the film."""

    def shaded(self, samples: list) -> list: ...
    def resolve(self, band: tuple[int, int], vis, samples: list | None = None) -> None: ...
    def collect(self) -> tuple[list[np.ndarray], np.ndarray, np.ndarray, int]: ...


class FilmMaps(Protocol):
    """A backend's own coverage, object-id and mask maps of a render at ``ssaa = 1``, made as it shades."""

    def collect(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(coverage, object_id, mask)``, flat, once the images are finished."""


class SampleShading(Protocol):
    """Sample shading, band by band.  ``needs_spans``: whether the rasterizer must produce span lists;
    ``threaded``: whether :meth:`shade` may run on the band's worker thread; ``device_visibility``: whether
    :meth:`shade` (and the backend's :class:`Resolve`) take the span solver's own visibility arrays
    (``SpanSolver.visibility(..., on_device=True)``) as well as numpy ones."""

    name: str
    needs_spans: bool
    threaded: bool
    device_visibility: bool

    def images(self, count: int, layers: bool) -> list:
        """Zeroed (count, 3) images to shade into: rgb, then ambient, diffuse and specular with ``layers``."""

    def shade(self, vis, spans, first: int, width: int, images: list, offset: int = 0) -> None:
        """The samples ``first + i`` of a band (visibility buffer ``vis``, span list ``spans``, rows of ``width``
        samples) into ``images`` at ``first + i - offset``."""

    def finish(self, images: list) -> tuple[list[np.ndarray], int]:
        """The images as numpy arrays, and how many colours were not finite."""

    def film_maps(self, count: int, obj_of: np.ndarray | None, dtype) -> FilmMaps | None:
        """At ``ssaa = 1``: the backend's own :class:`FilmMaps` of ``count`` pixels (``obj_of`` each raster
        triangle's object then -1, None for one object; ``dtype`` the ids'), or None for the film's numpy ones."""

    def resolver(self, rs, layers: bool, tri_object: np.ndarray) -> Resolve | None:
        """For ``ssaa > 1``: the backend's own :class:`Resolve`, or None for the film's numpy box filter."""


class MapKernel(Protocol):
    """The kernel drawing of one shadow map's set-up triangles."""

    dr: Any     # the drjit module (the kernel's lookups draw rectangles of the map with it too)

    def draw(self, r0: int, r1: int, out: np.ndarray) -> None:
        """Rows ``r0..r1`` of the map's visibility buffer into ``out`` ((r1 - r0, size) int32)."""


class MapDrawer(Protocol):
    """The drawing of one shadow map: the setup stage of its triangles, and the kernel that draws their coverage
    (None: numpy's rasterizer, :func:`adsref.shadows.maps.coverage`)."""

    setup_stage: SetupStage

    def kernel_for(self, tris, size: int) -> MapKernel | None: ...


class DepthDrawing(Protocol):
    """Who draws the shadow maps of a render: per map of ``size`` x ``size`` texels its :class:`MapDrawer`."""

    def drawer(self, size: int) -> MapDrawer: ...


@dataclass(frozen=True)
class Backend:
    """The backend of one render, decided once by :func:`adsref.backends.select.decide` and
    :func:`adsref.backends.select.stages`.

    ``name`` and ``note`` go to ``stats["backend"]`` and ``stats["backend_note"]`` (why not the kernel);
    ``setup`` sets the triangles up; ``depth`` draws the shadow maps; ``span_solver`` is the kernels' raster
    stage (None: numpy's); ``shading`` shades the samples (None until :func:`~adsref.backends.select.stages`
    has chosen it from the scene's shader); ``memory`` is the memory model of the budget
    (:mod:`adsref.pipeline.budget`: ``"numpy"`` or ``"drjit"``); ``requested`` the resolved request
    (``"auto"``, ``"numpy"`` or ``"drjit"``)."""

    name: str
    note: str
    requested: str
    memory: str
    setup: SetupStage
    depth: DepthDrawing
    shading: SampleShading | None = None
    span_solver: SpanSolver | None = None
