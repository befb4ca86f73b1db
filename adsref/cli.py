"""Command line: ``adsref render``, ``mitsuba``, ``compare``, ``export``, ``check``, ``fit``, ``engine``,
``engines``, ``sweep``; ``adsref study``; ``adsref scenes`` (the bundled scenes and sweeps).

A scene argument is a file, or the name of a bundled scene (``adsref render showcase -o x.exr``); a sweep
argument a file, or the name of a bundled sweep.

Exit status: 0 on success, 2 on a bad scene or argument (one line naming the
file and key), 1 on an internal failure; ``check`` exits 1 for an image outside its tolerance, ``sweep`` when
any point failed; ``engine`` exits 3 when the engine cannot run here (one line: what is missing, how to install
it) and 1 when it started but failed (one line: its error).
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from pathlib import Path

from adsref.engines import ENGINE_NAMES, EngineError, EngineUnavailable
from adsref.errors import SceneError
from adsref.files import OutputWriteError, check_output_dir, check_output_file
from adsref.report.images import OUTPUT_SUFFIXES
from adsref.pipeline.memory import tune_allocator
from adsref.report.check import CHECK_METRICS, CONVENTIONS, MASKS
from adsref.scene.gltf import LIGHT_READINGS


SCENE_HELP = "scene file (TOML, .gltf or .glb), or the name of a bundled scene (adsref scenes lists them)"


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse exits 2 too; keep its one-line form
        self.print_usage(sys.stderr)
        print(f"adsref: error: {message}", file=sys.stderr)
        sys.exit(2)


def _parser() -> argparse.ArgumentParser:
    from adsref import __version__

    p = _Parser(prog="adsref", description="Classic ADS lighting: reference rasterizer.")
    p.add_argument("--version", action="version", version=f"adsref {__version__}")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("render", help="render a scene with the ADS rasterizer")
    r.add_argument("scene", help=SCENE_HELP)
    r.add_argument("-o", "--output", required=True, help="output image: .exr (HDR), .png (sRGB 8-bit) or .npy")
    r.add_argument("--quiet", action="store_true", help="print nothing on success")
    r.add_argument("--backend", choices=["auto", "numpy", "drjit"],
                   help="who runs the Phong pass (default ADSREF_BACKEND, else auto: the drjit kernel where it can)")
    _lights_arg(r)

    m = sub.add_parser("mitsuba", help="render the matched physically based image with Mitsuba 3")
    m.add_argument("scene", help=SCENE_HELP)
    m.add_argument("-o", "--output", required=True, help="output image: .exr, .png or .npy")
    _mitsuba_args(m)
    _lights_arg(m)

    c = sub.add_parser("compare", help="adsref against Mitsuba: images, metrics, report")
    c.add_argument("scene", help=SCENE_HELP)
    c.add_argument("--out", required=True, help="report directory (index.html, metrics.json, PNGs)")
    _mitsuba_args(c)
    c.add_argument("--no-curves", action="store_true", help="skip the error-against-run-time measurements")
    c.add_argument("--ref-spp", type=_positive_int, help="spp of the converged reference for the curves (4 x spp)")
    _lights_arg(c)

    _export_parser(sub)

    k = sub.add_parser("check", help="any renderer's image against adsref's reference of the scene")
    k.add_argument("image", help="the engine's image: .exr (linear), .png/.jpg (8-bit sRGB) or .npy (float, or "
                                 "uint8 sRGB codes); an 8-bit image is compared with the reference clamped and "
                                 "8-bit sRGB-encoded the same way (one output line says so)")
    k.add_argument("--scene", required=True, help=SCENE_HELP)
    k.add_argument("--metric", choices=list(CHECK_METRICS), default="rmse", help="the metric (default rmse)")
    k.add_argument("--tol", type=float, help="its tolerance (defaults: " + ", ".join(
        f"{n} {v[1]:g}" for n, v in CHECK_METRICS.items()) + "; psnr passes at or above it; for an 8-bit image "
        "each is widened by what one code step of the reference, and a JPEG's own coding, cost under it, printed)")
    k.add_argument("--median", type=float, help="limit on the median per-pixel relative error")
    k.add_argument("--p99", type=float, help="limit on its 99th percentile")
    k.add_argument("--mask", choices=list(MASKS), default="covered", help="which pixels count (default covered)")
    k.add_argument("--convention", choices=list(CONVENTIONS), default="ads",
                   help="ads: the image is kd x E; radiance: a physically based engine's kd/pi x E")
    k.add_argument("--report", help="write the compare-style page (images, heat map, FLIP map, metrics) here")
    _lights_arg(k)

    _fit_parser(sub)

    _sweep_parser(sub)

    _engine_parser(sub)

    _engines_parser(sub)

    b = sub.add_parser("scenes", help="list the bundled scenes and sweeps: name, kind, description")
    b.add_argument("--paths", action="store_true", help="print each one's file instead of its description")

    from adsref.studies import STUDIES

    s = sub.add_parser("study", help="a study of one classic choice against physics: write-up, plots, tables")
    s.add_argument("name", choices=STUDIES + ("all",),
                   help="which study ('all' runs every one into OUT/NAME and links them from OUT/index.html)")
    s.add_argument("--out", required=True, help="output directory (README.md, index.html, results.json, PNGs)")
    s.add_argument("--quick", action="store_true", help="a smaller run (fewer pixels, samples and parameters)")
    s.add_argument("--variant", choices=["scalar_rgb", "llvm_ad_rgb"],
                   help="Mitsuba variant (default: llvm_ad_rgb where LLVM 16+ is found, else scalar_rgb)")
    return p


def _sweep_parser(sub) -> None:
    """``adsref sweep``'s arguments."""
    w = sub.add_parser("sweep", help="a parameter sweep: many compare() points, crash-safe Parquet results, report")
    w.add_argument("sweep", help="sweep file (TOML: a base scene, [harness] settings, [[axes]]), or the name of a "
                                 "bundled sweep (adsref scenes lists them)")
    w.add_argument("--out", required=True, help="results directory (results.parquet, references/, index.html)")
    w.add_argument("--workers", type=_positive_int, help="worker processes of the pool or LocalCluster (default: one per core)")
    w.add_argument("--scheduler", help="'local' (a Dask LocalCluster) or a Dask scheduler address tcp://HOST:PORT "
                                       "(default: a local process pool)")
    w.add_argument("--retries", type=_nonnegative_int, default=2, help="reruns of a failing point (default 2)")
    w.add_argument("--dry-run", action="store_true", help="print the points and the Mitsuba renders they need")
    w.add_argument("--compact", action="store_true", help="only merge DIR's finished rows into fewer files")
    w.add_argument("--wait", action="store_true", help="if another sweep is running into DIR, wait for it to end "
                                                       "(default: exit 2 naming its pid)")


