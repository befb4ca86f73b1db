"""Command line (SPEC section 6): ``adsref render``, ``adsref mitsuba``, ``adsref compare``; ``adsref study``.

Exit status: 0 on success, 2 on a bad scene or argument (one line naming the
file and key), 1 on an internal failure.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

from adsref.errors import SceneError
from adsref.report.images import OUTPUT_SUFFIXES
from adsref.pipeline.memory import tune_allocator


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # argparse exits 2 too; keep its one-line form
        self.print_usage(sys.stderr)
        print(f"adsref: error: {message}", file=sys.stderr)
        sys.exit(2)


def _parser() -> argparse.ArgumentParser:
    p = _Parser(prog="adsref", description="Classic ADS lighting: reference rasterizer.")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)
    r = sub.add_parser("render", help="render a scene with the ADS rasterizer")
    r.add_argument("scene", help="scene file (TOML)")
    r.add_argument("-o", "--output", required=True, help="output image: .exr (HDR), .png (sRGB 8-bit) or .npy")
    r.add_argument("--quiet", action="store_true", help="print nothing on success")
    r.add_argument("--backend", choices=["auto", "numpy", "drjit"],
                   help="who runs the Phong pass (default ADSREF_BACKEND, else auto: the drjit kernel where it can)")

    m = sub.add_parser("mitsuba", help="render the matched physically based image with Mitsuba 3")
    m.add_argument("scene", help="scene file (TOML)")
    m.add_argument("-o", "--output", required=True, help="output image: .exr, .png or .npy")
    _mitsuba_args(m)

    c = sub.add_parser("compare", help="adsref against Mitsuba: images, metrics, report")
    c.add_argument("scene", help="scene file (TOML)")
    c.add_argument("--out", required=True, help="report directory (index.html, metrics.json, PNGs)")
    _mitsuba_args(c)
    c.add_argument("--no-curves", action="store_true", help="skip the error-against-run-time measurements")
    c.add_argument("--ref-spp", type=_positive_int, help="spp of the converged reference for the curves (4 x spp)")

    from adsref.studies import STUDIES

    s = sub.add_parser("study", help="a study of one classic choice against physics: write-up, plots, tables")
    s.add_argument("name", choices=STUDIES + ("all",), help="which study ('all' runs every one into OUT/NAME)")
    s.add_argument("--out", required=True, help="output directory (README.md, index.html, results.json, PNGs)")
    s.add_argument("--quick", action="store_true", help="a smaller run (fewer pixels, samples and parameters)")
    s.add_argument("--variant", choices=["scalar_rgb", "llvm_ad_rgb"],
                   help="Mitsuba variant (default: llvm_ad_rgb where LLVM 16+ is found, else scalar_rgb)")
    return p


def _positive_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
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

    out = _check_output(args.output)
    scene = load_scene(args.scene)
    rs = scene.render
    if not args.quiet:
        print(f"rendering {args.scene}: {rs.width}x{rs.height}, ssaa {rs.ssaa}, shading {rs.shading}", file=sys.stderr)
    result = render(scene, progress=None if args.quiet else _progress("render"), backend=args.backend)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_image(out, result.rgb)
    if not args.quiet:
        t = result.timings
        print(f"wrote {out} ({result.stats['triangles']} triangles, {int(result.mask.sum())} covered pixels) in "
              f"{t['total'] * 1e3:.1f} ms (raster {t['raster'] * 1e3:.1f} ms, shade {t['shade'] * 1e3:.1f} ms on "
              f"{result.stats['backend']})",
              file=sys.stderr)
    return 0


def _check_output(path: str) -> Path:
    out = Path(path)
    if out.suffix.lower() not in OUTPUT_SUFFIXES:
        raise SceneError(str(out), "-o", f"expected an output ending in {', '.join(OUTPUT_SUFFIXES)}, got \"{out.name}\"")
    return out


def _cmd_mitsuba(args) -> int:
    from adsref import load_scene
    from adsref.report.images import write_image
    from adsref.harness.mitsuba import render_mitsuba

    out = _check_output(args.output)
    scene = load_scene(args.scene)
    res = render_mitsuba(scene, spp=args.spp, variant=args.variant, mode=args.mode, specular=not args.no_specular,
                         progress=lambda k, n, label: print(f"mitsuba pass {k}/{n}: {label}", file=sys.stderr))
    out.parent.mkdir(parents=True, exist_ok=True)
    write_image(out, res.rgb)
    for note in res.notes:
        print(f"note: {note}", file=sys.stderr)
    print(f"wrote {out} ({res.variant}, {res.spp} spp, {res.mode}) in {res.seconds:.2f} s", file=sys.stderr)
    return 0


def _cmd_compare(args) -> int:
    from adsref import load_scene
    from adsref.harness.comparison import compare
    from adsref.report.html import write_report

    scene = load_scene(args.scene)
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


def _cmd_study(args) -> int:
    from adsref.studies import STUDIES, run_study

    names = STUDIES if args.name == "all" else (args.name,)
    for name in names:
        out = Path(args.out) / name if args.name == "all" else Path(args.out)
        print(f"study {name}: running{' (quick)' if args.quick else ''}", file=sys.stderr, flush=True)
        study = run_study(name, out, quick=args.quick, variant=args.variant,
                          progress=lambda msg, n=name: print(f"study {n}: {msg}", file=sys.stderr, flush=True))
        for finding in study.findings:
            print(f"  - {finding}", file=sys.stderr)
        print(f"write-up: {(out / 'README.md').resolve()} (and index.html)", file=sys.stderr)
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    tune_allocator()
    try:
        return {"render": _cmd_render, "mitsuba": _cmd_mitsuba, "compare": _cmd_compare,
                "study": _cmd_study}[args.command](args)
    except SceneError as exc:
        print(f"adsref: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("adsref: interrupted", file=sys.stderr)
        return 130
    except Exception:
        traceback.print_exc()
        print("adsref: internal error (the traceback above is a bug report)", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
