"""Stability report: every case of stability_cases.py in adsref and in Mitsuba 3, as a Markdown table.

Run:  python comparisons/stability_report.py [--spp 16] [--variant scalar_rgb] [--out comparisons/stability.md]

For each case: what must happen, adsref's result against the expected value
(or the error it raised), whether it passed, and Mitsuba's render of the same
scene (finite or not, and its difference from adsref's comparable layers),
because a Mitsuba reference that is itself non-finite must be reported, not
turned into NaN metrics.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np

import adsref
from stability_cases import build_scene, catalogue  # the sibling module: this file runs as a script


def mitsuba_column(scene, spp, variant) -> str:
    from adsref.harness.comparison import compare

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            comp = compare(scene, spp=spp, variant=variant)
    except Exception as exc:  # Mitsuba itself failing on a corner is a result to report
        return f"error: {type(exc).__name__}: {str(exc).splitlines()[0][:80]}"
    m = comp.mitsuba
    bad = int((~m.finite).sum()) if m.finite is not None else 0
    cov = comp.metrics["covered"]
    if cov["pixels"] == 0:
        return f"finite, nothing covered ({'; '.join(comp.notes) or 'ok'})" if not bad else f"{bad} non-finite px"
    finite = "finite" if not bad else f"{bad} non-finite px (excluded)"
    peak = float(np.abs(comp.adsref_image).max()) or 1.0
    return f"{finite}; RMSE/peak vs adsref {cov['rmse'] / peak:.2e}"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--spp", type=int, default=16)
    ap.add_argument("--variant", default="scalar_rgb")
    ap.add_argument("--out", default=str(Path(__file__).resolve().parent / "stability.md"))
    args = ap.parse_args()
    rows = []
    cases = catalogue()
    for k, case in enumerate(cases):
        print(f"[{k + 1}/{len(cases)}] {case.name}", file=sys.stderr, flush=True)
        if case.error:
            try:
                build_scene(case)
                got, ok, mit = "accepted (!)", False, "n/a"
            except adsref.SceneError as exc:
                got, ok, mit = f"SceneError: {exc.message}", case.error in str(exc), "n/a (refused at load)"
            rows.append((case.name, case.what, got, f"error containing '{case.error}'", "", ok, mit))
            continue
        scene = build_scene(case)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            res = adsref.render(scene)
        got, expected, err, ok = case.check(res)
        ok = ok and bool(np.all(np.isfinite(res.rgb)))
        if case.warns:
            ok = ok and any(case.warns in str(w.message) for w in caught)
            got = f"{got}; warned" if ok else got
        mit = mitsuba_column(scene, args.spp, args.variant) if case.mitsuba else "not rendered (no counterpart)"
        rows.append((case.name, case.what, got, expected, f"{err:.2e}", ok, mit))
    lines = ["# Stability report", "",
             f"Regenerate: `python comparisons/stability_report.py` (Mitsuba {args.variant}, {args.spp} spp, per-light; "
             f"adsref's Phong pass on {adsref.render(adsref.Scene()).stats['backend']}, the default backend). "
             "Every case is also a test (`tests/test_stability.py`). adsref's probe values are closed-form "
             "(adsref/testing/analytic.py); the Mitsuba column is Mitsuba's render of the same scene against adsref's "
             "comparable layers (RMSE over covered pixels, relative to adsref's peak).", "",
             "| case | expected behaviour | adsref | expected | error | pass | Mitsuba |",
             "|---|---|---|---|---|---|---|"]
    for name, what, got, exp, err, ok, mit in rows:
        cells = [name, what, got, exp, err, "yes" if ok else "**NO**", mit]
        lines.append("| " + " | ".join(str(c).replace("|", "/") for c in cells) + " |")
    n_ok = sum(r[5] for r in rows)
    lines += ["", f"{n_ok} of {len(rows)} cases pass."]
    Path(args.out).write_text("\n".join(lines) + "\n")
    print(f"wrote {args.out}: {n_ok}/{len(rows)} pass", file=sys.stderr)


if __name__ == "__main__":
    main()