def _engines_parser(sub) -> None:
    """``adsref engines``' arguments."""
    n = sub.add_parser("engines", help="a scene in every real engine, each against adsref's reading of it and "
                                       "against physics (Mitsuba): engines.json and an HTML report")
    n.add_argument("scene", help=SCENE_HELP + "; a TOML scene is exported to glTF first")
    n.add_argument("--out", required=True, help="report directory (index.html, engines.json, images)")
    n.add_argument("--engines", metavar="A,B,...",
                   help="which engines, comma-separated (default: all of " + ", ".join(ENGINE_NAMES) + ")")
    n.add_argument("--width", type=_positive_int, help="image width (default: the scene's)")
    n.add_argument("--height", type=_positive_int, help="image height (default: the scene's)")
    n.add_argument("--spp", type=_positive_int,
                   help="samples per pixel of Mitsuba and of Cycles and EEVEE (default: 64 for Mitsuba, each "
                        "engine's own default for Cycles and EEVEE)")
    n.add_argument("--variant", choices=["scalar_rgb", "llvm_ad_rgb"],
                   help="Mitsuba variant (default: llvm_ad_rgb where LLVM 16+ is found, else scalar_rgb)")


def _engine_parser(sub) -> None:
    g = sub.add_parser("engine", help="render a scene with a real engine (three.js, Babylon.js, Filament, the glTF "
                                      "Sample Viewer, Cycles, EEVEE) into linear float EXR",
                       description="Render SCENE with a real engine through its own glTF loader: linear radiance, no "
                                   "tone mapping, exposure 1, diffuse only unless --specular. Exit status 3 when the "
                                   "engine cannot run here (the line says what to install), 1 when it fails.")
    g.add_argument("name", metavar="NAME", choices=ENGINE_NAMES, help="the engine: " + ", ".join(ENGINE_NAMES))
    g.add_argument("scene", help=SCENE_HELP + "; a TOML scene is exported to glTF first")
    g.add_argument("-o", "--output", required=True, help="output image: .exr (linear float), .png or .npy")
    g.add_argument("--width", type=_positive_int, help="image width (default: the scene's)")
    g.add_argument("--height", type=_positive_int, help="image height (default: the scene's)")
    g.add_argument("--spp", type=_positive_int, help="samples per pixel for Cycles and EEVEE (the web engines take "
                                                     "one sample per pixel, at its centre)")
    g.add_argument("--specular", action="store_true", help="the engine's own material model (default: diffuse only, "
                                                           "each engine's Lambert)")


