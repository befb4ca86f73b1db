"""What an engine is asked to render (:class:`RenderJob`) and what it gives back (:class:`EngineRender`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import numpy as np

__all__ = ["EngineRender", "RenderJob"]


@dataclass(frozen=True)
class EngineRender:
    """One engine's image: ``rgb`` float32 (H, W, 3) linear radiance, row 0 at the top; the ``engine``'s name
    and ``version``; ``seconds`` of wall-clock time for the render (browser start included where it happened);
    ``encoding``: how the engine gave its pixels (``float``, or ``srgb8`` for 8-bit sRGB codes, decoded);
    ``notes``: what the engine's page or runner changed or could not do."""

    rgb: np.ndarray
    engine: str
    version: str
    seconds: float
    encoding: str = "float"
    notes: tuple[str, ...] = ()


@dataclass(frozen=True)
class RenderJob:
    """What an engine module renders: ``glb`` (a .glb or .gltf file), the image size, ``spp`` (samples per pixel,
    for the path tracers; None: the engine's default), ``specular`` (the engine's own model, else diffuse only),
    ``engine`` (the name asked for) and ``source`` (the scene as the user named it); ``notes`` from preparing it
    (the export's warnings)."""

    engine: str
    glb: Path
    width: int
    height: int
    spp: int | None = None
    specular: bool = False
    source: str = ""
    notes: tuple[str, ...] = field(default=())
