"""Command line: ``adsref render SCENE -o OUT`` (SPEC section 6).

Exit status: 0 on success, 2 on a bad scene or argument (one line naming the
file and key), 1 on an internal failure.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

from .errors import SceneError
from .images import OUTPUT_SUFFIXES
from .memory import tune_allocator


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
    return p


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
    from . import load_scene, render
    from .images import write_image

    out = Path(args.output)
    if out.suffix.lower() not in OUTPUT_SUFFIXES:
        raise SceneError(str(out), "-o", f"expected an output ending in {', '.join(OUTPUT_SUFFIXES)}, got \"{out.name}\"")
    scene = load_scene(args.scene)
    rs = scene.render
    if not args.quiet:
        print(f"rendering {args.scene}: {rs.width}x{rs.height}, ssaa {rs.ssaa}, shading {rs.shading}", file=sys.stderr)
    result = render(scene, progress=None if args.quiet else _progress("render"))
    out.parent.mkdir(parents=True, exist_ok=True)
    write_image(out, result.rgb)
    if not args.quiet:
        t = result.timings
        print(f"wrote {out} ({result.stats['triangles']} triangles, {int(result.mask.sum())} covered pixels) in "
              f"{t['total'] * 1e3:.1f} ms (raster {t['raster'] * 1e3:.1f} ms, shade {t['shade'] * 1e3:.1f} ms)",
              file=sys.stderr)
    return 0


def main(argv=None) -> int:
    args = _parser().parse_args(argv)
    tune_allocator()
    try:
        return {"render": _cmd_render}[args.command](args)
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