def _export_parser(sub) -> None:
    e = sub.add_parser("export", help="write a scene as glTF 2.0 with KHR_lights_punctual")
    e.add_argument("scene", help=SCENE_HELP)
    e.add_argument("-o", "--output", required=True, help="output: .glb, or .gltf (the buffer embedded)")
    _lights_arg(e, " and the reading the file's lights are written for (that reading reads them back unchanged)")
    e.add_argument("--validate", action="store_true",
                   help="run the Khronos glTF Validator (npm gltf-validator, through node) on the written file; "
                        "exit 1 on errors or warnings")


def _fit_parser(sub) -> None:
    f = sub.add_parser("fit", help="the classic parameters that bring adsref's render closest to Mitsuba or an image")
    f.add_argument("scene", help=SCENE_HELP)
    f.add_argument("--param", action="append", required=True, metavar="KEY",
                   help="a key path to fit, as in sweeps (lights[0].attenuation, lights[1].outer, ambient.color, "
                        "objects[0].material.shininess); repeat for several")
    f.add_argument("--against", required=True, metavar="mitsuba|IMAGE",
                   help="mitsuba (the scene rendered once by Mitsuba 3) or an image file, read as check reads it")
    f.add_argument("--out", required=True, help="output directory (fitted.toml, fit.json, index.html)")
    f.add_argument("--metric", choices=["rmse", "relmse"], default="rmse", help="what is minimized (default rmse)")
    f.add_argument("--mask", choices=["covered", "interior"], default="covered",
                   help="which pixels count (default covered; interior: away from silhouettes)")
    f.add_argument("--convention", choices=list(CONVENTIONS), default="ads",
                   help="for an image: ads (kd x E) or radiance (a physically based engine's kd/pi x E)")
    f.add_argument("--spp", type=_positive_int, default=64, help="Mitsuba's samples per pixel (default 64)")
    f.add_argument("--variant", choices=["scalar_rgb", "llvm_ad_rgb"], help="Mitsuba variant")
    f.add_argument("--mode", choices=["per-light", "joint"], default="per-light", help="Mitsuba's passes")
    f.add_argument("--max-evaluations", type=_positive_int, help="a limit on the solver's evaluations of the image")
    f.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
    _lights_arg(f)


