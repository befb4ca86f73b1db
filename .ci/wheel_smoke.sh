#!/usr/bin/env bash
# CI: the wheel is the product.  Build it, install it in a fresh virtual environment outside the tree, and run
# every kind of command from an empty directory there: nothing may come from the checkout.  Exits non-zero on
# any failure.
#   PYTHON   the interpreter that builds the wheel (default: .venv/bin/python of the checkout, else python3)
#   VENV_PY  the interpreter of the fresh environment (default: python3)
set -euo pipefail
ROOT=$(cd "$(dirname "$0")/.." && pwd)
PYTHON=${PYTHON:-$([ -x "$ROOT/.venv/bin/python" ] && echo "$ROOT/.venv/bin/python" || echo python3)}
VENV_PY=${VENV_PY:-python3}
TMP=$(mktemp -d "${TMPDIR:-/tmp}/adsref-wheel-smoke.XXXXXX")
trap 'rm -rf "$TMP"' EXIT
START=$SECONDS
step() { echo "wheel smoke [$((SECONDS - START)) s]: $*" >&2; }

step "building the wheel"
# from a copy of the sources, so that no earlier build/ or *.egg-info of the checkout leaks into it
mkdir "$TMP/src"
if git -C "$ROOT" rev-parse --is-inside-work-tree > /dev/null 2>&1; then
    git -C "$ROOT" ls-files -z -c -o --exclude-standard | (cd "$ROOT" && tar --null -cf - -T -) | tar -xf - -C "$TMP/src"
else
    (cd "$ROOT" && tar --exclude=__pycache__ -cf - adsref pyproject.toml README.md) | tar -xf - -C "$TMP/src"
fi
(cd "$TMP/src" && "$PYTHON" -m pip wheel -q --no-deps -w "$TMP/dist" .)
WHEEL=$(ls "$TMP"/dist/adsref-*.whl)

step "installing $(basename "$WHEEL") in a fresh environment ($TMP/venv)"
"$VENV_PY" -m venv "$TMP/venv"
"$TMP/venv/bin/pip" install -q "$WHEEL"

mkdir "$TMP/work"
cd "$TMP/work"
unset PYTHONPATH
export PATH="$TMP/venv/bin:$PATH"
export MPLBACKEND=Agg

step "the package comes from the environment, not from the checkout"
python - "$TMP/venv" <<'EOF'
import sys
from pathlib import Path

import adsref
from adsref.scene import bundled

venv = Path(sys.argv[1]).resolve()
for what, p in (("adsref", Path(adsref.__file__)), ("its data", bundled.data_dir())):
    assert venv in p.resolve().parents, f"{what} is imported from {p}, outside {venv}"
print(f"adsref {adsref.__version__} from {Path(adsref.__file__).parent}")
EOF

step "adsref --version; adsref scenes"
adsref --version
adsref scenes
adsref scenes --paths | awk -v venv="$TMP/venv" '
    index($3, venv) != 1 { print "not in the environment: " $0; bad = 1 }
    { n++ } END { if (bad || n < 10) exit 1 }'

step "render, export and check of bundled scenes by name"
adsref render showcase -o x.exr
adsref render validation_lambert -o v.png
adsref render point_lights -o p.exr --quiet
adsref export showcase -o s.glb
adsref check v.png --scene validation_lambert
if adsref render no_such_scene -o n.exr 2> err.txt; then echo "an unknown scene name was accepted" >&2; exit 1; fi
grep -q "adsref scenes" err.txt

if [ -x /usr/bin/chromium ] && [ -d "$ROOT/node_modules/three" ]; then
    step "a real engine from the wheel: three.js (its page is package data; the npm packages are the checkout's)"
    pip install -q "playwright>=1.40"
    ADSREF_NODE_MODULES="$ROOT/node_modules" adsref engine threejs spot -o t.exr
    adsref check t.exr --scene spot --lights threejs --convention radiance --mask interior --median 1e-2 --tol 1
else
    step "no Chromium or no npm packages (npm ci): the engine step is skipped"
fi

step "compare (Mitsuba)"
adsref compare validation_lambert --out cmp --spp 4 --no-curves
test -s cmp/index.html -a -s cmp/metrics.json

step "the goldens"
python - <<'EOF'
import adsref
from adsref import testing
from adsref.scene import bundled

names = bundled.goldens()
assert sorted(names) == sorted(testing.GOLDEN_SCENES), names
for name in names:
    testing.assert_matches_golden(adsref.render(adsref.load_scene(name)).rgb, name)
    print(f"golden {name}: matches")
EOF

step "sweeps: a bundled one planned, the smoke one run"
adsref sweep showcase_time --out sw_plan --dry-run | tail -n 1
adsref sweep smoke --out sw --workers 2
test -d sw/results.parquet -a -s sw/index.html

step "a study (gltf-lights reads the bundled glTF files)"
adsref study gltf-lights --quick --out st
test -s st/README.md -a -s st/index.html

step "the pytest plugin in a project that only installed the wheel (no conftest: the pytest11 entry point)"
"$TMP/venv/bin/pip" install -q pytest
mkdir -p proj/tests
cat > proj/tests/test_shader.py <<'EOF'
import numpy as np

import adsref


def test_my_renderer_matches_adsref(adsref_check):
    mine = adsref.render(adsref.load_scene("validation_phong")).rgb     # stands in for a user's renderer
    adsref_check(mine, scene="validation_phong")


def test_a_wrong_image_fails(adsref_check):
    wrong = adsref.render(adsref.load_scene("validation_phong")).rgb * np.float32(1.5)
    try:
        adsref_check(wrong, scene="validation_phong")
    except AssertionError as exc:
        assert "OUTSIDE tolerance: rmse" in str(exc), str(exc)
    else:
        raise AssertionError("a 1.5x image passed")


def test_baseline(adsref_check):
    adsref_check(adsref.render(adsref.load_scene("area_plane")).rgb, baseline="area_plane")
EOF
(cd proj && python -m pytest -q -p no:cacheprovider --adsref-generate tests) | tail -n 2
(cd proj && python -m pytest -q -p no:cacheprovider --adsref-report report tests) | tail -n 1
test -s proj/report/index.html -a -s proj/tests/baseline/area_plane.exr

step "done in $((SECONDS - START)) s"
