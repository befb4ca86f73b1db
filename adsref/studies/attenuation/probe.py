"""The attenuation study's fits, made by :func:`adsref.fit` on a probe scene: one tile per probed distance.

The probe scene: an orthographic camera looks straight down on a grid of cells, one pixel each; under the cell
of distance ``d_k`` lies a horizontal tile (two triangles covering exactly that cell) at the depth where its
centre is ``d_k`` from the point light, which hangs over the grid's centre (cells of 0.2 mm, so even the
1 cm tile is under the light: ``cos_k = (y_L - y_k) / d_k`` near 1).  adsref shades each pixel's centre, the
tile's centre, so its diffuse value is ``kd I cos_k att(d_k)``.  The target image puts Mitsuba's probed law
there: ``kd I cos_k ref(d_k)`` (:func:`adsref.studies.attenuation.measure.mitsuba_inverse_square`).  So the
fit's per-pixel relative residual is the study's ``e(d) = att(d) / ref(d) - 1``, and with metric ``relmse``
(``(m - t)^2 / (t^2 + 0.01)``) and a light of intensity ``I = 10^8`` (every target value is then at least
``10^8 * 10^-4``: the 0.01 weighs ``10^-10`` relative) the fit's objective is the study's least squares in
relative error, summed over the probed distances (log-spaced: every octave weighs the same).
"""

from __future__ import annotations

import math

import numpy as np

from adsref.scene.model import Camera, Material, MeshData, PointLight, RenderSettings, Scene, SceneObject

INTENSITY = 1e8     # the light's colour and the target's scale (relmse's 0.01 then negligible)
CELL = 2e-4         # metres: the grid's cell, one pixel
LIGHT_Y = 0.0       # the light's height; tiles lie below it
RESTARTS = 10       # fits from the last answer, at most


def _grid(n: int) -> tuple[int, np.ndarray, np.ndarray]:
    """The grid's side ``g`` and each distance's cell (row, column)."""
    g = max(1, math.ceil(math.sqrt(n)))
    k = np.arange(n)
    return g, k // g, k % g


def tiles(d: np.ndarray) -> tuple[MeshData, np.ndarray, np.ndarray, int]:
    """The tiles' mesh, each tile's pixel (flat index in the g x g image), its cosine at the light, and ``g``."""
    g, row, col = _grid(len(d))
    cx = (col + 0.5 - g / 2) * CELL      # the cell's centre: x to the right, z downwards in the image
    cz = (row + 0.5 - g / 2) * CELL
    rho2 = cx * cx + cz * cz
    depth = np.sqrt(np.maximum(np.asarray(d, dtype=np.float64) ** 2 - rho2, 0.0))
    y = LIGHT_Y - depth
    h = CELL / 2
    corners = np.array([(-h, -h), (h, -h), (h, h), (-h, h)])
    v = np.empty((len(d), 4, 3))
    v[:, :, 0] = cx[:, None] + corners[None, :, 0]
    v[:, :, 1] = y[:, None]
    v[:, :, 2] = cz[:, None] + corners[None, :, 1]
    base = 4 * np.arange(len(d))[:, None]
    faces = np.concatenate([base + [0, 2, 1], base + [0, 3, 2]]).reshape(-1, 3)   # counter-clockwise from +y
    return MeshData(vertices=v.reshape(-1, 3), faces=faces.astype(np.int64)), row * g + col, depth / d, g


def probe_scene(d: np.ndarray, attenuation, colour: float = INTENSITY) -> tuple[Scene, np.ndarray, np.ndarray]:
    """The probe scene of distances ``d`` with the light's ``attenuation`` and grey ``colour``; also each
    distance's pixel and cosine."""
    mesh, pixel, cos, g = tiles(d)
    depth = float(np.max(d)) * 1.1
    scene = Scene(render=RenderSettings(width=g, height=g, shading="phong", ssaa=1),
                  camera=Camera(position=(0.0, LIGHT_Y + 1.0, 0.0), target=(0.0, LIGHT_Y, 0.0), up=(0.0, 0.0, -1.0),
                                type="orthographic", height=g * CELL, near=0.5, far=depth + 1.0),
                  objects=(SceneObject(mesh=mesh, material=Material(ambient=(0.0, 0.0, 0.0), diffuse=(1.0, 1.0, 1.0),
                                                                    specular=(0.0, 0.0, 0.0), vertex_colors=())),),
                  lights=(PointLight(position=(0.0, LIGHT_Y, 0.0), color=(colour,) * 3, attenuation=attenuation),),
                  source="<attenuation probe>")
    return scene, pixel, cos


