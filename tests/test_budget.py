"""The memory budget (adsref.pipeline.budget): byte counts, where the budget comes from, the estimate's floor,
and refusals before anything is allocated (also under an address-space cap, where drjit once segfaulted)."""

from __future__ import annotations

import subprocess
import sys

import pytest

import adsref
from adsref.pipeline import budget
from adsref.scene.model import RenderSettings


def test_byte_counts():
    assert budget.parse_bytes("8G") == 8 * 10 ** 9
    assert budget.parse_bytes("512 MiB") == 512 * 2 ** 20
    assert budget.parse_bytes(3e9) == 3 * 10 ** 9
    assert budget.parse_bytes("1.5GiB") == 3 * 2 ** 29
    for bad in ("lots", "-1G", 0, True, "5 parsecs", float("nan")):
        with pytest.raises(ValueError):
            budget.parse_bytes(bad)


def test_available_memory_is_at_most_memavailable():
    # /proc/meminfo read here independently; the budget's figure may only be smaller (cgroup, RLIMIT_AS)
    meminfo = int([l for l in open("/proc/meminfo") if l.startswith("MemAvailable:")][0].split()[1]) * 1024
    assert 0 < budget.available_memory() <= meminfo * 1.1   # 10 %: other processes between the two reads


def test_budget_precedence(monkeypatch):
    monkeypatch.setenv("ADSREF_MAX_MEMORY", "2 GiB")
    assert budget.budget(123456) == (123456, "render.max_memory")
    assert budget.budget(None) == (2 * 2 ** 30, "ADSREF_MAX_MEMORY")
    monkeypatch.delenv("ADSREF_MAX_MEMORY")
    monkeypatch.setattr("adsref.scene.limits.available_memory", lambda: 10 * 2 ** 30)   # fixed, as other processes come and go
    assert budget.budget(None) == (8 * 2 ** 30, "80% of the memory available")



def test_estimate_holds_at_least_the_returned_images():
    """The images a render returns (RenderResult's documented arrays: rgb and three layers float32 RGB, coverage
    float32, object_id int16: 54 bytes a pixel) are a floor the estimate must not go under."""
    scene = adsref.scene_from_dict({"render": {"width": 64, "height": 48}, "objects": [{"mesh": "sphere"}]})
    res = adsref.render(scene, backend="numpy")
    returned = sum(a.nbytes for a in (res.rgb, res.coverage, res.object_id, *res.layers.values()))
    assert returned == 54 * 64 * 48
    for backend in ("numpy", "drjit"):
        assert budget.render_estimate(scene, backend).parts["image"] >= returned


def test_samples_in_flight_follow_the_bands():
    # numpy on 2 workers: 2 bands per worker, so half the samples of a small image are in flight at once
    rs = RenderSettings(width=512, height=512)
    assert budget.band_samples(rs, "numpy", workers=2) == 512 * 512 // 2
    # a large image: bands of at most BAND_SAMPLES (2^21) samples, 2 at once
    big = RenderSettings(width=8192, height=8192)
    assert budget.band_samples(big, "numpy", workers=2) <= 2 * 2 ** 21


def test_refusal_names_estimate_and_budget(monkeypatch):
    monkeypatch.setenv("ADSREF_MAX_MEMORY", "64 MiB")
    scene = adsref.scene_from_dict({"render": {"width": 2048, "height": 2048}, "objects": [{"mesh": "sphere"}]})
    with pytest.raises(budget.MemoryBudgetError, match=r"needs about [0-9.]+ MiB .*memory budget of 64 MiB "
                                                       r"\(ADSREF_MAX_MEMORY\)"):
        adsref.render(scene)
    monkeypatch.setenv("ADSREF_MAX_MEMORY", "16 GiB")
    small = adsref.scene_from_dict({"render": {"width": 16, "height": 12}, "objects": [{"mesh": "sphere"}]})
    assert adsref.render(small, backend="numpy").mask.any()


def test_mesh_generation_is_checked_before_the_mesh_is_made(monkeypatch):
    monkeypatch.setenv("ADSREF_MAX_MEMORY", "100 MiB")
    # icosphere 9: 20 * 4^9 = 5.2M triangles at 160 B each, 800 MiB, over 100 MiB
    with pytest.raises(budget.MemoryBudgetError, match="5242880 triangles; making it needs about"):
        budget.check_mesh_generation("sphere", {"subdivisions": 9}, "<t>", "objects[0]")


CAPPED = r"""
import resource, sys
from adsref import cli
vm = int([l for l in open("/proc/self/status") if l.startswith("VmSize")][0].split()[1]) * 1024
resource.setrlimit(resource.RLIMIT_AS, (vm + (3 << 30), resource.RLIM_INFINITY))
sys.exit(cli.main(["render", sys.argv[1], "-o", sys.argv[2]]))
"""


def test_address_space_cap_is_a_refusal_not_a_segfault(tmp_path):
    """Under RLIMIT_AS of 3 GiB more than the process maps, an 8000^2 render (3.2 GiB of returned images alone:
    54 bytes a pixel) is refused with exit 2 and the budget's line; before the budget drjit's kernel segfaulted."""
    scene = tmp_path / "s.toml"
    scene.write_text('[render]\nwidth = 8000\nheight = 8000\n[[objects]]\nmesh = "sphere"\n')
    r = subprocess.run([sys.executable, "-c", CAPPED, str(scene), str(tmp_path / "o.png")], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 2, r.stderr
    assert "over the memory budget" in r.stderr and "of the memory available" in r.stderr
    assert "Traceback" not in r.stderr and not (tmp_path / "o.png").exists()


def test_allocator_tuning_finds_glibc_without_ldconfig():
    """tune_allocator reaches glibc's mallopt through its soname (ctypes.util.find_library, which runs ldconfig and
    cost the CLI ~3 ms a run, is not called), and applies: in a fresh process, where glibc is the C library, it
    returns True, and False with ADSREF_TUNE_MALLOC=0."""
    import os

    code = ("import ctypes.util, sys\n"
            "ctypes.util.find_library = lambda name: sys.exit('find_library called')\n"
            "from adsref.pipeline.memory import tune_allocator\n"
            "print(tune_allocator())")
    try:
        libc = os.confstr("CS_GNU_LIBC_VERSION") or ""
    except (ValueError, OSError):
        libc = ""
    if not libc.startswith("glibc"):
        pytest.skip("not glibc: mallopt is glibc's")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "True", out.stderr
    off = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         env={**os.environ, "ADSREF_TUNE_MALLOC": "0"})
    assert off.stdout.strip() == "False", off.stderr
