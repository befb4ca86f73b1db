"""Image files for the reports: :mod:`adsref.images` (writing renders as .exr, .png and .npy, atomically, and
reading them), re-exported under the name the reports and the CLI have always used."""

from adsref.images import OUTPUT_SUFFIXES, read_image, save_png, write_image, write_png  # noqa: F401

__all__ = ["OUTPUT_SUFFIXES", "read_image", "save_png", "write_image", "write_png"]
