"""Stable formats: every JSON output and the sweep table carry schema_version and validate against the JSON
Schemas shipped in adsref/schemas; mutated outputs do not.  The public modules' ``__all__`` names exist and are
documented."""

from __future__ import annotations

import copy
import dataclasses
import importlib
import inspect
import json
import tomllib
from pathlib import Path

import jsonschema
import numpy as np
import pyarrow.parquet as pq
import pytest

import adsref
from adsref import schemas
from sweep_scenes import write as write_sweep

ROOT = Path(__file__).resolve().parents[1]
SCENE = {"render": {"width": 32, "height": 24, "shading": "phong"},
         "ambient": {"color": [0.05, 0.05, 0.05]},
         "objects": [{"mesh": "sphere", "subdivisions": 2, "material": {"diffuse": [0.8, 0.3, 0.2]}}],
         "lights": [{"type": "point", "position": [1, 2, 3], "color": [4, 4, 4]}]}


def _documented_keys(schema: dict, node: dict, data, path="") -> list[str]:
    """Keys of ``data`` that ``node`` (a sub-schema of ``schema``) does not describe, as paths."""
    while "$ref" in node:
        node = schema["$defs"][node["$ref"].rsplit("/", 1)[1]] | {k: v for k, v in node.items() if k != "$ref"}
    out = []
    if isinstance(data, dict) and ("properties" in node or "additionalProperties" in node):
        props = node.get("properties", {})
        for k, v in data.items():
            sub = props.get(k, node.get("additionalProperties"))
            if not isinstance(sub, dict):
                out.append(f"{path}/{k}")
            else:
                out += _documented_keys(schema, sub, v, f"{path}/{k}")
    elif isinstance(data, list) and isinstance(node.get("items"), dict):
        for i, v in enumerate(data):
            out += _documented_keys(schema, node["items"], v, f"{path}/{i}")
    return out


def _valid(name: str, data) -> None:
    schemas.validate(name, data)
    assert data["schema_version"] == schemas.SCHEMA_VERSIONS[name]
    schema = schemas.load(name)
    assert _documented_keys(schema, schema, data) == [], "keys the schema does not describe"


def _invalid(name: str, data, *mutations) -> None:
    """Each mutation (a function changing a copy of ``data``) makes ``data`` fail validation."""
    for mutate in mutations:
        bad = copy.deepcopy(data)
        mutate(bad)
        with pytest.raises(jsonschema.ValidationError):
            schemas.validate(name, bad)


def _set(key, value):
    def f(d):
        target = d
        *head, last = key.split("/")
        for k in head:
            target = target[k]
        target[last] = value
    return f


def _drop(key):
    def f(d):
        target = d
        *head, last = key.split("/")
        for k in head:
            target = target[k]
        del target[last]
    return f


# ---- the schemas themselves


@pytest.mark.parametrize("name", schemas.NAMES)
def test_schema_is_2020_12_with_id_version_and_every_field_described(name):
    schema = schemas.load(name)
    jsonschema.Draft202012Validator.check_schema(schema)
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    assert schema["$id"] == f"urn:adsref:schema:{name}" and schema["title"] and schema["description"]
    assert schema["properties"]["schema_version"]["const"] == schemas.SCHEMA_VERSIONS[name]
    assert "schema_version" in schema["required"]

    def walk(node, where):
        for key in ("properties", "$defs"):
            for k, sub in node.get(key, {}).items():
                assert sub.get("description"), f"{name}: {where}/{k} has no description"
                walk(sub, f"{where}/{k}")
        for key in ("items", "additionalProperties"):
            if isinstance(node.get(key), dict):
                walk(node[key], f"{where}/{key}")
        for sub in node.get("anyOf", []):
            walk(sub, where)

    walk(schema, "")


def test_the_two_metrics_files_share_one_definition_of_the_metrics():
    a, b = schemas.load("compare-metrics"), schemas.load("check-metrics")
    assert a["$defs"] == b["$defs"]


def test_schemas_ship_as_package_data():
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["adsref"]
    assert "schemas/*.json" in data
    files = sorted(p.name for p in (ROOT / "adsref" / "schemas").glob("*.json"))
    assert files == sorted(f"{n}.schema.json" for n in schemas.NAMES)
    with pytest.raises(ValueError, match="unknown schema 'nope'"):
        schemas.load("nope")


# ---- real outputs


@pytest.fixture(scope="module")
def compare_json(tmp_path_factory):
    from adsref.comparison import compare
    from adsref.report.html import write_report

    out = tmp_path_factory.mktemp("compare")
    comp = compare(adsref.scene_from_dict(SCENE), spp=2, variant="scalar_rgb", curves=True, ref_spp=4,
                   spp_levels=(1,), ssaa_levels=(1,), shading_modes=("phong",))
    write_report(comp, out)
    return json.loads((out / "metrics.json").read_text())


def test_compare_metrics_json_validates(compare_json):
    _valid("compare-metrics", compare_json)
    assert list(compare_json)[0] == "schema_version" and len(compare_json["curves"]) == 2


