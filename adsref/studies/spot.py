"""Study ``spot``: spot falloff curves (adsref's four and the engines') against Mitsuba 3's ``spot``.

Mitsuba's profile is measured by rendering: a ``spot`` emitter (``intensity = pi``)
at height ``h`` above a Lambertian plane (reflectance 1) facing it, evaluated at
exact points by calling the ``direct`` integrator on our own rays
(``integrator.sample``, anchors 3.7).  With ``L = (rho/pi) I f(theta) cos_i / d^2``,
``f(theta) = pi L d^2 / (I cos_i)`` at each hit point (geometry from Mitsuba's own
intersection, in float64).  Every curve of :mod:`adsref.lights.spot_falloff` is then
compared with that profile, with its naive parameters (the same cone) and with
its best-fitting ones (least squares, uniform in solid angle).
"""

from __future__ import annotations

import functools
import itertools
import math
from dataclasses import dataclass

import numpy as np

from adsref.lights import spot_falloff as sf
from adsref.studies.writeup import Figure, Section, Study, Table, Timer, pyplot

PI = math.pi
CONES = ((20.0, 30.0), (10.0, 45.0))  # (beam_width, cutoff_angle): half-angles in degrees
HEIGHT = 2.0                           # the light's height above the plane
SPAN = 1.1                             # profiles are sampled over theta in [0, SPAN * cutoff]
EDGE_RANGE = (0.5, 1.1)                # free-cone fits: the edge within these multiples of its naive value
AGREE_RMS = 0.005                      # "agrees with Mitsuba": RMS below half a percent of the peak
MODEL_NAMES = tuple(n for n in sf.MODELS if n != "mitsuba")
SHORT = {"linear_angle": "linear_angle", "linear_cosine": "linear_cosine", "smoothstep": "smoothstep",
         "d3d9": "d3d9", "opengl": "OpenGL", "direct3d9": "Direct3D 9", "threejs": "three.js",
         "squared_ramp": "URP/UE4/Frostbite", "godot": "Godot", "blender": "Blender"}


def cone_key(beam: float, cutoff: float) -> str:
    """Headline prefix of a cone: ``""`` for the first of :data:`CONES`, else ``"cone45_10."`` (cutoff_beam)."""
    return "" if (beam, cutoff) == CONES[0] else f"cone{cutoff:g}_{beam:g}."


# --- measuring Mitsuba's spot ------------------------------------------------------------------------------

def sample_directions(cutoff: float, n: int) -> tuple[np.ndarray, np.ndarray, float]:
    """``(cos_t, phi, dcos)``: ``n`` midpoints uniform in ``cos theta`` (uniform in solid angle) over
    ``theta in [0, SPAN cutoff]``, azimuths by the golden angle; ``dcos`` is each sample's width."""
    c_lo = math.cos(math.radians(SPAN * cutoff))
    dcos = (1.0 - c_lo) / n
    cos_t = 1.0 - (np.arange(n) + 0.5) * dcos
    phi = np.arange(n) * (PI * (3.0 - math.sqrt(5.0)))
    return cos_t, phi, dcos


def mitsuba_scene(mi, beam: float, cutoff: float, h: float = HEIGHT):
    """A ``spot`` (``intensity = pi``) at ``(0, h, 0)`` aiming down at a ``diffuse`` (reflectance 1) square on y = 0."""
    T = mi.ScalarTransform4f
    extent = 1.5 * h * math.tan(math.radians(min(SPAN * cutoff, 80.0)))
    return mi.load_dict({
        "type": "scene",
        "integrator": {"type": "direct", "emitter_samples": 1, "bsdf_samples": 0},  # emitter_samples 1: issue 1861
        "plane": {"type": "rectangle", "to_world": T().rotate([1, 0, 0], -90).scale([extent, extent, 1.0]),
                  "bsdf": {"type": "diffuse", "reflectance": {"type": "rgb", "value": [1.0, 1.0, 1.0]}}},
        "light": {"type": "spot", "to_world": T().look_at(origin=[0, h, 0], target=[0, 0, 0], up=[0, 0, 1]),
                  "intensity": {"type": "rgb", "value": [PI, PI, PI]},
                  "cutoff_angle": float(cutoff), "beam_width": float(beam)},
    })


def trace(mi, scene, x: np.ndarray, z: np.ndarray, h: float = HEIGHT) -> tuple[np.ndarray, np.ndarray]:
    """Radiance (mean of RGB) and hit points (N, 3) of vertical rays down onto the plane at ``(x, 0, z)``
    (:func:`adsref.mitsuba_bridge.radiance_along_rays`)."""
    from adsref.harness.mitsuba import radiance_along_rays

    origins = np.stack([x, np.full(len(x), 0.5 * h), z], axis=1)   # below the light; nothing else is in the scene
    L, P = radiance_along_rays(mi, scene, origins, (0.0, -1.0, 0.0))
    return L.mean(axis=1), P


def recover(L: np.ndarray, P: np.ndarray, h: float = HEIGHT, intensity: float = PI) -> tuple[np.ndarray, np.ndarray]:
    """``(cos_t, f)`` at hit points ``P``: ``f = pi L d^2 / (I cos_i)`` (Lambert, rho = 1; the plane's normal is +y)."""
    d = np.array([0.0, h, 0.0]) - P
    d2 = np.sum(d * d, axis=1)
    cos_i = d[:, 1] / np.sqrt(d2)          # normal (0, 1, 0); also cos theta (axis (0, -1, 0))
    return cos_i, PI * L * d2 / (intensity * cos_i)


