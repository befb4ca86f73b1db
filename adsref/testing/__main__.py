"""``python -m adsref.testing --update``: re-render the golden images in ``configs/golden/``."""

import argparse

from adsref.testing import update_golden

ap = argparse.ArgumentParser(description="adsref golden images")
ap.add_argument("--update", action="store_true", help="re-render configs/golden/*.exr")
if ap.parse_args().update:
    for p in update_golden():
        print(f"wrote {p}")
