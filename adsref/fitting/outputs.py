"""What ``adsref fit`` writes: ``fitted.toml`` (the scene with the fitted values, loadable as is), ``fit.json`` (the
``fit`` schema of :mod:`adsref.schemas`) and ``index.html`` (target, initial and fitted renders, heat maps before
and after, the loss against evaluation, each parameter's path), each written to a temporary name and renamed into
place (:mod:`adsref.files`).

``fitted.toml`` is the scene's own TOML with the fitted keys set (file paths made relative to the output
folder).  A scene that is not a TOML file (a glTF file, a scene built in Python) is written whole from its
dataclasses, each mesh given directly as a PLY file under ``meshes/`` (positions, faces and normals, as the
scene had them).
"""

from __future__ import annotations

import html
import os
import tomllib
from pathlib import Path

import numpy as np

from adsref.errors import SceneError
from adsref.files import atomic_path, check_output_dir, write_text
from adsref.fitting.run import FitResult
from adsref.materials.colors import to_srgb8
from adsref.report.html import REPORT_CSS, _heatmap, difference_map, save_figure, write_json
from adsref.report.html import _fmt as html_fmt
from adsref.report.images import save_png
from adsref.scene.keys import parse_key, set_key
from adsref.scene.model import MeshData, Scene
from adsref.scene.validate import scene_to_dict
from adsref.schemas import SCHEMA_VERSIONS

FILE_KEYS = ("mesh", "texture")


def writable(scene: Scene) -> None:
    """Refuse, before the work starts, a scene whose fitted TOML cannot be written: meshes with texture images or
    vertex colours given directly (a glTF file's), which a PLY file here would not carry."""
    for i, obj in enumerate(scene.objects):
        m = obj.mesh
        if isinstance(m, MeshData) and (m.texture is not None or m.colors is not None or
                                        any(getattr(m, c) is not None for c in ("ka", "kd", "ks"))):
            raise SceneError(scene.source, f"objects[{i}]", "fitted.toml cannot carry this mesh's texture or vertex "
                                                            "colours (a mesh given directly, e.g. from a glTF file)")


def fitted_toml(result: FitResult, out: Path) -> str:
    """The fitted scene as TOML text."""
    import tomli_w

    scene = result.scene
    src = Path(scene.source)
    if src.suffix.lower() == ".toml" and src.is_file():
        with src.open("rb") as fh:
            data = tomllib.load(fh)
        base = src.parent
        for key, value in result.params.items():
            set_key(data, parse_key(key), value, str(src))
        _relocate(data, base, out)
    else:
        data = _whole(scene, out)
    head = (f"# adsref fit: {', '.join(result.params)} fitted to {result.target_label}\n"
            f"# {result.metric} {_fmt(result.initial.get(result.metric))} -> {_fmt(result.final.get(result.metric))} "
            f"over {result.mask_name} pixels\n")
    return head + tomli_w.dumps(_finite(data))


def _relocate(data: dict, base: Path, out: Path) -> None:
    """File names relative to the scene's folder, made relative to ``out``."""
    def fix(name):
        p = Path(name)
        if p.is_absolute() or not (base / p).exists():
            return name
        return os.path.relpath((base / p).resolve(), out.resolve())

    if isinstance(data.get("gltf"), str):
        data["gltf"] = fix(data["gltf"])
    for obj in data.get("objects", []):
        if isinstance(obj.get("mesh"), str):
            obj["mesh"] = fix(obj["mesh"])
        mat = obj.get("material", {})
        if isinstance(mat.get("texture"), str) and mat["texture"] != "mesh":
            mat["texture"] = fix(mat["texture"])