def _lights_arg(p, more: str = "") -> None:
    p.add_argument("--lights", choices=list(LIGHT_READINGS), default="gltf",
                   help="whose formulas a glTF file's KHR_lights_punctual lights follow (default gltf: the "
                        f"extension's range window and spot ramp){more}")


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def _nonnegative_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        v = -1
    if v < 0:
        raise argparse.ArgumentTypeError(f"expected an integer >= 0, got {text!r}")
    return v


def _mitsuba_args(p) -> None:
    p.add_argument("--spp", type=_positive_int, default=64, help="samples per pixel (default 64)")
    p.add_argument("--variant", choices=["scalar_rgb", "llvm_ad_rgb"],
                   help="Mitsuba variant (default: llvm_ad_rgb where LLVM 16+ is found, else scalar_rgb)")
    p.add_argument("--mode", choices=["per-light", "joint"], default="per-light",
                   help="per-light: one light per render, summed (noise-free for delta lights); joint: all at once")
    p.add_argument("--no-specular", action="store_true", help="Lambert only (no ADS Phong BSDF in Mitsuba)")


def _progress(label: str):
    """A progress callback: a bar redrawn in place on a terminal, or a line per quarter otherwise."""
    tty = sys.stderr.isatty()
    shown = set()

    def report(done: int, total: int) -> None:
        if total < 8:  # small renders finish before a progress line would help
            return
        if tty:
            bar = "#" * int(30 * done / total)
            end = "\n" if done == total else ""
            print(f"\r{label}: [{bar:<30}] {done}/{total}", end=end, file=sys.stderr, flush=True)
        else:
            quarter = 4 * done // total
            if quarter not in shown and quarter > 0:
                shown.add(quarter)
                print(f"{label}: {done}/{total} bands", file=sys.stderr, flush=True)

    return report


def _cmd_render(args) -> int:
    from adsref import load_scene, render
    from adsref.report.images import write_image

    out = check_output_file(args.output, OUTPUT_SUFFIXES)
    scene = load_scene(args.scene, lights=args.lights)
    rs = scene.render
    if not args.quiet:
        print(f"rendering {args.scene}: {rs.width}x{rs.height}, ssaa {rs.ssaa}, shading {rs.shading}", file=sys.stderr)
    result = render(scene, progress=None if args.quiet else _progress("render"), backend=args.backend)
    write_image(out, result.rgb)
    if not args.quiet:
        t = result.timings
        print(f"wrote {out} ({result.stats['triangles']} triangles, {int(result.mask.sum())} covered pixels) in "
              f"{stage_times(t, result.stats)} on {result.stats['backend']}", file=sys.stderr)
    return 0


def stage_times(t: dict, stats: dict) -> str:
    """``375.0 ms wall-clock (setup 4.1 ms; CPU-summed over 2 band threads: raster 13.9 ms, shade 685.1 ms, ...)``:
    the band stages add the threads' times, so they are labelled as such beside the wall-clock total."""
    ms = lambda s: f"{s * 1e3:.1f} ms"  # noqa: E731
    threads = stats.get("band_threads", 1)
    summed = ", ".join(f"{k} {ms(t[k])}" for k in ("raster", "shade", "resolve"))
    over = f"CPU-summed over {threads} band threads" if threads > 1 else "on 1 band thread"
    return f"{ms(t['total'])} wall-clock (geometry + setup {ms(t['geometry'] + t['setup'])}; {over}: {summed})"


def _cmd_mitsuba(args) -> int:
    from adsref import load_scene
    from adsref.report.images import write_image
    from adsref.harness.mitsuba import render_mitsuba

    out = check_output_file(args.output, OUTPUT_SUFFIXES)
    scene = load_scene(args.scene, lights=args.lights)
    res = render_mitsuba(scene, spp=args.spp, variant=args.variant, mode=args.mode, specular=not args.no_specular,
                         progress=lambda k, n, label: print(f"mitsuba pass {k}/{n}: {label}", file=sys.stderr))
    write_image(out, res.rgb)
    for note in res.notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"wrote {out} ({res.variant}, {res.spp} spp, {res.mode}) in {res.seconds:.2f} s", file=sys.stderr)
    return 0