def test_mutated_compare_metrics_json_fails(compare_json):
    _invalid("compare-metrics", compare_json, _drop("covered"), _drop("timings/adsref_s"),
             _set("covered/rmse", "0.1"), _set("mitsuba/spp", 1.5), _set("schema_version", 2),
             _drop("schema_version"), _set("mitsuba/mode", "together"), _set("curves", {}))


@pytest.fixture(scope="module")
def check_json(tmp_path_factory):
    from adsref import cli

    tmp = tmp_path_factory.mktemp("check")
    toml = tmp / "scene.toml"
    toml.write_text('[render]\nwidth = 32\nheight = 24\n[[objects]]\nmesh = "sphere"\n'
                    '[[lights]]\ntype = "point"\nposition = [1, 2, 3]\ncolor = [4, 4, 4]\n')
    img = adsref.render(adsref.load_scene(toml)).rgb.copy()
    img[8:12, 10:14] += 0.2
    np.save(tmp / "engine.npy", img)
    code = cli.main(["check", str(tmp / "engine.npy"), "--scene", str(toml), "--median", "0.5", "--p99", "1",
                     "--report", str(tmp / "report")])
    assert code in (0, 1)
    return json.loads((tmp / "report" / "metrics.json").read_text())


def test_check_metrics_json_validates(check_json):
    _valid("check-metrics", check_json)
    assert set(check_json["quantiles"]) == {"median", "p99"}


def test_mutated_check_metrics_json_fails(check_json):
    _invalid("check-metrics", check_json, _drop("passed"), _drop("metrics/pixels"), _set("passed", "yes"),
             _set("worst_box/rows", [1]), _set("metric", "ssim"), _set("schema_version", 0),
             _set("metrics/pixels", -1))


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    """Three points (the last refused by its memory budget: an error row), one Mitsuba reference (rendered with
    the first point's scene)."""
    from adsref.sweep.run import execute

    tmp = tmp_path_factory.mktemp("sweep")
    path = write_sweep(tmp, '[[axes]]\nkey = "render.max_memory"\nvalues = ["1 GiB", "2 GiB", "1 MiB"]')
    df, run = execute(path, tmp / "out", workers=1, retries=0, progress=False, report=False)
    assert run.failed == 1 and list(df["status"]) == ["ok", "ok", "error"]
    return path, tmp / "out"


def _rows(out: Path) -> list[dict]:
    return [schemas.row_as_json({"schema_version": schemas.SCHEMA_VERSIONS["sweep-row"]} | r)
            for f in sorted((out / "results.parquet").glob("*.parquet")) for r in pq.read_table(f).to_pylist()]


def test_sweep_table_and_plan_validate(sweep_dir):
    _, out = sweep_dir
    assert schemas.validate_table(out) == 3
    rows = _rows(out)
    schema = schemas.load("sweep-row")
    for row in rows:
        schemas.validate("sweep-row", row)
        assert _documented_keys(schema, schema, row) == ["/render.max_memory"]   # the axis column
    for f in (out / "results.parquet").glob("*.parquet"):
        assert pq.read_schema(f).metadata[b"schema_version"] == b"1"
    _valid("sweep-plan", json.loads((out / "plan.json").read_text()))


def test_mutated_sweep_rows_and_plan_fail(sweep_dir):
    _, out = sweep_dir
    ok = next(r for r in _rows(out) if r["status"] == "ok")
    _invalid("sweep-row", ok, _drop("rmse"), _drop("finished"), _set("status", "done"), _set("spp", "2"),
             _set("mitsuba_cached", 1), _set("schema_version", 2), _set("point", "not-hex"))
    plan = json.loads((out / "plan.json").read_text())
    _invalid("sweep-plan", plan, _drop("points"), _set("axes", [{"key": "render.ssaa"}]), _set("schema_version", 2))


def test_table_without_the_version_fails_and_a_rerun_rewrites_it(sweep_dir):
    from adsref.sweep.run import compact, execute

    path, out = sweep_dir
    f = next(p for p in sorted((out / "results.parquet").glob("point-*.parquet"))
             if pq.read_table(p).column("status")[0].as_py() == "ok")
    table = pq.read_table(f)
    pq.write_table(table.replace_schema_metadata(None), f)          # as adsref wrote it before the version
    with pytest.raises(ValueError, match="schema_version is None"):
        schemas.validate_table(f)
    # the ok row is restated under this version, not computed again (only the error row is)
    df, run = execute(path, out, workers=1, retries=0, progress=False, report=False)
    assert run.computed == 1 and (df["status"] == "ok").sum() == 2
    assert schemas.validate_table(out) == 3
    # compaction keeps the version in the merged part
    assert compact(out) == 2
    parts = list((out / "results.parquet").glob("part-*.parquet"))
    assert len(parts) == 1 and pq.read_schema(parts[0]).metadata[b"schema_version"] == b"1"
    assert schemas.validate_table(out) == 3


