"""The specular study's measurements: a column of spheres rendered by adsref (the ADS lobes, a Lambert sphere)
and by Mitsuba (microfacet references, analytic spheres) over the phase angles, turned into Bond albedos;
the ``adsphong`` cross-check, the resolution study and the picture strip."""

from __future__ import annotations

import dataclasses
import math
from time import perf_counter

import numpy as np

from adsref.harness.mitsuba import DIRECT_DELTA
from adsref.pipeline.render import render
from adsref.scene.load import scene_from_dict
from adsref.scene.model import Scene
from adsref.studies.specular.theory import (ADS_MODELS, IOR, MI_MODELS, RHO, albedo_from_intensities,
                                            beckmann_alpha, icosphere_cross_section)

SPACING = 2.25            # sphere centres along y, in radii (no sphere shadows or hides another)
STRIP_ALPHA = 45.0        # phase angle of the picture strip
CROSS_MAX_ALPHA = 135.0   # the adsref / Mitsuba cross-check compares I(alpha) up to here (then: shadow terminator)


@dataclasses.dataclass(frozen=True)
class Config:
    """One run's sizes.  ``n_alpha``: Clenshaw-Curtis intervals over [0, 180] deg; ``radius_px``: the sphere's
    radius in pixels; ``convergence``: (radius_px, ssaa, subdivisions) of the resolution study."""

    ps: tuple
    n_alpha: int
    radius_px: int
    ssaa: int
    subdivisions: int
    mi_radius_px: int
    mi_spp: int
    cross_ps: tuple
    cross_radius_px: int
    cross_spp: int
    cross_subdivisions: int
    convergence: tuple
    convergence_ps: tuple
    strip_ps: tuple
    strip_radius_px: int
    quad: tuple              # (n_theta, n_psi, n_beta) of the quadrature


FULL = Config(ps=(1, 2, 5, 10, 20, 50, 100, 200, 500, 1000), n_alpha=24, radius_px=128, ssaa=4, subdivisions=6,
              mi_radius_px=128, mi_spp=64, cross_ps=(10, 100), cross_radius_px=64, cross_spp=16,
              cross_subdivisions=6, convergence=((32, 2, 4), (64, 2, 5), (128, 4, 6), (256, 4, 6)),
              convergence_ps=(100, 1000), strip_ps=(10, 100, 1000), strip_radius_px=96, quad=(128, 160, 80))
QUICK = Config(ps=(1, 10, 100), n_alpha=8, radius_px=40, ssaa=2, subdivisions=4,
               mi_radius_px=24, mi_spp=8, cross_ps=(10,), cross_radius_px=16, cross_spp=4,
               cross_subdivisions=3, convergence=((20, 2, 3), (40, 2, 4)), convergence_ps=(100,),
               strip_ps=(10, 100), strip_radius_px=32, quad=(48, 64, 32))


# ---------------------------------------------------------------------------------------------------------
# the sphere column: spheres along y, one per lobe, camera on +z, the light in the xz-plane


def towards_light(alpha_deg: float) -> np.ndarray:
    """The unit vector towards the light at phase angle ``alpha`` (the camera looks along -z)."""
    a = math.radians(alpha_deg)
    return np.array([math.sin(a), 0.0, math.cos(a)])


@dataclasses.dataclass(frozen=True)
class Column:
    """``n`` unit spheres along y (sphere ``k`` at ``y = ((n-1)/2 - k) SPACING``), each in its own band of
    ``band`` image rows (band ``k`` from the top); the image is ``band`` x ``n band`` pixels."""

    n: int
    radius_px: int

    @property
    def band(self) -> int:
        return int(round(SPACING * self.radius_px))

    @property
    def height(self) -> float:   # the orthographic view's world height
        return self.n * SPACING

    @property
    def pixel_area(self) -> float:
        return (SPACING / self.band) ** 2

    def y(self, k: int) -> float:
        return ((self.n - 1) / 2 - k) * SPACING

    def intensities(self, img: np.ndarray) -> np.ndarray:
        """Per sphere: sum of radiance x pixel area (channel 0; the scenes are grey)."""
        L = np.asarray(img, dtype=np.float64)[..., 0]
        return L.reshape(self.n, self.band, -1).sum(axis=(1, 2)) * self.pixel_area


