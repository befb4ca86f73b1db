"""The array operations the lighting equations are written in, once, for numpy and for drjit.

The lighting equations (:mod:`adsref.lights`, :mod:`adsref.shaders.ads`) take
an ``ops`` object of this module and never name numpy or drjit themselves, as
Mitsuba 3 writes ``falloff_curve`` once with ``dr::select`` for every variant
(src/emitters/spot.cpp).  With :data:`NUMPY` the equations run eagerly on numpy
arrays (the reference); with a :class:`DrjitArrays` they are recorded into a
drjit LLVM kernel (:mod:`adsref.backends.drjit_phong`).

Vectors are tuples of three component arrays ``(x, y, z)``; a component may be
an array or a Python float (a constant, broadcast).  Scene values enter through
:meth:`const`: a Python float for numpy (NEP 50 keeps the array's dtype), an
opaque kernel parameter for drjit (another value reuses the compiled kernel).
Two precisions meet in the equations: light vectors may be computed in float64
(``geometry_precision``) and the shading arithmetic in float32; :meth:`f32` and
:meth:`f64` convert.  Bit-level work on float32 (the shadow-ray origin offset of
:func:`adsref.shadows.rays.offset_ray`) uses :meth:`int32` (a truncating
conversion), :meth:`float_as_int` and :meth:`int_as_float` (the bits
reinterpreted, CUDA's ``__float_as_int`` and ``__int_as_float``); the triangle setup
(:mod:`adsref.pipeline.raster.equations`) snaps with :meth:`rint` and :meth:`int64`, clips images with
:meth:`int_const` and builds outcodes with :meth:`bits`.  Where a result leaves the equations, :meth:`vector`
gives each backend's own vector (a (3, N) numpy array, a drjit list), and :meth:`replace_lanes` puts fallback
values into the lanes of a mask (numpy computes them at those lanes only).

A scene value is a host number in a render.  :mod:`adsref.fitting` passes drjit AD scalars instead (the parameters
it fits), so the host derivations of scene values go through :meth:`cos` and :meth:`radians` (numpy's on a host
number, drjit's on an array) and :meth:`DrjitArrays.const` hands an array on as it is: the derivatives then flow
through the same equations.

Where only some elements need the rest of a computation (the points inside a
shadow map), :meth:`restrict` and :meth:`extend` say how each backend skips the
others: numpy gathers those elements and works on them alone (the index array
is the "active" set), drjit keeps every lane of its kernel and a mask.
:meth:`gather` reads a table (a host array, uploaded for drjit) at integer
indices; :meth:`floor` and :meth:`index` turn texel coordinates into indices.
"""

from __future__ import annotations

import numpy as np