def _cmd_compare(args) -> int:
    from adsref import load_scene
    from adsref.harness.comparison import compare
    from adsref.report.html import write_report

    check_output_dir(args.out)
    scene = load_scene(args.scene, lights=args.lights)
    comp = compare(scene, spp=args.spp, variant=args.variant, mode=args.mode, specular=not args.no_specular,
                   curves=not args.no_curves, ref_spp=args.ref_spp,
                   progress=lambda msg: print(msg, file=sys.stderr, flush=True))
    path = write_report(comp, args.out)
    m = comp.metrics["covered"]
    for note in comp.notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"adsref {comp.timings['adsref_s'] * 1e3:.0f} ms, Mitsuba {comp.timings['mitsuba_s']:.2f} s; covered pixels: "
          f"RMSE {m['rmse']:.4g}, relMSE {m['relmse']:.3g}, PSNR {m['psnr']:.1f} dB, CIEDE2000 {m['cie2000_mean']:.3f}, "
          f"FLIP {m['flip_mean'] if m['flip_mean'] is None else round(m['flip_mean'], 4)}", file=sys.stderr)
    print(f"report: {path.resolve()}", file=sys.stderr)
    return 0


def _cmd_export(args) -> int:
    import warnings

    from adsref import load_scene
    from adsref.export.gltf import check_output, export_gltf

    out = check_output(args.output)
    if args.validate:
        from adsref.export.validate import validator_version

        validator_version()                   # no node or no gltf-validator: one line, before any work
    scene = load_scene(args.scene, lights=args.lights)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        export_gltf(scene, out, lights=args.lights)
    for w in caught:
        print(f"warning: {w.message}", file=sys.stderr)
    print(f"wrote {out} ({len(scene.objects)} objects, {len(scene.lights)} lights)", file=sys.stderr)
    if not args.validate:
        return 0
    from adsref.export.validate import validate_gltf

    report = validate_gltf(out)
    print(report.summary())
    return 0 if report.clean else 1


def _cmd_check(args) -> int:
    from adsref import load_scene
    from adsref.report.check import check_image, load_engine_image, write_check_report

    if args.report:
        check_output_dir(args.report, "--report")
    image = load_engine_image(args.image)
    scene = load_scene(args.scene, lights=args.lights)
    res = check_image(image, scene, metric=args.metric, tol=args.tol, median=args.median, p99=args.p99,
                      mask=args.mask, convention=args.convention, source=args.image)
    print(res.summary())
    if args.report:
        print(f"report: {write_check_report(res, args.report, args.image).resolve()}", file=sys.stderr)
    return 0 if res.passed else 1


def _cmd_engine(args) -> int:
    import tempfile

    from adsref.engines import READINGS, render_engine
    from adsref.engines.scenefile import engine_file
    from adsref.files import write_bytes
    from adsref.report.images import write_image

    out = check_output_file(args.output, OUTPUT_SUFFIXES)
    glb = check_output_file(out.with_suffix(".glb"), (".glb",))
    with tempfile.TemporaryDirectory(prefix="adsref-engine-") as tmp:
        # the file the engine renders: a glTF file as it is, or (a TOML scene, or adsref's light extras, which no
        # engine reads) the file without them, kept beside the image so that the check reads what the engine drew
        ef = engine_file(args.scene, Path(tmp))
        res = render_engine(args.name, ef.path, width=args.width, height=args.height, spp=args.spp,
                            specular=args.specular)
        if ef.written:
            write_bytes(glb, ef.path.read_bytes())
    write_image(out, res.rgb)
    for note in (*ef.notes, *res.notes):
        print(f"note: {note}", file=sys.stderr)
    if ef.written:
        print(f"note: the engine rendered {glb}; check against it: adsref check {out} --scene {glb} --lights "
              f"{READINGS[args.name]} --convention radiance", file=sys.stderr)
    print(f"{res.engine} {res.version}: {res.rgb.shape[1]}x{res.rgb.shape[0]} in {res.seconds:.2f} s: wrote {out}")
    return 0