def ads_column(lobes, model: str, radius_px: int, ssaa: int, subdivisions: int) -> tuple[Scene, Column]:
    """An adsref scene of the column: ``lobes`` lists shininess values (``ks = 1``, ``ka = kd = 0``) or None
    (the Lambert sphere, ``kd = RHO``); one directional light of colour 1 (set per phase angle)."""
    col = Column(len(lobes), radius_px)
    objs = []
    for k, p in enumerate(lobes):
        mat = ({"ambient": 0, "diffuse": RHO, "specular": 0} if p is None else
               {"ambient": 0, "diffuse": 0, "specular": 1, "shininess": float(p)})
        objs.append({"mesh": "sphere", "radius": 1.0, "subdivisions": subdivisions, "translate": [0, col.y(k), 0],
                     "material": mat})
    scene = scene_from_dict({
        "render": {"width": col.band, "height": col.n * col.band, "ssaa": ssaa, "specular_model": model},
        "camera": {"type": "orthographic", "position": [0, 0, 5], "target": [0, 0, 0], "up": [0, 1, 0],
                   "height": col.height},
        "objects": objs,
        "lights": [{"type": "directional", "direction": [0, 0, -1], "color": 1}],
    })
    return scene, col


def lit(scene: Scene, alpha_deg: float) -> Scene:
    """``scene`` with its directional light at phase angle ``alpha`` (the objects, hence the cached geometry,
    are kept)."""
    light = dataclasses.replace(scene.lights[0], direction=tuple(float(x) for x in -towards_light(alpha_deg)))
    return dataclasses.replace(scene, lights=(light,))


def render_ads(scene: Scene, col: Column, alphas_deg, say=None) -> np.ndarray:
    """``I[j, k]``: sphere ``k``'s radiant intensity at phase angle ``alphas_deg[j]`` (0 at 180 deg, not rendered)."""
    out = np.zeros((len(alphas_deg), col.n))
    for j, a in enumerate(alphas_deg):
        if a >= 180.0 - 1e-9:
            continue
        out[j] = col.intensities(render(lit(scene, a), layers=False).rgb)
    return out


# ---------------------------------------------------------------------------------------------------------
# Mitsuba


def mi_bsdf(kind: str, p: float | None, alpha_b: float | None = None) -> dict:
    """The Mitsuba BSDF dict of a reference lobe at matched roughness (``alpha_b`` overrides the match)."""
    if kind == "lambert":
        return {"type": "diffuse", "reflectance": {"type": "rgb", "value": [RHO] * 3}}
    a = float(beckmann_alpha(p) if alpha_b is None else alpha_b)
    if kind == "roughconductor":
        return {"type": "roughconductor", "material": "none", "distribution": "beckmann", "alpha": a}
    if kind == "roughplastic":
        return {"type": "roughplastic", "distribution": "beckmann", "alpha": a, "int_ior": IOR, "ext_ior": 1.0,
                "diffuse_reflectance": {"type": "rgb", "value": [0.0] * 3}}
    if kind == "principled":
        return {"type": "principled", "base_color": {"type": "rgb", "value": [1.0] * 3}, "metallic": 1.0,
                "roughness": float(math.sqrt(a))}
    raise ValueError(kind)


