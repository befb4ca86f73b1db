"""The Gouraud, flat and unlit shading modes as drjit kernels: after shading (numpy, float64, on the host:
per vertex or per triangle), what is left per sample is interpolation or a lookup, which the kernel does
without a span list, so drjit's span solver serves these modes too.  The same planes and tables as the numpy
shaders (:mod:`adsref.shaders.gouraud`, :mod:`adsref.shaders.flat`, :mod:`adsref.shaders.unlit`), from the typed
record they hand over (:class:`adsref.shaders.context.SampleInputs`)."""

from __future__ import annotations

import numpy as np

from adsref.backends.drjit_samples import SampleKernel
from adsref.shaders.context import SampleInputs


class GouraudKernel(SampleKernel):
    """Interpolated vertex colours, clamped at 0 (float32 plane rounding), as :class:`GouraudShader`."""

    def __init__(self, dr, inputs: SampleInputs):
        super().__init__(dr, inputs.planes, inputs.materials, inputs.frame)

    def layers(self, s):
        c = [self.dr.maximum(v, 0.0) for v in self._attribute(s, "layers")]
        return tuple(c[0:3]), tuple(c[3:6]), tuple(c[6:9])


class FlatKernel(SampleKernel):
    """Each raster triangle's three layers (R, 9), looked up per sample, as :class:`FlatShader`."""

    def __init__(self, dr, inputs: SampleInputs):
        super().__init__(dr, None, inputs.materials, inputs.frame)
        self.table = self.L.Float(np.ascontiguousarray(inputs.table, dtype=np.float32).ravel())

    def layers(self, s):
        g = [self.dr.gather(self.L.Float, self.table, s.t * 9 + j) for j in range(9)]
        return tuple(g[0:3]), tuple(g[3:6]), tuple(g[6:9])


class UnlitKernel(SampleKernel):
    """``kd`` in the diffuse layer, ambient and specular 0, as :class:`UnlitShader`."""

    def __init__(self, dr, inputs: SampleInputs):
        super().__init__(dr, inputs.planes, inputs.materials, inputs.frame)

    def layers(self, s):
        kd = self.material(s, "kd")
        zero = self.dr.zeros(self.L.Float, self.dr.width(s.t))
        return (zero, zero, zero), tuple(c + zero for c in kd), (zero, zero, zero)
