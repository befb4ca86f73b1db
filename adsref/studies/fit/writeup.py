"""The fit study's write-up: one row per bundled scene (the fitted parameters, the RMSE before and after, the
floor with exact shadows, what is left), the headline numbers and the findings."""

from __future__ import annotations

from adsref.studies.fit.theory import SPP, left
from adsref.studies.writeup import Section, Study, Table, docstring_setup


def shadow_share(row: dict) -> float | None:
    """The part of the floor that exact shadows remove: ``1 - floor with shadows / floor``."""
    if row["shadowed"] is None or row["final"] <= 0:
        return None
    return 1.0 - row["shadowed"] / row["final"]


def headline(rows: list[dict]) -> dict[str, float]:
    """Per scene: the RMSE before and after the fit, relative to the target's mean, with exact shadows where
    they matter, and the number of values fitted."""
    out = {}
    for r in rows:
        n = r["name"]
        out[f"initial_rmse.{n}"] = r["initial"]
        out[f"final_rmse.{n}"] = r["final"]
        out[f"floor_relative.{n}"] = r["final"] / r["mean_target"] if r["mean_target"] > 0 else float("nan")
        out[f"numbers.{n}"] = float(sum(3 if isinstance(v, list) else 1 for v in r["params"].values()))
        if r["shadowed"] is not None:
            out[f"shadowed_rmse.{n}"] = r["shadowed"]
    return out


def _value(v) -> str:
    return "[" + ", ".join(f"{c:.4g}" for c in v) + "]" if isinstance(v, list) else f"{v:.4g}"


def table(rows: list[dict]) -> Table:
    body = [[r["name"], ", ".join(r["keys"]), r["initial"], r["final"],
             r["shadowed"] if r["shadowed"] is not None else float("nan"),
             100 * r["final"] / r["mean_target"] if r["mean_target"] > 0 else float("nan"), r["iterations"],
             left(r["scene"], shadow_share(r))] for r in rows]
    return Table("The best classic fit of each bundled scene to Mitsuba", ["scene", "fitted", "RMSE as given",
                                                                            "RMSE fitted", "fitted, exact shadows",
                                                                            "floor % of mean", "evaluations",
                                                                            "what is left"], body,
                 note="RMSE over covered pixels against Mitsuba's render (linear radiance); floor %: the fitted "
                      "RMSE over the target's mean there; exact shadows: the same fit with adsref's "
                      "shadows = \"exact\" (n/a where they do not change the render).")


def values_table(rows: list[dict]) -> Table:
    body = [[r["name"], k, _value(r["initial_params"][k]), _value(v)] for r in rows for k, v in r["params"].items()]
    return Table("The fitted values", ["scene", "key", "as given", "fitted"], body)


def findings(rows: list[dict]) -> list[str]:
    out = []
    for r in rows:
        share = shadow_share(r)
        text = (f"{r['name']}: fitting {', '.join(r['keys'])} takes the RMSE from {r['initial']:.3g} to "
                f"{r['final']:.3g} ({100 * r['final'] / max(r['mean_target'], 1e-30):.2g} % of the mean)")
        if r["shadowed"] is not None:
            text += f"; with exact shadows the floor is {r['shadowed']:.3g}"
        out.append(text + f". Left: {left(r['scene'], share)}.")
    return out


def study(doc: str, rows: list[dict], quick: bool, timings: dict) -> Study:
    setup = (docstring_setup(doc) + "\n\n" + f"Mitsuba at {SPP[quick]} spp per light; "
             + ("a quick run: each scene 48 pixels wide, fits capped at 30 evaluations." if quick else
                "each scene at its own size.") + " The command also writes `arrays.npz`: per scene Mitsuba's "
             "image, the fitted render and the mask compared.")
    arrays = {f"{kind}: {r['name']}": img for r in rows for kind, img in r["images"].items()}
    return Study(name="fit", title="The best classic fit of each bundled scene, and the floor that remains",
                 setup=setup, findings=findings(rows), headline=headline(rows), timings=timings, arrays=arrays,
                 sections=[Section("Fits and floors", "", [table(rows)]),
                           Section("The fitted values", "", [values_table(rows)])])