def _whole(scene: Scene, out: Path) -> dict:
    """A scene not read from TOML: its dataclasses as a table, meshes given directly written as PLY files."""
    import trimesh

    data = scene_to_dict(scene)
    for i, (obj, t) in enumerate(zip(scene.objects, data["objects"])):
        if isinstance(obj.mesh, MeshData):
            m = obj.mesh
            name = Path("meshes") / f"object{i}.ply"
            mesh = trimesh.Trimesh(m.vertices, m.faces, vertex_normals=m.normals, process=False)
            (out / "meshes").mkdir(exist_ok=True)
            ply = trimesh.exchange.ply.export_ply(mesh, encoding="binary", vertex_normal=m.normals is not None)
            with atomic_path(out / name) as tmp:
                Path(tmp).write_bytes(ply)
            t["mesh"] = name.as_posix()
            if m.normals is not None:
                t["normals"] = "mesh"
    if scene.base_dir is not None:
        _relocate(data, Path(scene.base_dir), out)
    return data


def _finite(data):
    """TOML has inf and nan; ``tomli_w`` writes them.  Tuples become arrays."""
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items() if v is not None}
    if isinstance(data, (list, tuple)):
        return [_finite(v) for v in data]
    if isinstance(data, np.generic):
        return data.item()
    return data


def summary(result: FitResult) -> dict:
    """The ``fit.json`` content (schema ``fit``)."""
    labels = result.labels
    corr = {a: {b: float(result.correlation[i, j]) for j, b in enumerate(labels)} for i, a in enumerate(labels)}
    return {"schema_version": SCHEMA_VERSIONS["fit"], "scene": result.scene.source, "target": result.target_label,
            "metric": result.metric, "mask": result.mask_name, "params": result.params,
            "initial_params": result.initial_params, "initial": result.initial, "final": result.final,
            "iterations": result.iterations, "jacobians": result.jacobians, "stop_reason": result.stop_reason,
            "stderr": result.stderr, "correlations": corr, "gradient": result.gradient, "seconds": result.seconds,
            "notes": result.notes, "history": result.history}