@dataclass
class Profile:
    """Mitsuba's spot measured on one cone: samples (``cos_t``, ``f``) uniform in solid angle, and probes."""

    beam: float
    cutoff: float
    cos_t: np.ndarray
    f: np.ndarray
    dcos: float
    probe_deg: np.ndarray
    probe_f: np.ndarray

    @property
    def formula(self) -> np.ndarray:
        return sf.mitsuba(self.cos_t, self.beam, self.cutoff)

    @property
    def max_err(self) -> float:
        probes = sf.mitsuba(np.cos(np.radians(self.probe_deg)), self.beam, self.cutoff)
        return float(max(np.max(np.abs(self.f - self.formula)), np.max(np.abs(self.probe_f - probes))))

    @property
    def flux(self) -> float:
        """``int f dcos`` of the rendered samples (midpoint rule): Mitsuba's flux over ``2 pi I``."""
        return float(np.sum(self.f) * self.dcos)


def measure(mi, beam: float, cutoff: float, n: int) -> Profile:
    """Render Mitsuba's spot on the plane at ``n`` points uniform in solid angle plus probes at chosen angles."""
    scene = mitsuba_scene(mi, beam, cutoff)
    cos_t, phi, dcos = sample_directions(cutoff, n)
    probes = np.array([0.0, beam / 2, beam, beam + (cutoff - beam) / 4, (beam + cutoff) / 2,
                       beam + 3 * (cutoff - beam) / 4, cutoff - 0.5, cutoff, cutoff + 1.0])
    c_all = np.concatenate([cos_t, np.cos(np.radians(probes))])
    phi_all = np.concatenate([phi, np.linspace(0.3, 2 * PI, len(probes), endpoint=False)])
    r = HEIGHT * np.sqrt(np.maximum(0.0, 1.0 - c_all ** 2)) / c_all   # h tan theta
    L, P = trace(mi, scene, r * np.cos(phi_all), r * np.sin(phi_all))
    c_hit, f = recover(L, P)
    theta_hit = np.degrees(np.arccos(np.clip(c_hit[n:], -1, 1)))
    return Profile(beam, cutoff, c_hit[:n], f[:n], dcos, theta_hit, f[n:])


# --- fitting -------------------------------------------------------------------------------------------------

@dataclass
class Result:
    """One model's parameters and its error against the measured profile."""

    params: dict
    rms: float
    max: float
    flux: float   # flux ratio model / Mitsuba (the whole sphere)
    mid: float    # the model's factor at mid-penumbra, where Mitsuba's is 0.5


@functools.lru_cache(maxsize=1)
def _flux_cos(m: int = 400_000) -> np.ndarray:
    return -1.0 + (np.arange(m) + 0.5) * (2.0 / m)


def flux_ratio(curve, beam: float, cutoff: float) -> float:
    """``int f dcos`` over the sphere (midpoint rule, 400k samples) over Mitsuba's closed form
    (:func:`adsref.lights.spot_falloff.mitsuba_flux`): the flux ratio, ``2 pi I`` cancelling."""
    c = _flux_cos()
    return float(np.sum(curve(c)) * (2.0 / len(c)) / sf.mitsuba_flux(beam, cutoff))


def evaluate(name: str, params: dict, prof: Profile) -> Result:
    m = sf.MODELS[name]
    err = m(prof.cos_t, **params) - prof.f
    mid = float(m(np.array([math.cos(math.radians((prof.beam + prof.cutoff) / 2))]), **params)[0])
    return Result(dict(params), float(np.sqrt(np.mean(err * err))), float(np.max(np.abs(err))),
                  flux_ratio(lambda c: m(c, **params), prof.beam, prof.cutoff), mid)


def _bounds(name: str, free: list[str], naive: dict) -> list[tuple[float, float]]:
    m = sf.MODELS[name]
    out = []
    for k in free:
        p = m.params[k]
        if p.role == "edge":
            out.append((max(p.lo, EDGE_RANGE[0] * naive[k]), min(p.hi, EDGE_RANGE[1] * naive[k])))
        else:
            out.append((p.lo, p.hi))
    return out


def _grid(p: sf.Param, lo: float, hi: float, n: int) -> np.ndarray:
    if p.log and lo > 0:
        return np.geomspace(lo, hi, n)
    return np.linspace(lo, hi, n)


