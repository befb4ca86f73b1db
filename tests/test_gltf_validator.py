"""Every file ``adsref export`` writes passes the official Khronos glTF Validator (npm ``gltf-validator``, run
through node by :mod:`adsref.export.validate`): no error, no warning.  Over every bundled scene (TOML ones exported,
glTF ones exported after reading them with each reading), a textured scene with an orthographic camera, and the
round trips of tests/test_export_roundtrip.py.  Skipped, with the reason, where node or the package is missing."""

from __future__ import annotations

import importlib.util
import json
import warnings
from pathlib import Path

import numpy as np
import pygltflib as G
import pytest

import adsref
from adsref import cli
from adsref.export.gltf import export_gltf
from adsref.export.validate import ValidatorUnavailable, validate_files, validate_gltf, validator_version
from adsref.scene import bundled
from adsref.scene.gltf import LIGHT_READINGS

# infos the exporter leaves, each for a reason: a texture keeps its own size (resampling it to a power of two would
# change what adsref samples); no other info or hint is expected
ACCEPTED_INFOS = {"IMAGE_NPOT_DIMENSIONS"}


@pytest.fixture(scope="module")
def validator():
    try:
        return validator_version()
    except ValidatorUnavailable as exc:
        pytest.skip(str(exc))


def _export(scene, path: Path, lights: str = "gltf") -> Path:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")               # what glTF cannot express: tests/test_gltf.py counts them
        return export_gltf(scene, path, lights=lights)


def assert_clean(*paths: Path) -> None:
    """No error, no warning, and no info or hint but :data:`ACCEPTED_INFOS`, in each file (one node run)."""
    for report in validate_files(paths):
        assert report.clean, report.summary()
        assert {i.code for i in report.issues} <= ACCEPTED_INFOS, report.summary()


def test_validator_runs_and_finds_errors(validator, tmp_path):
    """The validator is the pinned one and really validates: a normal of length 2 is its error ACCESSOR_VECTOR3_NON_UNIT
    (glTF 2.0 section 3.7.2.1: NORMAL must be unit length), and an unused material its info UNUSED_OBJECT."""
    assert validator == json.loads((Path(__file__).resolve().parents[1] / "package.json").read_text()
                                   )["dependencies"]["gltf-validator"]
    path = _export(adsref.load_scene(bundled.path("spot")), tmp_path / "spot.glb")
    doc = G.GLTF2().load(str(path))
    blob = bytearray(doc.binary_blob())
    acc = doc.accessors[doc.meshes[0].primitives[0].attributes.NORMAL]
    view = doc.bufferViews[acc.bufferView]
    normals = np.frombuffer(blob, np.float32, acc.count * 3, view.byteOffset + (acc.byteOffset or 0))
    blob[view.byteOffset:view.byteOffset + normals.nbytes] = (2 * normals).tobytes()
    doc.materials.append(G.Material(name="unused"))
    doc.set_binary_blob(bytes(blob))
    doc.save_binary(str(tmp_path / "bad.glb"))
    report = validate_gltf(tmp_path / "bad.glb")
    assert not report.clean and "ACCESSOR_VECTOR3_NON_UNIT" in {i.code for i in report.errors}
    assert any(i.code == "UNUSED_OBJECT" and i.pointer == f"/materials/{len(doc.materials) - 1}" for i in report.issues)


def test_bundled_toml_scenes_export_clean(validator, tmp_path):
    names = [b.name for b in bundled.scenes() if b.kind == "toml"]
    assert len(names) >= 7
    assert_clean(*(_export(adsref.load_scene(bundled.path(n)), tmp_path / f"{n}.glb") for n in names))