def probe_target(scene: Scene, pixel: np.ndarray, cos: np.ndarray, ref: np.ndarray):
    """Mitsuba's law on the tiles: ``INTENSITY cos_k ref(d_k)`` at each tile's pixel (kd = 1), valid there only."""
    from adsref.fitting.targets import Target

    g = scene.render.width
    rgb = np.zeros((g * g, 3))
    rgb[pixel] = (INTENSITY * cos * ref)[:, None]
    valid = np.zeros(g * g, dtype=bool)
    valid[pixel] = True
    return Target(rgb.reshape(g, g, 3), valid.reshape(g, g), ("diffuse",), 1.0, False,
                  "Mitsuba's point light, probed (the study's distance law on the probe tiles)")


def fit_probe(d: np.ndarray, ref: np.ndarray, attenuation, keys, colour: float = INTENSITY):
    """:func:`adsref.fit` of ``keys`` on the probe scene of ``d`` against Mitsuba's ``ref`` (metric relmse),
    started again from its own answer until a start is its answer (at most :data:`RESTARTS` times: scipy's
    trust-region solver can stop early beside a bound, where its step test is in the bound-scaled variables);
    returns the last FitResult and the relative error per distance of its final render, ``final / target - 1``."""
    from adsref.fitting.run import fit

    scene, pixel, cos = probe_scene(d, attenuation, colour)
    target = probe_target(scene, pixel, cos, ref)
    for _ in range(RESTARTS):
        res = fit(scene, keys, target, metric="relmse", mask="covered")
        if res.iterations <= 2 or res.final["relmse"] >= res.initial["relmse"]:
            break
        scene = res.scene
    final = res.images["final"].reshape(-1, 3)[pixel, 0]
    return res, final / target.rgb.reshape(-1, 3)[pixel, 0] - 1.0


def fit_scale(d: np.ndarray, ref: np.ndarray, attenuation, a: np.ndarray) -> tuple[float, np.ndarray]:
    """The best light scale ``s`` for ``min sum (s att / ref - 1)^2``: the light's colour fitted (from the
    closed form's start ``sum q / sum q^2``, ``q = a / ref``, ``a`` the model's law); returns ``(s, e)``.  A
    model that is 0 over all of ``d`` has no scale (nan, ``e = -1``)."""
    q = a / ref
    if not np.any(q > 0):
        return float("nan"), np.full_like(q, -1.0)
    s0 = float(np.sum(q) / np.sum(q * q))
    res, e = fit_probe(d, ref, attenuation, ["lights[0].color"], INTENSITY * s0)
    return float(np.mean(res.params["lights[0].color"])) / INTENSITY, e


def fit_polynomial(d: np.ndarray, ref: np.ndarray, a0: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """The lecture's ``1 / (a0 + a1 d + a2 d^2)`` fitted to ``ref`` (coefficients >= 0, the fit's bounds).

    ``a0 = None`` fits all three, from ``[0.1, 0.1, 1]``, as the light's scale ``s`` and ``b0``, ``b1`` of
    ``s / (b0 + b1 d + d^2)`` (the same family: ``a = (b0, b1, 1) / s``; fitted as ``attenuation[2]`` itself,
    scipy's bound scaling, by the distance to the schema's 1e30 ceiling, all but froze ``a0`` and ``a1`` in the
    mid range).  A number fixes ``a0`` and the light's intensity: ``a1``, ``a2`` from ``[0.1, 1]``.  Returns
    ``(coefficients, relative error per distance)``."""
    if a0 is None:
        res, e = fit_probe(d, ref, (0.1, 0.1, 1.0), ["lights[0].color", "lights[0].attenuation[0]",
                                                     "lights[0].attenuation[1]"])
        s = float(np.mean(res.params["lights[0].color"])) / INTENSITY
        return np.array([res.params["lights[0].attenuation[0]"], res.params["lights[0].attenuation[1]"], 1.0]) / s, e
    res, e = fit_probe(d, ref, (a0, 0.1, 1.0), ["lights[0].attenuation[1]", "lights[0].attenuation[2]"])
    return np.array([a0, res.params["lights[0].attenuation[1]"], res.params["lights[0].attenuation[2]"]]), e
