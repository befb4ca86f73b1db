import os
import shutil
import tempfile

import pytest


def pytest_configure(config):
    """The built-in mesh cache (adsref.geometry.mesh_cache) in a directory of this session's own, which every
    subprocess a test starts inherits: no test reads or writes the user's ~/.cache, or depends on what is there."""
    config._adsref_cache = tempfile.mkdtemp(prefix="adsref-test-cache-")
    os.environ["ADSREF_CACHE_DIR"] = config._adsref_cache


def pytest_unconfigure(config):
    if getattr(config, "_adsref_cache", None):
        shutil.rmtree(config._adsref_cache, ignore_errors=True)


def require_drjit() -> None:
    """Skip the calling test where drjit's LLVM backend is missing (no LLVM 16+)."""
    from adsref.backends.drjit_phong import drjit_llvm

    dr, why = drjit_llvm()
    if dr is None:
        pytest.skip(f"no drjit LLVM backend: {why}")


@pytest.fixture(params=["numpy", "drjit"])
def backend(request):
    """Both Phong backends: numpy (the reference shader) and the drjit kernel (skipped without LLVM 16+)."""
    if request.param == "drjit":
        require_drjit()
    return request.param


@pytest.fixture(autouse=True, scope="session")
def _drjit_started():
    """Start drjit once (where it works), so that ``backend="auto"`` chooses the same whatever the test order: a
    process that has not started drjit shades small one-shot renders with numpy (adsref.backends.select)."""
    from adsref.backends.drjit_phong import drjit_llvm

    drjit_llvm()
