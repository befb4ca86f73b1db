"""Output files, re-exported from :mod:`adsref.files` (where the checks and the one atomic writer live, importable
from every layer): :func:`check_output_file`, :func:`check_output_dir`, :func:`atomic_path`, :func:`write_text`,
:func:`write_bytes`, :func:`write_error`, :class:`OutputError`, :class:`OutputWriteError`."""

from __future__ import annotations

from adsref.files import (OutputError, OutputWriteError, atomic_path, check_output_dir, check_output_file,
                          write_bytes, write_error, write_text)

__all__ = ["OutputError", "OutputWriteError", "atomic_path", "check_output_dir", "check_output_file", "write_bytes",
           "write_error", "write_text"]