def fit(name: str, prof: Profile, free_cone: bool = False) -> dict:
    """Parameters minimizing the RMS of ``f_model - f_mitsuba`` over the samples (uniform in solid angle).

    Free: the model's shape parameters and inner angle (bounded by the edge);
    the edge stays at its naive value unless ``free_cone`` (then within
    :data:`EDGE_RANGE` of it).  A coarse grid search, then
    ``scipy.optimize.minimize_scalar`` (bounded, one parameter) or Nelder-Mead
    with bounds (several) from the grid's best point.
    """
    from scipy.optimize import minimize, minimize_scalar

    m = sf.MODELS[name]
    naive = m.naive(prof.beam, prof.cutoff)
    free = [k for k, p in m.params.items() if p.free or free_cone]
    bounds = _bounds(name, free, naive)
    edge = m.edge

    def params_of(x) -> dict:
        p = dict(naive) | dict(zip(free, (float(v) for v in x)))
        for k, q in m.params.items():   # an inner angle stays inside the edge
            if q.role == "inner":
                p[k] = min(p[k], p[edge])
        return p

    def sse(x) -> float:
        r = m(prof.cos_t, **params_of(x)) - prof.f
        return float(np.dot(r, r))

    n = {1: 161, 2: 41, 3: 15}[len(free)]
    grids = [_grid(m.params[k], lo, hi, n) for k, (lo, hi) in zip(free, bounds)]
    best = min(itertools.product(*grids), key=sse)
    if len(free) == 1:
        g = grids[0]
        i = int(np.searchsorted(g, best[0]))
        lo, hi = g[max(i - 1, 0)], g[min(i + 1, len(g) - 1)]
        res = minimize_scalar(lambda v: sse([v]), bounds=(lo, hi), method="bounded",
                              options={"xatol": 1e-10 * max(1.0, abs(hi))})
        x = [res.x] if res.fun <= sse(best) else list(best)
    else:
        steps = [(g[1] - g[0]) if not m.params[k].log else best[j] * (g[1] / g[0] - 1.0)
                 for j, (k, g) in enumerate(zip(free, grids))]
        simplex = [list(best)] + [[b + (steps[j] / 2 if j == i else 0.0) for j, b in enumerate(best)]
                                  for i in range(len(best))]
        simplex = [[min(max(v, lo), hi) for v, (lo, hi) in zip(pt, bounds)] for pt in simplex]
        res = minimize(sse, list(best), method="Nelder-Mead", bounds=bounds,
                       options={"initial_simplex": simplex, "xatol": 1e-9, "fatol": 1e-16,
                                "maxiter": 4000 * len(free), "maxfev": 8000 * len(free)})
        x = list(res.x) if res.fun <= sse(best) else list(best)
    return params_of(x)


# --- rendering the plane (image strip) --------------------------------------------------------------------

STRIP = (("linear_angle", {}), ("linear_cosine", {}), ("smoothstep", {}), ("d3d9", {"exponent": 2.0}))


def plane_images(mi, beam: float, cutoff: float, size: int):
    """adsref renders of the lit plane (top-down orthographic) with its four falloffs (same cone; d3d9 with
    exponent 2, the URP/UE4/Frostbite curve) and Mitsuba's radiance at the same pixel centres."""
    import adsref
    from adsref.pipeline.cameras import camera_frame, image_plane

    half = HEIGHT * math.tan(math.radians(SPAN * cutoff))
    base = {
        "render": {"width": size, "height": size, "shading": "phong"},
        "camera": {"type": "orthographic", "position": [0, 3 * HEIGHT, 0], "target": [0, 0, 0], "up": [0, 0, -1],
                   "height": 2 * half},
        "ambient": {"color": [0, 0, 0]},
        "objects": [{"mesh": "plane", "size": 4 * half,
                     "material": {"ambient": [0, 0, 0], "diffuse": [1, 1, 1], "specular": [0, 0, 0]}}],
    }
    images = {}
    for falloff, extra in STRIP:
        light = {"type": "spot", "position": [0, HEIGHT, 0], "direction": [0, -1, 0], "color": [1, 1, 1],
                 "inner": beam, "outer": cutoff, "falloff": falloff, **extra}
        scene = adsref.scene_from_dict(base | {"lights": [light]})
        images[falloff] = adsref.render(scene, layers=False).rgb.mean(axis=-1).astype(np.float64)
    frame = camera_frame(scene.camera, size, size)
    jj, ii = np.meshgrid(np.arange(size) + 0.5, np.arange(size) + 0.5)
    sx, sy = image_plane(frame, jj.ravel(), ii.ravel())
    pts = frame.eye[None, :] + sx[:, None] * frame.right[None, :] + sy[:, None] * frame.up[None, :]
    L, _ = trace(mi, mitsuba_scene(mi, beam, cutoff), pts[:, 0], pts[:, 2])
    # adsref colour 1 <-> Mitsuba intensity pi (mitsuba_bridge): radiance L is the ADS value
    return L.reshape(size, size), images


# --- the study ---------------------------------------------------------------------------------------------

def _fmt_params(name: str, p: dict, beam: float, cutoff: float, free_cone: bool = False) -> str:
    """``inner 21.75°, outer 30°``; a fitted value on its bound is marked ``(bound)``."""
    m = sf.MODELS[name]
    naive = m.naive(beam, cutoff)
    free = [k for k, q in m.params.items() if q.free or free_cone]
    bounds = dict(zip(free, _bounds(name, free, naive)))
    parts = []
    for k in m.params:
        v = round(float(p[k]), 4) + 0.0  # no -0
        unit = "°" if m.params[k].role in ("edge", "inner") else ""
        lo, hi = bounds.get(k, (-np.inf, np.inf))
        at = " (bound)" if k in bounds and min(abs(v - lo), abs(v - hi)) <= 1e-6 * max(1.0, abs(v)) else ""
        parts.append(f"{k} {v:.4g}{unit}{at}")
    return ", ".join(parts)