def write_fit(result: FitResult, out_dir) -> Path:
    """``fitted.toml``, ``fit.json``, ``index.html`` and its pictures into ``out_dir``; returns the page's path."""
    out = check_output_dir(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_text(out / "fitted.toml", fitted_toml(result, out))
    write_json(out / "fit.json", summary(result))
    _pictures(result, out)
    path = out / "index.html"
    write_text(path, _page(result))
    return path


def _pictures(result: FitResult, out: Path) -> None:
    imgs, mask = result.images, result.mask
    scale = 1.0 / max(float(np.percentile(np.concatenate([v.ravel() for v in imgs.values()]), 99.5)), 1e-6)
    for name, img in imgs.items():
        save_png(out / f"{name}.png", to_srgb8(img * scale))
    before = np.where(mask, difference_map(imgs["initial"], imgs["target"]), 0.0)
    after = np.where(mask, difference_map(imgs["final"], imgs["target"]), 0.0)
    top = max(float(before.max()), 1e-12)
    _heatmap(out / "diff_initial.png", before, "|initial - target| (fit mask)", "absolute difference", "inferno", top)
    _heatmap(out / "diff_final.png", after, "|fitted - target| (same scale)", "absolute difference", "inferno", top)
    _heatmap(out / "diff_final_own.png", after, "|fitted - target| (own scale)", "absolute difference", "inferno")
    _history_plots(result, out)


def _history_plots(result: FitResult, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    h = result.history
    ev = [r["evaluation"] for r in h]
    fig, ax = plt.subplots(figsize=(5.6, 3.6), dpi=100)
    ax.semilogy(ev, [max(r["loss"], 1e-16) for r in h], "o-", ms=3)
    ax.set_xlabel("evaluation of the image")
    ax.set_ylabel(result.metric)
    ax.set_title("loss against evaluation", fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    save_figure(fig, out / "loss.png")
    plt.close(fig)
    xs = np.array([r["x"] for r in h])
    n = xs.shape[1]
    cols = min(n, 3)
    rows = -(-n // cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.4 * cols, 2.4 * rows), dpi=100, squeeze=False)
    for j, label in enumerate(result.labels):
        ax = axes[j // cols][j % cols]
        ax.plot(ev, xs[:, j], ".-", ms=3)
        ax.set_title(label, fontsize=8)
        ax.tick_params(labelsize=7)
        ax.grid(True, alpha=0.3)
    for j in range(n, rows * cols):
        axes[j // cols][j % cols].axis("off")
    fig.tight_layout()
    save_figure(fig, out / "paths.png")
    plt.close(fig)


def _fmt(v) -> str:
    """A number as the reports write it; three as ``(a, b, c)``."""
    return "(" + ", ".join(html_fmt(c) for c in v) + ")" if isinstance(v, list) else html_fmt(v)


def _page(r: FitResult) -> str:
    esc = html.escape
    rows = "".join(f"<tr><td><code>{esc(k)}</code></td><td>{_fmt(r.initial_params[k])}</td><td>{_fmt(v)}</td>"
                   f"<td>{_fmt(r.stderr[k])}</td></tr>" for k, v in r.params.items())
    metrics = "".join(f"<tr><td>{k}</td><td>{_fmt(r.initial.get(k))}</td><td>{_fmt(r.final.get(k))}</td></tr>"
                      for k in ("rmse", "relmse", "max_abs", "psnr", "cie2000_mean", "flip_mean"))
    notes = "".join(f"<li>{esc(n)}</li>" for n in r.notes) or "<li>none</li>"
    s = r.seconds
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>adsref fit: {esc(r.scene.source)}</title>
<style>
{REPORT_CSS}</style></head><body>
<h1>adsref fit</h1>
<p>Scene <code>{esc(r.scene.source)}</code> fitted to <b>{esc(r.target_label)}</b>: {esc(r.metric)} over the
{esc(r.mask_name)} pixels ({int(r.mask.sum())}), {r.iterations} evaluations of the image and {r.jacobians} of its
Jacobian ({esc(r.gradient)}); the solver stopped because: {esc(r.stop_reason)}</p>
<div class="row">
<figure><img src="target.png" alt="target"><figcaption>target</figcaption></figure>
<figure><img src="initial.png" alt="initial"><figcaption>adsref, initial parameters</figcaption></figure>
<figure><img src="final.png" alt="fitted"><figcaption>adsref, fitted (same exposure)</figcaption></figure>
</div>
<div class="row">
<figure><img src="diff_initial.png" alt="difference before"><figcaption>before the fit</figcaption></figure>
<figure><img src="diff_final.png" alt="difference after"><figcaption>after, on the same scale</figcaption></figure>
<figure><img src="diff_final_own.png" alt="difference after, own scale"><figcaption>after, on its own scale: the
error floor that remains</figcaption></figure>
</div>
<h2>Parameters</h2>
<table><tr><th>key</th><th>initial</th><th>fitted</th><th>standard error</th></tr>{rows}</table>
<p>Standard errors from the Gauss-Newton covariance at the solution; fit.json also holds the correlations.</p>
<h2>Metrics (adsref's renders against the target)</h2>
<table><tr><th>metric</th><th>initial</th><th>fitted</th></tr>{metrics}</table>
<div class="row">
<figure><img src="loss.png" alt="loss"><figcaption>the loss at each evaluation</figcaption></figure>
<figure><img src="paths.png" alt="parameter paths"><figcaption>each number's path</figcaption></figure>
</div>
<h2>Run time</h2>
<table><tr><th>part</th><th>seconds</th></tr><tr><td>the target's render</td><td>{s['reference']:.3f}</td></tr>
<tr><td>the fit</td><td>{s['fit']:.3f}</td></tr><tr><td>in all</td><td>{s['total']:.3f}</td></tr></table>
<h2>Notes</h2><ul>{notes}</ul>
<p><small>fitted.toml is the scene with the fitted values (adsref render fitted.toml); fit.json holds the numbers.</small></p>
</body></html>
"""