class NumpyArrays:
    """numpy: eager arrays.  Run the equations under ``np.errstate(all="ignore")``: an overflow beyond float32
    becomes inf, which the renderer reports and clamps (a division by a zero length is masked by ``select``)."""

    name = "numpy"
    select = staticmethod(np.where)
    maximum = staticmethod(np.maximum)
    minimum = staticmethod(np.minimum)
    clip = staticmethod(np.clip)
    sqrt = staticmethod(np.sqrt)
    abs = staticmethod(np.abs)
    log2 = staticmethod(np.log2)
    exp2 = staticmethod(np.exp2)
    atan2 = staticmethod(np.arctan2)
    power = staticmethod(np.power)
    full_like = staticmethod(np.full_like)
    cos = staticmethod(np.cos)            # of scene values (angles), on the host
    radians = staticmethod(np.radians)
    floor = staticmethod(np.floor)

    @staticmethod
    def const(value, like=None):
        """A scene value as a weak Python float (keeps ``like``'s dtype under numpy's NEP 50 rules)."""
        return float(value)

    @staticmethod
    def f32(x):
        return x.astype(np.float32, copy=False) if isinstance(x, np.ndarray) else x

    @staticmethod
    def f64(x):
        return x.astype(np.float64, copy=False) if isinstance(x, np.ndarray) else x

    @staticmethod
    def is_float64(x) -> bool:
        return isinstance(x, np.ndarray) and x.dtype == np.float64

    @staticmethod
    def int32(x):
        """float32 -> int32, truncated towards zero (C's cast)."""
        return x.astype(np.int32)

    @staticmethod
    def float_as_int(x):
        """The bits of float32 ``x`` as int32 (a view, no copy)."""
        return x.view(np.int32)

    @staticmethod
    def int_as_float(x):
        """The bits of int32 ``x`` as float32 (a view, no copy)."""
        return x.view(np.float32)

    @staticmethod
    def bits(conditions):
        """uint8 flags: bit k set where ``conditions[k]`` holds (an iterable of bool arrays, at most 8)."""
        code = None
        for bit, cond in enumerate(conditions):
            if code is None:
                code = np.zeros(np.shape(cond), dtype=np.uint8)
            code |= cond.astype(np.uint8) << bit
        return code

    rint = staticmethod(np.rint)

    @staticmethod
    def int64(x):
        """float64 -> int64 (integral values, as :meth:`rint` gives them)."""
        return x.astype(np.int64)

    @staticmethod
    def int_const(value, like=None):
        """An integer scene value (an image size) as a Python int."""
        return int(value)

    @staticmethod
    def vector(components):
        """A (3, N) array of three components (three floats: a (3, 1) float32 column)."""
        if all(isinstance(c, float) for c in components):
            return np.array(components, dtype=np.float32)[:, None]
        return np.stack(components)

    @staticmethod
    def replace_lanes(mask, vec, source):
        """``vec`` (three component arrays) with the lanes where ``mask`` holds replaced by ``source(mask)``,
        (3, M) values at those lanes only, computed only where any lane is masked (in place)."""
        if np.any(mask):
            values = source(mask)
            for c, v in zip(vec, values):
                c[mask] = v
        return vec

    @staticmethod
    def index(x):
        """Integral floats ``x`` (:meth:`floor`'s) as int64 indices."""
        return x.astype(np.int64)

    @staticmethod
    def gather(table, index, active=None):
        """``table[index]`` of a host array ``table`` (``active``, the :meth:`restrict` set, is implied)."""
        return np.take(table, index)

    @staticmethod
    def restrict(mask, arrays):
        """``(active, arrays)``: the indices where ``mask`` holds and each array (None passed on) taken there."""
        active = np.flatnonzero(mask)
        return active, tuple(None if a is None else np.take(a, active) for a in arrays)

    @staticmethod
    def extend(active, values, like, fill):
        """``values`` at the :meth:`restrict` set ``active``, ``fill`` elsewhere (float64, ``like``'s length)."""
        out = np.full(len(like), fill)
        out[active] = values
        return out


NUMPY = NumpyArrays()


def _host_number(x) -> bool:
    """Whether ``x`` is a number on the host (Python's or numpy's), not a drjit array."""
    return isinstance(x, (int, float, np.number))