def mi_column_scene(mi, bsdfs: list[dict], radius_px: int, spp: int, seed: int = 0):
    """A Mitsuba scene of the column with analytic ``sphere`` shapes: orthographic sensor
    (adsref.mitsuba_bridge.orthographic_to_world), box filter, ``multijitter`` sampler, ``direct`` integrator
    with one emitter sample and no BSDF sample (the delta light; Mitsuba 3's ``direct.cpp``), a ``directional``
    emitter of irradiance pi (ADS intensity 1).  Returns (scene, params, column)."""
    from adsref.harness.mitsuba import orthographic_to_world

    T = mi.ScalarTransform4f
    col = Column(len(bsdfs), radius_px)
    W, H = col.band, col.n * col.band
    d = {"type": "scene",
         "integrator": DIRECT_DELTA,
         "sensor": {"type": "orthographic",
                    "to_world": orthographic_to_world(mi, [0, 0, 5], [0, 0, 0], [0, 1, 0], col.height, W, H),
                    "film": {"type": "hdrfilm", "width": W, "height": H, "rfilter": {"type": "box"},
                             "pixel_format": "rgb"},
                    "sampler": {"type": "multijitter", "sample_count": spp, "seed": seed}},
         "light": {"type": "directional", "irradiance": {"type": "rgb", "value": [math.pi] * 3},
                   "to_world": T().look_at(origin=[0, 0, 0], target=[0, 0, -1], up=[0, 1, 0])}}
    for k, b in enumerate(bsdfs):
        d[f"sphere{k}"] = {"type": "sphere", "center": [0.0, col.y(k), 0.0], "radius": 1.0, "bsdf": b}
    scene = mi.load_dict(d)
    return scene, mi.traverse(scene), col


def render_mi(mi, scene, params, col: Column, alphas_deg, spp: int, seed: int = 0, keep=None):
    """``I[j, k]`` from Mitsuba (the light turned by updating its ``to_world``); ``keep``: a phase angle whose
    image is returned too."""
    T = mi.ScalarTransform4f
    out = np.zeros((len(alphas_deg), col.n))
    kept = None
    for j, a in enumerate(alphas_deg):
        if a >= 180.0 - 1e-9:
            continue
        t = towards_light(a)
        params["light.to_world"] = T().look_at(origin=[0, 0, 0], target=(-t).tolist(), up=[0, 1, 0])
        params.update()
        img = np.asarray(mi.render(scene, spp=spp, seed=seed + j), dtype=np.float64)
        out[j] = col.intensities(img)
        if keep is not None and abs(a - keep) < 1e-9:
            kept = img[..., :3]
    return out, kept




# ---------------------------------------------------------------------------------------------------------
# the stages of the study


@dataclasses.dataclass
class Phase:
    """The phase-angle rule: Clenshaw-Curtis nodes ``alphas`` (degrees, ``theta`` radians) and weights ``w``
    over [0, 180] deg, and the nested half rule's weights ``w_half`` (every other angle)."""

    theta: np.ndarray
    alphas: np.ndarray
    w: np.ndarray
    w_half: np.ndarray