@pytest.mark.parametrize("reading", LIGHT_READINGS)
def test_bundled_gltf_scenes_export_clean_for_each_reading(validator, tmp_path, reading):
    """The glTF scenes read with each reading and exported for it (the round trips of test_export_roundtrip:
    ranges written for three.js and Filament, intensities times 683 for Blender), as .glb and as .gltf, and the
    export of the file read back."""
    files = []
    for name in (b.name for b in bundled.scenes() if b.kind == "gltf"):
        scene = adsref.load_scene(bundled.path(name), lights=reading)
        files += [_export(scene, tmp_path / f"{name}{suffix}", reading) for suffix in (".glb", ".gltf")]
        files.append(_export(adsref.load_scene(files[-2], lights=reading), tmp_path / f"{name}.again.glb", reading))
    assert_clean(*files)


@pytest.mark.parametrize("reading", LIGHT_READINGS)
def test_round_trip_scenes_export_clean(validator, tmp_path, reading):
    """The tinted lights of test_export_roundtrip (renormalized colours, no range, zero intensity, a sun)."""
    spec = importlib.util.spec_from_file_location("rt", Path(__file__).with_name("test_export_roundtrip.py"))
    rt = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rt)
    scene = adsref.load_scene(rt._tinted(tmp_path / "tinted.glb"), lights=reading)
    assert_clean(_export(scene, tmp_path / "out.glb", reading))


def test_textured_orthographic_scene_exports_clean(validator, tmp_path):
    """A texture (TEXCOORD_0, a PNG in the buffer, a sampler), an orthographic camera, double-sided culling, a kd
    above 1 (clamped in baseColorFactor), a black light and a spot with inner == outer: the exporter's other
    paths.  The 5 x 6 texture is reported as IMAGE_NPOT_DIMENSIONS, an info: kept as it is."""
    from PIL import Image

    Image.fromarray(np.random.default_rng(3).integers(0, 256, (6, 5, 3), dtype=np.uint8)).save(tmp_path / "t.png")
    scene = adsref.scene_from_dict({
        "render": {"width": 64, "height": 48, "cull": "none"},
        "camera": {"type": "orthographic", "position": [0.3, 3, 0.2], "target": [0, 0, 0], "height": 2.5},
        "objects": [{"mesh": "plane", "size": 2, "material": {"texture": "t.png"}},
                    {"mesh": "torus", "scale": [1, 2, 0.5], "material": {"diffuse": [2, 1, 0.5]}}],
        "lights": [{"type": "directional", "direction": [-0.2, -1, 0.1], "color": [0, 0, 0]},
                   {"type": "spot", "position": [0, 2, 0], "direction": [0, -1, 0], "inner": 30, "outer": 30,
                    "falloff": "gltf"}]}, base_dir=tmp_path)
    for report in validate_files([_export(scene, tmp_path / f"tex{suffix}") for suffix in (".glb", ".gltf")]):
        assert report.clean and [i.code for i in report.issues] == ["IMAGE_NPOT_DIMENSIONS"], report.summary()


def test_cli_export_validate(validator, tmp_path, capsys):
    assert cli.main(["export", "spot", "--lights", "filament", "-o", str(tmp_path / "s.glb"), "--validate"]) == 0
    out = capsys.readouterr().out
    assert f"glTF Validator {validator} on " in out and "0 errors, 0 warnings" in out


def test_cli_export_validate_without_node_stops_before_work(tmp_path, capsys, monkeypatch):
    # no validator: one line, exit 2, and no file written (the tool is checked before the export)
    monkeypatch.setenv("ADSREF_NODE", str(tmp_path / "no-node"))
    assert cli.main(["export", "spot", "-o", str(tmp_path / "s.glb"), "--validate"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "glTF Validator" in err[0] and "no-node" in err[0]
    assert not (tmp_path / "s.glb").exists()


def test_a_file_the_validator_cannot_read_is_one_line(validator, tmp_path):
    # an empty file is neither glTF nor GLB: the validator rejects it outright (no report), a SceneError naming it
    from adsref.errors import SceneError

    (tmp_path / "empty.glb").write_bytes(b"")
    with pytest.raises(SceneError, match="empty.glb: the glTF Validator cannot read it: .*could not detect"):
        validate_gltf(tmp_path / "empty.glb")
