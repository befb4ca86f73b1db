"""Small sweep files for the sweep tests: a tiny Lambert scene (no Python BSDF in Mitsuba), scalar_rgb, few spp."""

from __future__ import annotations

from pathlib import Path

SCENE = """
[render]
width = 24
height = 18
shading = "phong"

[camera]
position = [0, 1.5, 3.5]
target = [0, 0.4, 0]
fov = 45

[[objects]]
mesh = "plane"
size = 4
[objects.material]
diffuse = [0.7, 0.7, 0.7]

[[objects]]
mesh = "sphere"
radius = 0.5
subdivisions = 2
translate = [0, 0.5, 0]
[objects.material]
diffuse = [0.8, 0.3, 0.2]

[[lights]]
type = "point"
position = [1, 2.5, 2]
color = [6, 6, 6]

[[lights]]
type = "spot"
position = [-1, 2.5, 1]
direction = [1, -2.5, -1]
color = [5, 5, 5]
inner = 15
outer = 25
"""


def write(tmp: Path, axes: str, harness: str = 'spp = 2\nvariant = "scalar_rgb"', name: str = "sweep.toml",
          extra: str = "") -> Path:
    """``tmp/scene.toml`` (the scene above) and ``tmp/NAME``: that scene, ``[harness]`` and the given axes."""
    tmp.mkdir(parents=True, exist_ok=True)
    (tmp / "scene.toml").write_text(SCENE)
    path = tmp / name
    path.write_text(f'scene = "scene.toml"\n{extra}\n[harness]\n{harness}\n{axes}')
    return path


GRID = """
[[axes]]
key = "render.ssaa"
values = [1, 2]
[[axes]]
key = "render.shading"
values = ["flat", "phong"]
[[axes]]
key = "lights[0].position"
values = [[1, 2.5, 2], [0.5, 3, 2]]
"""


def failing(log: str, kind: str):
    """A task for an executor test: appends ``kind`` to the file ``log`` (one line per call), then raises ``kind``'s
    error: a SceneError (``scene``), a MemoryBudgetError (``memory``) or an OSError (``io``, a fault)."""
    from adsref.errors import SceneError
    from adsref.pipeline.budget import MemoryBudgetError

    with open(log, "a") as fh:
        fh.write(kind + "\n")
    if kind == "scene":
        raise SceneError("s.toml", "render.ssaa", "expected an integer")
    if kind == "memory":
        raise MemoryBudgetError("s.toml", "render", "over the memory budget of 1 MiB")
    raise OSError(5, "Input/output error")
