"""``python -m adsref.testing --update``: re-render the golden images in the package's data folder
(:func:`adsref.scene.bundled.golden_dir`)."""

import argparse

from adsref.testing import update_golden

ap = argparse.ArgumentParser(description="adsref golden images")
ap.add_argument("--update", action="store_true", help="re-render the bundled golden images (adsref/data/golden/*.exr)")
if ap.parse_args().update:
    for p in update_golden():
        print(f"wrote {p}")