def test_wrong_arrow_type_fails(sweep_dir, tmp_path):
    import pyarrow as pa

    _, out = sweep_dir
    f = sorted((out / "results.parquet").glob("*.parquet"))[0]
    table = pq.read_table(f)
    i = table.schema.get_field_index("spp")
    bad = table.set_column(i, pa.field("spp", pa.float64()), table.column("spp").cast(pa.float64()))
    pq.write_table(bad, tmp_path / "bad.parquet")
    with pytest.raises(ValueError, match="column spp is double, expected int64"):
        schemas.validate_table(tmp_path / "bad.parquet")


@pytest.fixture(scope="module")
def study_json(tmp_path_factory):
    from adsref.studies.writeup import Section, Study, Table, write

    out = tmp_path_factory.mktemp("study")
    study = Study(name="demo", title="A demo", setup="One table.", findings=["It works."],
                  headline={"ratio": 0.5, "peak": float("inf"), "front": [[256, 1.0, 3]]},
                  sections=[Section("Numbers", "Text.",
                                    tables=[Table("T", ["a", "b"], [[1, "x"], [float("nan"), 2.5]])])],
                  timings={"render": 0.25})
    write(study, out)
    return json.loads((out / "results.json").read_text())


def test_study_results_json_validates(study_json):
    _valid("study-results", study_json)
    assert study_json["headline"]["peak"] == "inf" and study_json["tables"][0]["rows"][1][0] is None


def test_mutated_study_results_json_fails(study_json):
    _invalid("study-results", study_json, _drop("headline"), _set("tables", {"T": {}}),
             _set("headline/ratio", "half"), _set("timings/render", -1.0), _set("schema_version", 2))


@pytest.mark.parametrize("path", sorted((ROOT / "docs" / "studies").glob("*/results.json")),
                         ids=lambda p: p.parent.name)
def test_committed_study_write_ups_fit_the_schema(path):
    """The full runs in docs/studies predate schema_version; with it added, their layout is this schema's."""
    data = json.loads(path.read_text())
    schemas.validate("study-results", {"schema_version": 1} | data)


# ---- the public API

PUBLIC = ["adsref", "adsref.comparison", "adsref.mitsuba_bridge", "adsref.testing", "adsref.sweep",
          "adsref.report.check", "adsref.harness.comparison", "adsref.harness.mitsuba", "adsref.scene",
          "adsref.errors", "adsref.schemas", "adsref.studies"]


@pytest.mark.parametrize("name", PUBLIC)
def test_every_public_name_exists_and_has_a_docstring(name):
    module = importlib.import_module(name)
    assert module.__doc__ and module.__all__ == sorted(set(module.__all__), key=module.__all__.index)
    for n in module.__all__:
        assert hasattr(module, n), f"{name}.{n} is in __all__ but does not exist"
        obj = getattr(module, n)
        if inspect.isclass(obj) or inspect.isroutine(obj):
            doc = obj.__doc__ or ""
            generated = dataclasses.is_dataclass(obj) and doc.startswith(f"{obj.__name__}(")
            assert doc.strip() and not generated, f"{name}.{n} has no docstring"
        else:   # a constant: described in the docstring of its module (or of the module it re-exports it from)
            docs = [importlib.import_module(m).__doc__ or "" for m in PUBLIC
                    if getattr(importlib.import_module(m), n, None) is obj]
            assert any(f"``{n}``" in d or f":data:`{n}`" in d for d in docs), \
                f"{name}.{n} is not described in {name}'s docstring"
    star: dict = {}
    exec(f"from {name} import *", star)
    assert set(module.__all__) <= set(star)


def test_top_level_api_is_the_documented_one():
    """README's "Use" section and the Python API contract: these names, and no public name left out of __all__."""
    documented = {"load_scene", "scene_from_dict", "Scene", "render", "RenderResult", "MeshData", "tune_allocator",
                  "SceneError"}
    assert documented <= set(adsref.__all__)
    # dir(): the names imported on first use too (adsref's module __getattr__)
    public = {n for n in dir(adsref) if not n.startswith("_") and not inspect.ismodule(getattr(adsref, n))}
    assert public == set(adsref.__all__)


def test_a_results_file_of_a_newer_format_is_refused_not_rewritten(sweep_dir, tmp_path):
    """A results directory a newer adsref wrote (format 2) is refused with one line naming the file and both
    versions; before, this adsref restated its rows down into format 1 and deleted the newer file."""
    import shutil

    from adsref.errors import SceneError
    from adsref.sweep.run import execute

    path, out = sweep_dir
    copy = tmp_path / "out"
    shutil.copytree(out, copy)
    f = next(iter(sorted((copy / "results.parquet").glob("*.parquet"))))
    table = pq.read_table(f)
    pq.write_table(table.replace_schema_metadata({b"schema_version": b"2"}), f)
    with pytest.raises(SceneError, match=r"newer adsref \(results format 2; this adsref writes 1\)"):
        execute(path, copy, workers=1, retries=0, progress=False, report=False)
    assert pq.read_schema(f).metadata[b"schema_version"] == b"2"     # left as it was