class DrjitArrays:
    """drjit's LLVM arrays (``drjit.llvm``): operations are recorded, then compiled into one kernel."""

    name = "drjit"

    def __init__(self, dr, L):
        self.dr, self.L = dr, L
        self.select, self.maximum, self.minimum = dr.select, dr.maximum, dr.minimum
        self.clip, self.sqrt, self.abs = dr.clip, dr.sqrt, dr.abs
        self.log2, self.exp2, self.atan2, self.power = dr.log2, dr.exp2, dr.atan2, dr.power
        self.floor = dr.floor

    def full_like(self, x, value):
        """An array of ``value`` of ``x``'s type and width."""
        return self.dr.full(type(x), value, self.dr.width(x))

    def const(self, value, like=None):
        """An opaque scalar of ``like``'s type (float32 by default): a kernel parameter, not a literal.  A drjit
        array (a parameter :mod:`adsref.fitting` differentiates) is handed on, in ``like``'s precision."""
        t = self.L.Float64 if type(like) is self.L.Float64 else self.L.Float
        if _host_number(value):
            return self.dr.opaque(t, float(value))
        return value if type(value) is t else t(value)

    def cos(self, x):
        """``cos`` of a scene value: numpy's on a host number (the constant numpy's shader computes), drjit's on
        an array."""
        return np.cos(x) if _host_number(x) else self.dr.cos(x)

    def radians(self, x):
        """Degrees to radians of a scene value (numpy's on a host number)."""
        return np.radians(x) if _host_number(x) else x * (np.pi / 180.0)

    def f32(self, x):
        return self.L.Float(x) if not isinstance(x, self.L.Float) else x

    def f64(self, x):
        return self.L.Float64(x) if not isinstance(x, self.L.Float64) else x

    def is_float64(self, x) -> bool:
        return isinstance(x, self.L.Float64)

    def int32(self, x):
        """float32 -> int32, truncated towards zero (drjit's cast, LLVM ``fptosi``)."""
        return self.L.Int32(x)

    def float_as_int(self, x):
        """The bits of float32 ``x`` as int32 (``reinterpret_array``)."""
        return self.dr.reinterpret_array(self.L.Int32, x)

    def int_as_float(self, x):
        """The bits of int32 ``x`` as float32 (``reinterpret_array``)."""
        return self.dr.reinterpret_array(self.L.Float, x)

    def bits(self, conditions):
        """UInt32 flags: bit k set where ``conditions[k]`` holds."""
        U = self.L.UInt32
        code = U(0)
        for bit, cond in enumerate(conditions):
            code |= self.dr.select(cond, U(1 << bit), U(0))
        return code

    def rint(self, x):
        """Round to the nearest integer, ties to even (numpy's ``rint``)."""
        return self.dr.round(x)

    def int64(self, x):
        return self.L.Int64(x)

    def int_const(self, value, like):
        """An opaque integer of ``like``'s type: a kernel parameter (another image size reuses the kernel)."""
        return self.dr.opaque(type(like), int(value))

    def vector(self, components):
        """The components as a list (floats as float32 arrays of width 1)."""
        return [self.L.Float(c) if isinstance(c, (int, float)) else c for c in components]

    def replace_lanes(self, mask, vec, source):
        """``vec`` with the lanes where ``mask`` holds taken from ``source(mask)`` (gathered where ``mask``)."""
        return [self.dr.select(mask, v, c) for c, v in zip(vec, source(mask))]

    def index(self, x):
        """Integral floats ``x`` (:meth:`floor`'s) as Int32 indices."""
        return self.L.Int32(x)

    def array(self, a: np.ndarray):
        """A host array uploaded, flat: float64 as Float64, float32 as Float, uint32 as UInt32, bool as Bool,
        other integers as Int32."""
        a = np.ascontiguousarray(a).ravel()
        kind = {np.dtype(np.float64): self.L.Float64, np.dtype(np.float32): self.L.Float,
                np.dtype(np.uint32): self.L.UInt32, np.dtype(bool): self.L.Bool}.get(a.dtype)
        return kind(a) if kind is not None else self.L.Int32(a.astype(np.int32))

    def gather(self, table, index, active=True):
        """``table[index]`` (``table`` a host array, uploaded by :meth:`array`, or a drjit one), where ``active``."""
        table = self.array(table) if isinstance(table, np.ndarray) else table
        return self.dr.gather(type(table), table, index, active)

    def restrict(self, mask, arrays):
        """``(mask, arrays)``: every lane is kept; outside ``mask`` each array (None passed on) reads 0, so that
        no lane converts an out-of-range float to an index."""
        return mask, tuple(None if a is None else self.dr.select(mask, a, 0) for a in arrays)

    def extend(self, active, values, like, fill):
        """``values`` where the mask ``active`` holds, ``fill`` elsewhere."""
        return self.dr.select(active, values, fill)


# -- vector helpers on (x, y, z) tuples, for either backend ---------------------------------------------------

def dot(a, b):
    """``a . b`` of component tuples."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def cross(a, b):
    """``a x b`` of component tuples."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def normalize(ops, v):
    """``(v / |v|, |v|^2, 1 / |v|)``; a zero vector stays zero and gets ``1 / |v| = 0`` (no NaN)."""
    n2 = dot(v, v)
    inv = ops.select(n2 > 0, 1.0 / ops.sqrt(n2), 0.0)
    return tuple(c * inv for c in v), n2, inv


def choose(ops, index, choices):
    """Per element, ``choices[index]`` (integer ``index``), as a chain of ``select`` (on numpy faster than
    ``np.choose`` for a few choices)."""
    out = choices[-1]
    for k in range(len(choices) - 2, -1, -1):
        out = ops.select(index == k, choices[k], out)
    return out


def const_vec(ops, v, like=None):
    """A host vector (three floats) as kernel constants (or Python floats for numpy)."""
    return tuple(ops.const(c, like) for c in v)
