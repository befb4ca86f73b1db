"""Image files: writing renders (.exr HDR float, .png 8-bit sRGB, .npy) and reading textures."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from adsref.materials.colors import srgb_to_linear, to_srgb8
from adsref.errors import SceneError

OUTPUT_SUFFIXES = (".exr", ".png", ".npy")


def write_image(path: str | Path, rgb: np.ndarray) -> None:
    """Write linear float RGB (H, W, 3): ``.exr`` keeps it as float32 HDR, ``.png`` clamps and sRGB-encodes to 8 bits,
    ``.npy`` stores the array as is."""
    path = Path(path)
    suffix = path.suffix.lower()
    rgb = np.ascontiguousarray(rgb, dtype=np.float32)
    if suffix == ".npy":
        np.save(path, rgb)
    elif suffix == ".png":
        from PIL import Image

        Image.fromarray(to_srgb8(rgb), mode="RGB").save(path)
    elif suffix == ".exr":
        import OpenEXR

        header = {"compression": OpenEXR.ZIP_COMPRESSION, "type": OpenEXR.scanlineimage}
        with OpenEXR.File(header, {"RGB": rgb}) as f:
            f.write(str(path))
    else:
        raise ValueError(f"unsupported output format {suffix!r}; expected one of {', '.join(OUTPUT_SUFFIXES)}")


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


def read_texture(path: str, color_space: str, source: str, keypath: str) -> np.ndarray:
    """A kd texture as linear float64 (h, w, 3); 8-bit files are sRGB-decoded unless ``color_space = "linear"``."""
    try:
        img = read_image(path)
    except Exception as exc:
        raise SceneError(source, keypath, f"cannot read texture {path}: {exc}") from None
    if not np.all(np.isfinite(img)) or img.min(initial=0.0) < 0:
        raise SceneError(source, keypath, f"texture {path} has negative or non-finite texels")
    if Path(path).suffix.lower() != ".exr" and color_space == "srgb":
        img = srgb_to_linear(img)
    return img