def _cmd_engines(args) -> int:
    from adsref.engines.lineup import cross_check, parse_engines, run_lineup
    from adsref.engines.report import write_report

    names = parse_engines(args.engines)
    check_output_dir(args.out)
    lineup = run_lineup(args.scene, args.out, names, width=args.width, height=args.height, spp=args.spp or 64,
                        engine_spp=args.spp, variant=args.variant,
                        progress=lambda msg: print(msg, file=sys.stderr, flush=True))
    path = write_report(lineup, args.out)
    print(cross_check(lineup)["line"], file=sys.stderr)
    print(f"report: {path.resolve()} (and engines.json)", file=sys.stderr)
    return 0


def _cmd_sweep(args) -> int:
    import shlex

    from adsref.errors import SweepInterrupted
    from adsref.sweep import run as sweep_run

    if args.scheduler is not None and args.scheduler != "local" and "://" not in args.scheduler:
        raise SceneError(args.scheduler, "--scheduler", "expected 'local' or an address such as tcp://HOST:8786")
    if args.dry_run:
        sweep_run.dry_run(args.sweep, args.out, sys.stdout)
        return 0
    if args.compact:
        merged = sweep_run.compact(args.out, wait=args.wait)
        dataset = Path(args.out) / "results.parquet"
        if merged:
            print(f"compacted {merged} files in {dataset}", file=sys.stderr)
        else:
            print(f"{dataset} is already compacted (its ok rows are in one file, an error row keeps a file of its "
                  "own): nothing to do", file=sys.stderr)
        return 0
    resume = shlex.join(["adsref", *args.argv])
    try:
        _, run = sweep_run.execute(args.sweep, args.out, args.workers, args.scheduler, args.retries, progress=True,
                                   wait=args.wait)
    except SweepInterrupted as exc:
        print(f"adsref: interrupted: {exc.done} of {exc.total} points done ({exc.computed} in this run); resume "
              f"with: {resume}", file=sys.stderr)
        return 130
    except KeyboardInterrupt:
        print(f"adsref: interrupted before any point ran; start again with: {resume}", file=sys.stderr)
        return 130
    out = Path(args.out)
    print(f"sweep: {run.points} points, {run.computed} computed now and {run.reused} already done; Mitsuba renders: "
          f"{run.rendered} made, {run.references - run.rendered} reused; results {out / 'results.parquet'}, report "
          f"{(out / 'index.html').resolve()}; {run.failed} failed", file=sys.stderr)
    return 1 if run.failed else 0


def _cmd_scenes(args) -> int:
    from adsref.scene import bundled

    rows = bundled.scenes() + bundled.sweeps()
    width = max(len(b.name) for b in rows)
    for b in rows:
        print(f"{b.name:<{width}}  {b.kind:<5}  {b.path if args.paths else b.description}")
    return 0


def _cmd_study(args) -> int:
    from adsref.studies import STUDIES, run_study

    names = STUDIES if args.name == "all" else (args.name,)
    for name in names:
        check_output_dir(Path(args.out) / name if args.name == "all" else args.out)
    done = {}
    for name in names:
        out = Path(args.out) / name if args.name == "all" else Path(args.out)
        print(f"study {name}: running{' (quick)' if args.quick else ''}", file=sys.stderr, flush=True)
        study = run_study(name, out, quick=args.quick, variant=args.variant,
                          progress=lambda msg, n=name: print(f"study {n}: {msg}", file=sys.stderr, flush=True))
        done[name] = study
        for finding in study.findings:
            print(f"  - {finding}", file=sys.stderr)
        print(f"write-up: {(out / 'README.md').resolve()} (and index.html)", file=sys.stderr)
    if args.name == "all":
        from adsref.studies import write_index

        print(f"index of the studies: {write_index(args.out, done).resolve()}", file=sys.stderr)
    return 0