def _groups(curves: dict[str, np.ndarray], tol: float = 1e-3) -> list[list[str]]:
    """Models whose sampled curves coincide (within ``tol``, the plot's resolution; fits of one curve through
    different parameters agree to the optimizer's tolerance), in order."""
    groups: list[list[str]] = []
    for n, c in curves.items():
        for g in groups:
            if np.max(np.abs(curves[g[0]] - c)) <= tol:
                g.append(n)
                break
        else:
            groups.append([n])
    return groups


def _profile_figure(prof: Profile, results: dict, title: str):
    plt = pyplot()
    fig, axes = plt.subplots(2, 3, figsize=(15, 9.0), sharex=True)
    th = np.linspace(0.0, SPAN * prof.cutoff, 1200)
    c = np.cos(np.radians(th))
    ref = sf.mitsuba(c, prof.beam, prof.cutoff)
    colours = dict(zip(MODEL_NAMES, plt.get_cmap("tab10").colors))
    styles = ["-", "--", "-.", ":"]
    columns = (("naive", "naive mapping (same cone)"), ("fit", "best fit, same cone edge"),
               ("free", "best fit, cone edge free"))
    for j, (kind, heading) in enumerate(columns):
        curves = {n: sf.MODELS[n](c, **results[n][kind].params) for n in MODEL_NAMES}
        top, bottom = axes[0, j], axes[1, j]
        theta_s = np.degrees(np.arccos(prof.cos_t))
        every = max(1, len(theta_s) // 120)
        top.plot(theta_s[::every], prof.f[::every], "o", ms=3.5, color="black", mfc="none",
                 label="Mitsuba spot (rendered)", zorder=5)
        top.plot(th, ref, color="black", lw=2.4, alpha=0.35, label="Mitsuba formula")
        for k, g in enumerate(_groups(curves)):
            lab = " = ".join(SHORT[n] for n in g)
            st = styles[k % len(styles)]
            top.plot(th, curves[g[0]], st, color=colours[g[0]], lw=1.4, label=lab)
            bottom.plot(th, curves[g[0]] - ref, st, color=colours[g[0]], lw=1.4, label=lab)
        for ax in (top, bottom):
            for a in (prof.beam, prof.cutoff):
                ax.axvline(a, color="grey", lw=0.6, ls=":")
            ax.grid(alpha=0.25)
        bottom.axhline(0.0, color="black", lw=0.8)
        top.set_title(heading, fontsize=10)
        top.set_ylim(-0.03, 1.05)
        bottom.set_xlabel("theta from the axis (degrees)")
        bottom.legend(*top.get_legend_handles_labels(), fontsize=7.5, loc="upper center", ncol=2,
                      bbox_to_anchor=(0.5, -0.16), frameon=False)
    axes[0, 0].set_ylabel("spot factor f(theta)")
    axes[1, 0].set_ylabel("f_model - f_Mitsuba")
    fig.suptitle(title, fontsize=11)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return fig


def _check_figure(profiles: list[Profile]):
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(12, 4))
    for prof, col in zip(profiles, ("tab:blue", "tab:orange")):
        th = np.degrees(np.arccos(prof.cos_t))
        lab = f"cutoff {prof.cutoff:g}°, beam {prof.beam:g}°"
        a.plot(th, prof.f, ".", ms=2, color=col, label=f"rendered, {lab}")
        tt = np.linspace(0, SPAN * prof.cutoff, 600)
        a.plot(tt, sf.mitsuba(np.cos(np.radians(tt)), prof.beam, prof.cutoff), "-", color="black", lw=0.8)
        b.plot(th, (prof.f - prof.formula) * 1e6, ".", ms=2, color=col, label=lab)
    a.set_xlabel("theta (degrees)")
    a.set_ylabel("f = pi L d^2 / (I cos_i)")
    a.set_title("Mitsuba's spot recovered from rendered radiance (black: anchors' formula)", fontsize=10)
    a.legend(fontsize=8)
    b.set_xlabel("theta (degrees)")
    b.set_ylabel("rendered - formula  (x 1e-6)")
    b.set_title("difference (float32 rendering)", fontsize=10)
    b.legend(fontsize=8)
    for ax in (a, b):
        ax.grid(alpha=0.25)
    fig.tight_layout()
    return fig


def _strip_figure(mits: np.ndarray, images: dict, beam: float, cutoff: float):
    plt = pyplot()
    n = len(images) + 1
    fig, axes = plt.subplots(2, n, figsize=(2.6 * n, 5.6))
    vmax = float(mits.max())
    axes[0, 0].imshow(mits, cmap="gray", vmin=0, vmax=vmax)
    axes[0, 0].set_title("Mitsuba spot", fontsize=9)
    diffs = {k: v - mits for k, v in images.items()}
    dmax = max(float(np.max(np.abs(d))) for d in diffs.values()) or 1.0
    for j, (k, img) in enumerate(images.items(), start=1):
        label = "d3d9, exponent 2\n(= URP/UE4/Frostbite)" if k == "d3d9" else f"adsref {k}"
        axes[0, j].imshow(img, cmap="gray", vmin=0, vmax=vmax)
        axes[0, j].set_title(label, fontsize=9)
        im = axes[1, j].imshow(diffs[k], cmap="RdBu_r", vmin=-dmax, vmax=dmax)
        axes[1, j].set_title(f"minus Mitsuba (max |.| {np.max(np.abs(diffs[k])):.2g})", fontsize=8)
    for ax in axes.ravel():
        ax.set_xticks([])
        ax.set_yticks([])
    axes[1, 0].axis("off")
    fig.colorbar(im, ax=axes[1, 0], location="left", fraction=0.5, label="adsref - Mitsuba (radiance)")
    fig.suptitle(f"plane lit by the spot (cutoff {cutoff:g}°, beam {beam:g}°), seen from above; "
                 "adsref renders vs Mitsuba at the same pixel centres", fontsize=10)
    return fig


