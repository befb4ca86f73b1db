"""Image files: writing renders (.exr HDR float, .png 8-bit sRGB, .npy), atomically, and reading them (textures
and references too).  Beside :mod:`adsref.files`: it imports only that and :mod:`adsref.materials.colors`, so every
layer may use it."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from adsref.materials.colors import to_srgb8
from adsref.files import atomic_path

OUTPUT_SUFFIXES = (".exr", ".png", ".npy")


def write_image(path: str | Path, rgb: np.ndarray) -> None:
    """Write linear float RGB (H, W, 3): ``.exr`` keeps it as float32 HDR, ``.png`` clamps and sRGB-encodes to 8 bits,
    ``.npy`` stores the array as is."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in OUTPUT_SUFFIXES:
        raise ValueError(f"unsupported output format {suffix!r}; expected one of {', '.join(OUTPUT_SUFFIXES)}")
    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    with atomic_path(path) as tmp:   # a full disk or a kill leaves no truncated image
        if suffix == ".npy":
            with open(tmp, "wb") as fh:   # np.save(name) would append ".npy" to the temporary name
                np.save(fh, rgb)
        elif suffix == ".png":
            write_png(tmp, to_srgb8(rgb))
        else:
            import OpenEXR

            header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
            with OpenEXR.File(header, {"RGB": rgb}) as f:
                f.write(str(tmp))


def write_png(path: str | Path, srgb8: np.ndarray) -> None:
    """An 8-bit (H, W, 3) image as PNG (the format named explicitly: ``path`` may be a temporary name)."""
    from PIL import Image

    Image.fromarray(srgb8, mode="RGB").save(path, format="PNG")


def save_png(path: str | Path, srgb8: np.ndarray) -> None:
    """:func:`write_png`, atomically (temporary name, then rename)."""
    with atomic_path(path) as tmp:
        write_png(tmp, srgb8)


def read_image(path: str | Path) -> np.ndarray:
    """Read an image as float64 (H, W, 3): EXR as stored (linear), PNG/JPEG as 8-bit values / 255 (still encoded)."""
    path = Path(path)
    if path.suffix.lower() == ".exr":
        import OpenEXR

        with OpenEXR.File(str(path)) as f:
            ch = f.channels()
            if "RGB" in ch:
                return np.asarray(ch["RGB"].pixels, dtype=np.float64)[..., :3]
            return np.stack([np.asarray(ch[c].pixels, dtype=np.float64) for c in "RGB"], axis=-1)
    if path.suffix.lower() == ".npy":
        return np.load(path).astype(np.float64)
    from PIL import Image

    with Image.open(path) as im:
        return np.asarray(im.convert("RGB"), dtype=np.float64) / 255.0