def _cmd_fit(args) -> int:
    from adsref import load_scene
    from adsref.fitting import fit
    from adsref.fitting.outputs import summary, write_fit, writable
    from adsref.fitting.params import resolve_all

    scene = load_scene(args.scene, lights=args.lights)
    resolve_all(scene, args.param)   # an unknown or unfittable key: exit 2 before any rendering
    writable(scene)
    out = check_output_dir(args.out)
    target = "mitsuba" if args.against == "mitsuba" else args.against
    if target != "mitsuba":
        from adsref.report.check import load_engine_image

        load_engine_image(target)   # a bad image: exit 2 before the work
    say = (lambda msg: None) if args.quiet else (lambda msg: print(msg, file=sys.stderr))
    bars = []

    def progress(evaluation: int, loss: float) -> None:   # a bar from the solver's first evaluation on
        if not bars:
            from tqdm import tqdm

            bars.append(tqdm(unit=" evaluations", file=sys.stderr, leave=False, dynamic_ncols=True))
        bars[0].update(1)
        bars[0].set_postfix_str(f"{args.metric} {loss:.5g}")

    try:
        result = fit(scene, args.param, target, metric=args.metric, mask=args.mask, spp=args.spp,
                     convention=args.convention, variant=args.variant, mode=args.mode,
                     progress=None if args.quiet else progress, say=say, max_evaluations=args.max_evaluations)
    finally:
        for bar in bars:
            bar.close()
    page = write_fit(result, out)
    s = summary(result)
    for key, value in result.params.items():
        print(f"{key} = {value}  (standard error {result.stderr[key]})")
    m = args.metric
    print(f"{m}: {s['initial'][m]:.6g} -> {s['final'][m]:.6g} over {result.mask_name} pixels; "
          f"{result.iterations} evaluations, {result.seconds['fit']:.2f} s ({result.gradient}); {result.stop_reason}")
    say(f"wrote {out / 'fitted.toml'}, {out / 'fit.json'} and {page}")
    return 0


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    args = _parser().parse_args(argv)
    args.argv = argv   # the command as given (``sweep`` prints it as the command that resumes an interrupted run)
    tune_allocator()
    try:
        return {"render": _cmd_render, "mitsuba": _cmd_mitsuba, "compare": _cmd_compare, "export": _cmd_export,
                "check": _cmd_check, "fit": _cmd_fit, "engine": _cmd_engine, "engines": _cmd_engines, "sweep": _cmd_sweep,
                "study": _cmd_study, "scenes": _cmd_scenes}[args.command](args)
    except SceneError as exc:
        print(f"adsref: error: {exc}", file=sys.stderr)
        return 2
    except EngineUnavailable as exc:
        print(f"adsref: error: {exc}", file=sys.stderr)
        return 3
    except EngineError as exc:
        print(f"adsref: error: {exc}", file=sys.stderr)
        return 1
    except OutputWriteError as exc:
        print(f"adsref: error: {exc}", file=sys.stderr)
        return 1
    except MemoryError:
        print("adsref: error: out of memory (the estimate of adsref.pipeline.budget was too low for this machine); "
              "lower render.max_memory or ADSREF_MAX_MEMORY, or render smaller", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("adsref: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:      # the reader went away (``adsref check ... | head``): stop quietly, as cat does
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())      # so that Python's flush of stdout at exit raises nothing more
        return 141                                 # 128 + SIGPIPE, the shell's status for a killed writer
    except Exception:
        traceback.print_exc()
        print("adsref: internal error (the traceback above is a bug report)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