def _pct(x: float) -> str:
    """``+9%``; ``0%`` below half a percent (no ``-0%``)."""
    return "0%" if abs(x) < 0.005 else f"{100 * x:+.0f}%"


def run(quick: bool = False, variant: str | None = None, progress=None) -> Study:
    from adsref.harness.variant import load_mitsuba

    def say(msg):
        if progress is not None:
            progress(msg)

    timer = Timer()
    mi = load_mitsuba(variant, quiet=progress is None)
    n_rays = 600 if quick else 4000
    cones = CONES[:1] if quick else CONES
    image_size = 64 if quick else 160
    headline: dict[str, float] = {}
    sections: list[Section] = []
    profiles: list[Profile] = []
    all_results: dict[tuple, dict] = {}

    for beam, cutoff in cones:
        key = cone_key(beam, cutoff)
        say(f"rendering Mitsuba's spot (cutoff {cutoff:g}, beam {beam:g}) at {n_rays} points ({mi.variant()})")
        with timer("Mitsuba profile (rendering)"):
            prof = measure(mi, beam, cutoff, n_rays)
        profiles.append(prof)
        headline[f"{key}mitsuba_profile_max_err"] = prof.max_err
        headline[f"{key}mitsuba_flux_rel_err"] = prof.flux / sf.mitsuba_flux(beam, cutoff) - 1.0
        say(f"fitting {len(MODEL_NAMES)} curves (cutoff {cutoff:g}, beam {beam:g})")
        results = {}
        with timer("fits"):
            for name in MODEL_NAMES:
                naive = sf.MODELS[name].naive(beam, cutoff)
                results[name] = {"naive": evaluate(name, naive, prof),
                                 "fit": evaluate(name, fit(name, prof), prof),
                                 "free": evaluate(name, fit(name, prof, free_cone=True), prof)}
        all_results[(beam, cutoff)] = results
        for name, r in results.items():
            for kind in ("naive", "fit", "free"):
                headline[f"{key}rms_{kind}.{name}"] = r[kind].rms
                headline[f"{key}max_{kind}.{name}"] = r[kind].max
                headline[f"{key}flux_{kind}.{name}"] = r[kind].flux
            headline[f"{key}mid_naive.{name}"] = r["naive"].mid
            for kind in ("fit", "free"):
                m = sf.MODELS[name]
                for k in (m.params if kind == "free" else m.free):
                    headline[f"{key}{kind}.{name}.{k}"] = r[kind].params[k]

    # identities between the catalogued curves (sampled densely on the first cone)
    beam0, cut0 = cones[0]
    cdense = np.cos(np.radians(np.linspace(0.0, SPAN * cut0, 4001)))
    naive0 = {n: sf.MODELS[n](cdense, **sf.MODELS[n].naive(beam0, cut0)) for n in MODEL_NAMES}
    identities = [
        ("linear_cosine", "d3d9", "d3d9 exponent 1 is the linear cosine ramp"),
        ("d3d9", "direct3d9", "adsref d3d9 is Direct3D 9's spotlight model"),
        ("smoothstep", "threejs", "three.js with penumbra = 1 - inner/outer is adsref smoothstep"),
        ("smoothstep", "blender", "Blender with the exporter's blend is adsref smoothstep"),
    ]
    id_rows = []
    g1 = sf.godot(cdense, cut0, 1.0)
    headline["identity.godot_a1.linear_cosine_inner0"] = float(np.max(np.abs(g1 - sf.linear_cosine(cdense, 0.0, cut0))))
    for a, b, what in identities:
        diff = float(np.max(np.abs(naive0[a] - naive0[b])))
        headline[f"identity.{a}.{b}"] = diff
        id_rows.append([what, f"`{a}` vs `{b}`", diff])
    sq = sf.squared_ramp(cdense, beam0, cut0)
    d2 = sf.d3d9(cdense, beam0, cut0, 2.0)
    headline["identity.squared_ramp.d3d9_exp2"] = float(np.max(np.abs(sq - d2)))
    id_rows.append(["URP/UE4/Frostbite is d3d9 with exponent 2", "`squared_ramp` vs `d3d9` (exponent 2)",
                    headline["identity.squared_ramp.d3d9_exp2"]])
    id_rows.append(["Godot with attenuation 1 is the linear cosine ramp with inner 0 (up to its 1e-4 clamp)",
                    "`godot` vs `linear_cosine` (inner 0)", headline["identity.godot_a1.linear_cosine_inner0"]])

    say(f"rendering the plane {image_size}x{image_size} (adsref x{len(STRIP)}, Mitsuba at pixel centres)")
    with timer("plane images"):
        mits_img, images = plane_images(mi, beam0, cut0, image_size)
    for k, img in images.items():
        headline[f"image_max_err.{k}" + ("_exp2" if k == "d3d9" else "")] = float(np.max(np.abs(img - mits_img)))

    # ---------------------------------------------------------------------------------------------------------
    say("writing figures and tables")
    with timer("figures"):
        r0 = all_results[cones[0]]
        h = headline

        def agree(kind, res) -> str:
            return ", ".join(SHORT[n] for n in MODEL_NAMES if res[n][kind].rms < AGREE_RMS) or "none"

        fr = {n: r0[n]["fit"] for n in MODEL_NAMES}
        gl_fit, gl_free = r0["opengl"]["fit"], r0["opengl"]["free"]
        mid = (beam0 + cut0) / 2
        findings = [
            f"Mitsuba's `spot` is linear in the ANGLE between `beam_width` and `cutoff_angle` (half-angles): "
            f"recovered by rendering a Lambertian plane at {n_rays} points per cone, f = pi L d^2 / (I cos_i) matches "
            f"anchors' (cutoff - theta) / (cutoff - beam) to max error {h['mitsuba_profile_max_err']:.1e} "
            f"(float32), on {len(cones)} cone{'s' if len(cones) > 1 else ''}.",
            f"**adsref `linear_angle` matches Mitsuba's spot profile (it is the same curve)**: RMS "
            f"{h['rms_naive.linear_angle']:.1e}, max error {h['max_naive.linear_angle']:.1e} with the same cone; "
            f"the plane rendered by adsref matches Mitsuba's pixel-centre radiance to "
            f"{h['image_max_err.linear_angle']:.1e}.",
            f"**Every classic real-time curve disagrees with the same cone.** At mid-penumbra (theta = {mid:g}°, "
            f"Mitsuba 0.5): the linear cosine ramp (adsref `linear_cosine`, D3D9 Falloff 1) is "
            f"{_pct(h['mid_naive.linear_cosine'] / 0.5 - 1)}, smoothstep (adsref, three.js, Blender with the "
            f"exporter's blend) {_pct(h['mid_naive.smoothstep'] / 0.5 - 1)}, **the URP/UE4/Frostbite squared ramp "
            f"{_pct(h['mid_naive.squared_ramp'] / 0.5 - 1)} (too dark)**, Godot (attenuation 1) "
            f"{_pct(h['mid_naive.godot'] / 0.5 - 1)} (it has no inner angle and dims the whole cone); OpenGL "
            f"(exponent 0) is a hard-edged disc, RMS {h['rms_naive.opengl']:.3f}.",
            f"A mismatched falloff also changes the power: same-cone flux vs Mitsuba's is "
            f"{_pct(h['flux_naive.squared_ramp'] - 1)} for the squared ramp, {_pct(h['flux_naive.linear_cosine'] - 1)} "
            f"for the linear cosine ramp and for smoothstep (equal integrals), {_pct(h['flux_naive.godot'] - 1)} for "
            f"Godot, {_pct(h['flux_naive.opengl'] - 1)} for OpenGL's disc.",
            f"Best-matching parameters (same cone edge): only D3D9 / adsref `d3d9` (two shape parameters) gets close, "
            f"inner {fr['direct3d9'].params['inner']:.2f}° with Falloff {fr['direct3d9'].params['falloff']:.3f}, RMS "
            f"{fr['direct3d9'].rms:.4f}. The linear cosine ramp's best inner angle is "
            f"{fr['linear_cosine'].params['inner']:.2f}° (RMS {fr['linear_cosine'].rms:.4f}); smoothstep's "
            f"{fr['smoothstep'].params['inner']:.2f}° (three.js penumbra {fr['threejs'].params['penumbra']:.3f}, "
            f"Blender blend {fr['blender'].params['blend']:.3f}; RMS {fr['smoothstep'].rms:.4f}); "
            f"**URP/UE4/Frostbite's best inner angle is {fr['squared_ramp'].params['inner']:.2f}° (not {beam0:g}°), "
            f"still RMS {fr['squared_ramp'].rms:.3f}**: its penumbra is convex where Mitsuba's is straight; Godot's "
            f"best attenuation is {fr['godot'].params['attenuation']:.3f} (RMS {fr['godot'].rms:.3f}).",
            f"**OpenGL's cos^e cannot match** (a hard edge and no inner angle): with the same cutoff the best exponent "
            f"is {gl_fit.params['exponent']:.2f}, RMS {gl_fit.rms:.3f}, max error {gl_fit.max:.2f}; freeing the cutoff "
            f"too gives {gl_free.params['cutoff']:.2f}° and exponent {gl_free.params['exponent']:.2f}, still RMS "
            f"{gl_free.rms:.3f}.",
            f"Within RMS {AGREE_RMS} of Mitsuba (cutoff {cut0:g}°, beam {beam0:g}°): with the naive mapping "
            f"{agree('naive', r0)}; refitted with the same edge {agree('fit', r0)}; with the edge free too "
            f"{agree('free', r0)}.",
        ]
        for bc in cones:
            ranked = sorted(MODEL_NAMES, key=lambda n: all_results[bc][n]["fit"].rms)
            findings.append(
                f"Ranking after refitting with the same edge (RMS), cutoff {bc[1]:g}°, beam {bc[0]:g}°: "
                + ", ".join(f"{SHORT[n]} {all_results[bc][n]['fit'].rms:.3g}" for n in ranked) + ".")
        if len(cones) > 1:
            b1, c1 = cones[1]
            k1 = cone_key(b1, c1)
            r1 = all_results[cones[1]]
            findings.append(
                f"The second cone (cutoff {c1:g}°, beam {b1:g}°, a wide penumbra) shows it is not a one-cone "
                f"accident: recovered profile max error {h[k1 + 'mitsuba_profile_max_err']:.1e}; with the same cone "
                f"the linear cosine ramp is {_pct(h[k1 + 'mid_naive.linear_cosine'] / 0.5 - 1)} at mid-penumbra, "
                f"smoothstep {_pct(h[k1 + 'mid_naive.smoothstep'] / 0.5 - 1)}, the squared ramp "
                f"{_pct(h[k1 + 'mid_naive.squared_ramp'] / 0.5 - 1)} "
                f"(flux {_pct(h[k1 + 'flux_naive.squared_ramp'] - 1)}). "
                f"Over a wide penumbra a straight ramp in angle resembles a power of cos theta, so refitted "
                f"Godot (attenuation {r1['godot']['fit'].params['attenuation']:.3f}, "
                f"RMS {r1['godot']['fit'].rms:.3f}) and OpenGL (exponent {r1['opengl']['fit'].params['exponent']:.2f}, "
                f"RMS {r1['opengl']['fit'].rms:.3f}) "
                f"beat the squared ramp (best inner {r1['squared_ramp']['fit'].params['inner']:.2f}°, RMS "
                f"{r1['squared_ramp']['fit'].rms:.3f}); within RMS {AGREE_RMS} after refitting: {agree('fit', r1)}.")
        findings.append(
            "Identities: adsref `d3d9` is Direct3D 9's model, URP/UE4/Frostbite is `d3d9` with exponent 2, three.js "
            "(penumbra = 1 - inner/outer) and Blender (the mitsuba-blender exporter's blend) are adsref `smoothstep` "
            f"(max differences {max(r[2] for r in id_rows[:-1]):.1e}); Godot with attenuation 1 is the linear "
            f"cosine ramp with inner angle 0 (to its 1e-4 clamp).")

        setup = (
            f"Mitsuba {mi.__version__ if hasattr(mi, '__version__') else ''} variant `{mi.variant()}`. "
            f"A `spot` emitter (`intensity` = pi, `cutoff_angle` = outer, `beam_width` = inner, half-angles in "
            f"degrees) at height h = {HEIGHT:g} aims straight down at a `rectangle` with a `diffuse` BSDF "
            "(reflectance 1) under the `direct` integrator (emitter_samples 1, bsdf_samples 0). Exact points are "
            "evaluated by calling `integrator.sample(scene, sampler, ray)` on vertical rays (JIT variants: one "
            "batch; scalar variants: one call per ray), and the hit point is taken from Mitsuba's own "
            "`ray_intersect`. Lambert gives L = (1/pi) I f(theta) cos_i / d^2, so f = pi L d^2 / (I cos_i).\n\n"
            f"**Error measure**: theta in [0, {SPAN:g} x cutoff] sampled uniformly in cos theta, i.e. uniform in "
            f"solid angle ({n_rays} midpoints, golden-angle azimuths); RMS and max of f_model - f_Mitsuba over "
            "those samples (Mitsuba = the rendered values). **Fits** minimize that RMS (least squares): a coarse "
            "grid, then `scipy.optimize.minimize_scalar` (bounded) or Nelder-Mead with bounds. 'Same cone edge' "
            "frees the shape parameters (inner angle, exponent, penumbra, blend) and keeps the edge at Mitsuba's "
            f"cutoff; 'edge free' also frees the edge within [{EDGE_RANGE[0]:g}, {EDGE_RANGE[1]:g}] x cutoff. "
            "**Flux ratio**: int f dOmega of the model over the sphere (midpoint rule, 400k samples in cos theta) "
            "over Mitsuba's flux 2 pi I (1 - (sin tc - sin tb) / (tc - tb)) (anchors 2.1, integrated by parts). "
            "**Naive mapping**: the same cone; engines without an inner angle (OpenGL, Godot) keep their default "
            "shape parameter. Mitsuba is the ground truth for its own profile only: it is the physical renderer's "
            "emitter, not a measured lamp.")

        sections.append(Section(
            "Mitsuba's spot, measured by rendering",
            "The recovered profile against anchors' closed form, at probe angles and over all samples. The residual "
            "is float32 rounding (radiance, intersection, Mitsuba's `acos`).",
            tables=[Table(f"Probes (cutoff {p.cutoff:g}°, beam {p.beam:g}°)",
                          ["theta (deg)", "f rendered", "formula", "difference"],
                          [[float(t), float(f), float(sf.mitsuba(math.cos(math.radians(t)), p.beam, p.cutoff)),
                            float(f - sf.mitsuba(math.cos(math.radians(t)), p.beam, p.cutoff))]
                           for t, f in zip(p.probe_deg, p.probe_f)], fmt="{:.7g}") for p in profiles]
                   + [Table("Summary", ["cone (cutoff / beam)", "samples", "max abs(rendered - formula)",
                                        "flux (rendered) / closed form - 1"],
                            [[f"{p.cutoff:g}° / {p.beam:g}°", len(p.f),
                              h[cone_key(p.beam, p.cutoff) + "mitsuba_profile_max_err"],
                              h[cone_key(p.beam, p.cutoff) + "mitsuba_flux_rel_err"]] for p in profiles])],
            figures=[Figure("mitsuba_profile.png", "Mitsuba's spot recovered from rendered radiance against the "
                                                   "formula (left) and the difference (right, x 1e-6).",
                            _check_figure(profiles))]))

        for (beam, cutoff), prof in zip(cones, profiles):
            res = all_results[(beam, cutoff)]
            tag = f"{cutoff:g}_{beam:g}"
            rows = [[SHORT[n], sf.MODELS[n].naive_note, res[n]["naive"].rms, res[n]["naive"].max,
                     _pct(res[n]["naive"].mid / 0.5 - 1), res[n]["naive"].flux] for n in MODEL_NAMES]
            rows_fit, rows_free = ([[SHORT[n], _fmt_params(n, res[n][kind].params, beam, cutoff, kind == "free"),
                                     res[n][kind].rms, res[n][kind].max, res[n][kind].flux] for n in MODEL_NAMES]
                                   for kind in ("fit", "free"))
            sections.append(Section(
                f"Cone: cutoff {cutoff:g}°, beam {beam:g}°",
                "RMS and max over theta in [0, 1.1 cutoff], uniform in solid angle; 'mid-penumbra' is the model's "
                f"factor at theta = {(beam + cutoff) / 2:g}° relative to Mitsuba's 0.5; flux is relative to "
                "Mitsuba's. In the plots, curves that coincide share one line.",
                tables=[Table("Naive mapping (same cone)", ["model", "mapping", "RMS", "max", "mid-penumbra",
                                                             "flux ratio"], rows),
                        Table("Best fit, same cone edge", ["model", "parameters", "RMS", "max", "flux ratio"],
                              rows_fit),
                        Table("Best fit, cone edge free", ["model", "parameters", "RMS", "max", "flux ratio"],
                              rows_free)],
                figures=[Figure(f"profiles_{tag}.png",
                                f"Angular profiles (top) and angular error profiles f_model - f_Mitsuba (bottom), "
                                f"cutoff {cutoff:g}°, beam {beam:g}° (dotted lines); circles: Mitsuba rendered.",
                                _profile_figure(prof, res, f"Spot falloff against Mitsuba's spot: cutoff {cutoff:g}°, "
                                                           f"beam {beam:g}°"))]))

        sections.append(Section(
            "Same curve, different names",
            "Several engines share a curve under the naive mapping (max abs difference over the first cone):",
            tables=[Table("Identities", ["statement", "curves", "max abs difference"], id_rows, fmt="{:.2g}")]))

        sections.append(Section(
            "The plane as rendered",
            f"adsref renders ({image_size}x{image_size}, orthographic, from above, Phong shading, kd = 1) with its "
            "four falloffs on the same cone against Mitsuba's radiance traced through the same pixel centres. "
            "linear_angle differs only by float32 rounding; the others show their penumbra error as rings.",
            tables=[Table("Image difference (max abs(adsref - Mitsuba), radiance; peak ~ 1/h^2 = "
                          f"{1 / HEIGHT ** 2:g})", ["adsref falloff", "max abs difference"],
                          [[k if k != "d3d9" else "d3d9 (exponent 2)", h[f"image_max_err.{k}" +
                                                                         ("_exp2" if k == "d3d9" else "")]]
                           for k in images], fmt="{:.3g}")],
            figures=[Figure(f"plane_{cut0:g}_{beam0:g}.png", "Top: the lit plane; bottom: adsref minus Mitsuba.",
                            _strip_figure(mits_img, images, beam0, cut0))]))

        sections.append(Section(
            "Notes",
            "Angle conventions are the classic trap: D3D9 (`Theta`, `Phi`), Unity URP (`spotAngle`, "
            "`innerSpotAngle`) and Blender (`spot_size`) take FULL cone angles; OpenGL, three.js, Godot, UE4 and "
            "Mitsuba take half-angles (Mitsuba issue #1844 is this mistake). Passing a full angle where a "
            f"half-angle is expected doubles the cone: Mitsuba's flux at cutoff {2 * cut0:g}°, beam {2 * beam0:g}° "
            f"is {sf.mitsuba_flux(2 * beam0, 2 * cut0) / sf.mitsuba_flux(beam0, cut0):.2f} x that at "
            f"{cut0:g}°/{beam0:g}°.\n\n"
            "The real-time curves are cosine-space ramps because cos theta is a dot product in a shader; Mitsuba's "
            "ramp needs an `acos`. Linear-in-angle and linear-in-cosine differ most for wide penumbras (second "
            "cone). None of this says which is right for a real lamp: Mitsuba is the reference for Mitsuba's "
            "emitter."))

    headline = {k: float(v) for k, v in headline.items()}
    return Study(name="spot", title="Spot falloff: adsref's and the engines' curves against Mitsuba's spot",
                 setup=setup, findings=findings, headline=headline, sections=sections,
                 timings=dict(timer.seconds))