def phase_rule(n_alpha: int) -> Phase:
    """:func:`adsref.studies.specular.theory.clenshaw_curtis` with ``n_alpha`` intervals, and its half rule."""
    from adsref.studies.specular.theory import clenshaw_curtis

    theta, w = clenshaw_curtis(n_alpha)
    return Phase(theta, np.degrees(theta), w, clenshaw_curtis(n_alpha // 2)[1])


def ads_albedos(cfg: Config, phase: Phase, timer, say) -> tuple[dict, dict, dict, float]:
    """Every ADS lobe rendered by adsref at every shininess, plus the Lambert sphere (last): ``(I, A, A_half,
    cross_section)``, ``I[m]`` of shape (n_alpha + 1, len(ps) + 1), ``A_half`` by the half rule."""
    lobes = list(cfg.ps) + [None]
    cs = icosphere_cross_section(cfg.subdivisions)
    I_ads, A_ads = {}, {}
    for m in ADS_MODELS:
        with timer("adsref renders"):
            scene, col = ads_column(lobes, m, cfg.radius_px, cfg.ssaa, cfg.subdivisions)
            I_ads[m] = render_ads(scene, col, phase.alphas)
        A_ads[m] = albedo_from_intensities(I_ads[m], phase.w, cs)
        say(f"adsref {m}: A = " + ", ".join(f"{a:.4g}" for a in A_ads[m][:-1]) + f"; Lambert {A_ads[m][-1]:.4f}")
    A_half = {m: albedo_from_intensities(I_ads[m][::2], phase.w_half, cs) for m in ADS_MODELS}
    return I_ads, A_ads, A_half, cs


def mi_albedos(mi, cfg: Config, phase: Phase, F0: float, A_smooth: float, timer, say) -> tuple[dict, dict]:
    """Mitsuba's references at matched roughness, plus its Lambert sphere (last): ``(I, A)``; ``A`` also holds
    roughplastic over F0 and over the smooth dielectric sphere's albedo."""
    I_mi, A_mi = {}, {}
    for m in MI_MODELS:
        with timer("Mitsuba renders"):
            scene_m, params, col_m = mi_column_scene(mi, [mi_bsdf(m, p) for p in cfg.ps] + [mi_bsdf("lambert", None)],
                                                     cfg.mi_radius_px, cfg.mi_spp)
            I_mi[m], _ = render_mi(mi, scene_m, params, col_m, phase.alphas, cfg.mi_spp)
        A_mi[m] = albedo_from_intensities(I_mi[m], phase.w)
        say(f"Mitsuba {m}: A = " + ", ".join(f"{a:.4g}" for a in A_mi[m][:-1]) + f"; Lambert {A_mi[m][-1]:.4f}")
    A_mi["roughplastic_over_f0"] = A_mi["roughplastic"] / F0
    A_mi["roughplastic_over_smooth"] = A_mi["roughplastic"] / A_smooth
    return I_mi, A_mi


@dataclasses.dataclass
class CrossCheck:
    """The same ADS lobe in adsref and in Mitsuba (``adsphong``): table ``rows``, Bond albedos ``A[name] =
    (adsref, Mitsuba)``, the largest ``|I_mitsuba / I_adsref - 1|`` up to :data:`CROSS_MAX_ALPHA`, the value at
    the last rendered angle ``terminator = (alpha, ratio - 1)``, and ``note`` where it could not run."""

    rows: list = dataclasses.field(default_factory=list)
    A: dict = dataclasses.field(default_factory=dict)
    err: float = float("nan")
    terminator: tuple = (float("nan"), float("nan"))
    note: str = ""


def _cross_intensities(cfg: Config, phase: Phase, variant: str):
    """``(I adsref at ssaa 4, I Mitsuba, column)`` of the cross-check's spheres (ADS Phong per ``cross_ps``, and
    Lambert), the same mesh in both."""
    from adsref.harness.mitsuba import render_mitsuba

    sc_x, col_x = ads_column(list(cfg.cross_ps) + [None], "phong", cfg.cross_radius_px, 1, cfg.cross_subdivisions)
    sc_x_aa = dataclasses.replace(sc_x, render=dataclasses.replace(sc_x.render, ssaa=4))
    Ix_ads = np.zeros((len(phase.alphas), col_x.n))
    Ix_mi = np.zeros((len(phase.alphas), col_x.n))
    for j, a in enumerate(phase.alphas):
        if a >= 180.0 - 1e-9:
            continue
        Ix_ads[j] = col_x.intensities(render(lit(sc_x_aa, a), layers=False).rgb)
        Ix_mi[j] = col_x.intensities(render_mitsuba(lit(sc_x, a), spp=cfg.cross_spp, variant=variant,
                                                    quiet=True, seed=j).rgb)
    return Ix_ads, Ix_mi, col_x


def cross_check(cfg: Config, phase: Phase, variant: str, say) -> CrossCheck:
    """The ADS Phong lobe rendered by Mitsuba through adsref.mitsuba_bridge and by adsref; beyond
    :data:`CROSS_MAX_ALPHA` the lit crescent lies on the shadow terminator, where Mitsuba's shadow rays hit the
    polygonal sphere's own facets (the interpolated normal faces the light, the facet does not)."""
    out = CrossCheck()
    try:
        Ix_ads, Ix_mi, col_x = _cross_intensities(cfg, phase, variant)
        cs_x = icosphere_cross_section(cfg.cross_subdivisions)
        Ax_ads, Ax_mi = albedo_from_intensities(Ix_ads, phase.w, cs_x), albedo_from_intensities(Ix_mi, phase.w, cs_x)
        front = (phase.alphas <= CROSS_MAX_ALPHA)[:, None] & (Ix_ads > 0)
        rel = np.where(front, Ix_mi / np.where(Ix_ads > 0, Ix_ads, 1.0) - 1.0, 0.0)
        out.err = float(np.abs(rel).max())
        j_last = int(np.nonzero(phase.alphas < 180.0 - 1e-9)[0][-1])
        out.terminator = (float(phase.alphas[j_last]), float((Ix_mi[j_last] / Ix_ads[j_last] - 1.0).min()))
        for k, p in enumerate(list(cfg.cross_ps) + [None]):
            name = "Lambert" if p is None else f"ADS Phong p = {p}"
            out.A[name] = (float(Ax_ads[k]), float(Ax_mi[k]))
            out.rows.append([name, float(Ax_ads[k]), float(Ax_mi[k]), float(Ax_mi[k] / Ax_ads[k] - 1.0),
                             float(np.abs(rel[:, k]).max())])
    except Exception as exc:   # a Python BSDF may fail in scalar variants (Mitsuba issue 1093)
        out = CrossCheck(note=f"The cross-check could not run in {variant}: {type(exc).__name__}: {exc}")
        say(out.note)
    return out


def convergence(cfg: Config, phase: Phase, quad_phong: np.ndarray) -> list[list]:
    """ADS Phong at the highest shininess values measured at several image sizes and meshes: per row the
    resolution, then per p the albedo and its ratio to the quadrature less 1, then the seconds."""
    ps = list(cfg.ps)
    cps = [p for p in cfg.convergence_ps if p in ps]
    rows = []
    for rpx, ssaa, sub in cfg.convergence:
        sc_c, col_c = ads_column(cps, "phong", rpx, ssaa, sub)
        t0 = perf_counter()
        Ac = albedo_from_intensities(render_ads(sc_c, col_c, phase.alphas), phase.w, icosphere_cross_section(sub))
        sec = perf_counter() - t0
        row = [f"{rpx} px, ssaa {ssaa}, subdivisions {sub}"]
        for k, p in enumerate(cps):
            q = quad_phong[ps.index(p)]
            row += [float(Ac[k]), float(Ac[k] / q - 1.0)]
        rows.append(row + [sec])
    return rows


def picture_strip(mi, cfg: Config, F0: float) -> tuple[dict, Column]:
    """ADS Phong and normalized Phong (adsref, ssaa 4), roughplastic / F0 and roughconductor (Mitsuba) at the
    strip's shininess values, at phase angle :data:`STRIP_ALPHA`."""
    sps = list(cfg.strip_ps)
    strip = {}
    for m in ("phong", "phong_normalized"):
        sc_s, _ = ads_column(sps, m, cfg.strip_radius_px, 4, cfg.subdivisions)
        strip[m] = render(lit(sc_s, STRIP_ALPHA), layers=False).rgb.astype(np.float64)
    for m in ("roughplastic", "roughconductor"):
        sc_m, params, col_m = mi_column_scene(mi, [mi_bsdf(m, p) for p in sps],
                                              cfg.strip_radius_px, max(cfg.mi_spp, 16))
        _, img = render_mi(mi, sc_m, params, col_m, [STRIP_ALPHA], max(cfg.mi_spp, 16), keep=STRIP_ALPHA)
        strip[m] = img / F0 if m == "roughplastic" else img
    return strip, Column(len(sps), cfg.strip_radius_px)


@dataclasses.dataclass
class Measurements:
    """Everything the study rendered: per lobe the phase curves ``I_*`` and Bond albedos ``A_*`` (adsref's ADS
    lobes with the Lambert sphere last, ``A_half`` by the half rule, ``cs`` the icosphere's cross-section;
    Mitsuba's references likewise), the cross-check, the resolution rows and the picture strip."""

    variant: str
    phase: Phase
    I_ads: dict
    A_ads: dict
    A_half: dict
    cs: float
    I_mi: dict
    A_mi: dict
    cross: CrossCheck
    conv_rows: list
    strip: dict
    strip_col: Column
