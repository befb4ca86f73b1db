"""Scene files: the keys of SPEC section 4, and one clear error per bad file (file, key path, expected, found)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

import adsref
from adsref.errors import SceneError

GOOD = """
[render]
width = 64
height = 48
shading = "phong"
specular_model = "blinn"
ssaa = 2
background = [0.1, 0.2, 0.3]

[camera]
position = [0, 1, 4]
target = [0, 0, 0]
up = [0, 1, 0]
fov = 45

[ambient]
color = [0.05, 0.05, 0.05]

[[objects]]
mesh = "plane"
size = 4
translate = [0, 0, 0]
rotate = [0, 10, 0]
scale = [1, 1, 2]
[objects.material]
ambient = [1, 1, 1]
diffuse = [0.8, 0.5, 0.3]
specular = [0, 0, 0]
shininess = 32

[[lights]]
type = "point"
position = [0.5, 1.0, 0.2]
color = [1.0, 0.9, 0.7]
attenuation = [0, 0, 1]

[[lights]]
type = "spot"
position = [0, 2, 0]
direction = [0, -1, 0]
color = [1, 1, 1]
inner = 20
outer = 30
falloff = "linear_angle"
"""


def write(tmp_path: Path, text: str, name="scene.toml") -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_good_file_loads_with_every_key(tmp_path):
    scene = adsref.load_scene(write(tmp_path, GOOD))
    assert scene.render.width == 64 and scene.render.specular_model == "blinn" and scene.render.ssaa == 2
    assert scene.render.background == (0.1, 0.2, 0.3)
    assert scene.camera.fov == 45.0
    assert scene.objects[0].params == {"size": 4.0}
    assert scene.objects[0].scale == (1.0, 1.0, 2.0)
    assert scene.objects[0].material.diffuse == (0.8, 0.5, 0.3)
    assert isinstance(scene.lights[1], adsref.SpotLight) and scene.lights[1].outer == 30.0
    res = adsref.render(scene)
    assert res.rgb.shape == (48, 64, 3) and res.rgb.dtype.name == "float32"


def test_defaults():
    """Attenuation defaults to inverse square [0, 0, 1] (SPEC section 2); background black; falloff linear_angle."""
    scene = adsref.scene_from_dict({"lights": [{"type": "spot", "position": [0, 1, 0], "direction": [0, -1, 0]}]})
    assert scene.lights[0].attenuation == (0.0, 0.0, 1.0)
    assert scene.lights[0].falloff == "linear_angle"
    assert scene.render.background == (0.0, 0.0, 0.0)
    assert scene.render.cull == "back"


BAD = [
    # (what, replace-this, with-this, expected key path, expected words)
    ("unknown key", 'shading = "phong"', 'shading = "phong"\nshadow = "exact"', "render.shadow",
     "did you mean 'shadows'"),
    ("shadows as a boolean", 'shading = "phong"', 'shading = "phong"\nshadows = true', "render.shadows",
     "expected one of 'none', 'exact', 'map', got boolean true"),
    ("a light's shadows as a string", "color = [1.0, 0.9, 0.7]", 'color = [1.0, 0.9, 0.7]\nshadows = "no"',
     "lights[0].shadows", 'expected true or false, got string "no"'),
    ("pcf of 2", "background = [0.1, 0.2, 0.3]", "background = [0.1, 0.2, 0.3]\n[render.shadow_map]\npcf = 2",
     "render.shadow_map.pcf",
     "expected one of 1, 3, 5 (the k x k kernel), got 2"),
    ("shadow map too small", "background = [0.1, 0.2, 0.3]", "background = [0.1, 0.2, 0.3]\n[render.shadow_map]\nsize = 8",
     "render.shadow_map.size", "must be >= 16, got 8"),
    ("unknown shadow map key", "background = [0.1, 0.2, 0.3]",
     "background = [0.1, 0.2, 0.3]\n[render.shadow_map]\nnormal_ofset = 1", "render.shadow_map.normal_ofset",
     "did you mean 'normal_offset'"),
    ("shadow_samples on a point light", "color = [1.0, 0.9, 0.7]", "color = [1.0, 0.9, 0.7]\nshadow_samples = 4",
     "lights[0].shadow_samples", "unknown key"),
    ("typo in a key with a hint", "fov = 45", "fvo = 45", "camera.fvo", "did you mean 'fov'"),
    ("wrong type", "width = 64", 'width = "64"', "render.width", 'expected an integer, got string "64"'),
    ("negative colour", "color = [1.0, 0.9, 0.7]", "color = [1.0, -0.9, 0.7]", "lights[0].color", "must be >= 0"),
    ("outer < inner", "outer = 30", "outer = 10", "lights[1].outer", "must be >= inner (20), got 10"),
    ("zero-length direction", "direction = [0, -1, 0]", "direction = [0, 0, 0]", "lights[1].direction",
     "non-zero vector"),
    ("NaN", "fov = 45", "fov = nan", "camera.fov", "finite"),
    ("infinity", "position = [0.5, 1.0, 0.2]", "position = [0.5, inf, 0.2]", "lights[0].position[1]", "finite"),
    ("missing mesh file", 'mesh = "plane"', 'mesh = "nowhere.obj"', "objects[0].mesh", "file not found"),
    ("unknown shading", 'shading = "phong"', 'shading = "toon"', "render.shading", "expected one of"),
    ("unknown light type", 'type = "point"', 'type = "laser"', "lights[0].type", "expected one of"),
    ("vector of 2", "target = [0, 0, 0]", "target = [0, 0]", "camera.target", "array of 3 numbers"),
    ("negative size", "size = 4", "size = -4", "objects[0].size", "must be > 0"),
    ("zero scale", "scale = [1, 1, 2]", "scale = [1, 0, 2]", "objects[0].scale", "non-zero"),
    ("spot angle over 90", "inner = 20", "inner = 120", "lights[1].inner", "must be <= 90"),
    ("up parallel to view", "up = [0, 1, 0]", "up = [0, 4, 16]", "camera.up", "parallel"),
    ("camera at target", "target = [0, 0, 0]", "target = [0, 1, 4]", "camera.target", "must differ"),
    ("all-zero attenuation", "attenuation = [0, 0, 1]", "attenuation = [0, 0, 0]", "lights[0].attenuation",
     "must not all be 0"),
    ("point light without position", "position = [0.5, 1.0, 0.2]\n", "", "lights[0].position", "missing"),
    ("zero ssaa", "ssaa = 2", "ssaa = 0", "render.ssaa", "must be >= 1"),
    ("boolean as number", "shininess = 32", "shininess = true", "objects[0].material.shininess",
     "expected a number, got boolean true"),
    ("unknown material key", "shininess = 32", "shininess = 32\nglossy = 1", "objects[0].material.glossy",
     "unknown key"),
]


@pytest.mark.parametrize("what,old,new,keypath,words", BAD, ids=[b[0] for b in BAD])
def test_bad_file_one_clear_error(tmp_path, what, old, new, keypath, words):
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(SceneError) as info:
        adsref.load_scene(path)
    msg = str(info.value)
    assert "\n" not in msg
    assert msg.startswith(f"{path}: {keypath}: "), msg
    assert words in msg, msg


def test_invalid_toml_names_file(tmp_path):
    path = write(tmp_path, "[render\nwidth = 3")
    with pytest.raises(SceneError, match="invalid TOML"):
        adsref.load_scene(path)


def test_mesh_suffix_checked(tmp_path):
    (tmp_path / "model.xyz").write_text("1 2 3")
    path = write(tmp_path, GOOD.replace('mesh = "plane"', 'mesh = "model.xyz"'))
    with pytest.raises(SceneError, match=r"objects\[0\]\.mesh: expected a file ending in"):
        adsref.load_scene(path)


def test_cli_bad_scene_exits_2_with_one_line(tmp_path):
    path = write(tmp_path, GOOD.replace("outer = 30", "outer = 10"))
    out = subprocess.run([sys.executable, "-m", "adsref.cli", "render", str(path), "-o", str(tmp_path / "x.png")],
                         capture_output=True, text=True)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "lights[1].outer: must be >= inner (20), got 10" in lines[0]
    assert "Traceback" not in out.stderr
